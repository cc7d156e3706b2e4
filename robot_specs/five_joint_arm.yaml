# A larger planar arm to show scaling: 5 joints and 3 flexible links of 3 modes each
# (14 coordinates), in the two families that carry a link's outboard load (clamped_mass and the
# paper's polynomials). With clamped_free modes on beam1, whose tip carries the rest of the arm,
# its frequencies would be up to 4 % off (flexarm check).
name: five_joint_arm
chain:
  - joint: {name: j1, rotor_inertia: 0.3}
  - body: {name: hub1, length: 0.06, mass: 2.0, first_moment: 0.06, inertia: 0.004}
  - body:
      name: beam1
      length: 0.6
      mass: 0.35
      flexible: {EI: 80.0, modes: 3, shape: clamped_mass, damping_ratio: 0.01}
  - joint: {name: j2, rotor_inertia: 0.2}
  - body:
      name: beam2
      length: 0.5
      mass: 0.25
      flexible: {EI: 50.0, modes: 3, shape: clamped_mass, damping_ratio: 0.01}
  - joint: {name: j3, rotor_inertia: 0.1}
  - body: {name: link3, length: 0.2, mass: 1.0, first_moment: 0.1, inertia: 0.015}
  - joint: {name: j4, rotor_inertia: 0.05}
  - body:
      name: beam4
      length: 0.4
      mass: 0.15
      flexible: {EI: 30.0, modes: 3, shape: polynomial, damping_ratio: 0.02}
  - joint: {name: j5, rotor_inertia: 0.02}
  - body: {name: wrist, length: 0.08, mass: 0.5, first_moment: 0.02, inertia: 0.0012}
payload: {mass: 4.0, first_moment: 0.2, inertia: 0.05}
