# Benchmark arm: the paper's arm (Table I) with its two beams held rigid, as uniform rods (a rigid 3R).
# Units SI. first_moment in kg m and inertia in kg m^2 about each body's inboard end.
name: canterbury_rigid
chain:
  - joint: {name: j1, rotor_inertia: 0.1278}
  - body: {name: b1, length: 0.037, mass: 2.53, first_moment: 0.00161, inertia: 0.00012}
  - body: {name: b2, length: 0.392, mass: 0.19, first_moment: 0.03724, inertia: 0.0097320533}
  - body: {name: b3, length: 0.077, mass: 2.23, first_moment: 0.16177, inertia: 0.01493}
  - joint: {name: j2, rotor_inertia: 0.3069}
  - body: {name: b4, length: 0.112, mass: 2.10, first_moment: 0.02952, inertia: 0.00460}
  - body: {name: b5, length: 0.327, mass: 0.16, first_moment: 0.02616, inertia: 0.0057028800}
  - body: {name: b6, length: 0.0667, mass: 0.93, first_moment: 0.05461, inertia: 0.00415}
  - joint: {name: j3, rotor_inertia: 0.0161}
  - body: {name: b7, length: 0.070, mass: 0.97, first_moment: 0.00936, inertia: 0.00167}
payload: {mass: 8.66, first_moment: 0.97103, inertia: 0.48036}
