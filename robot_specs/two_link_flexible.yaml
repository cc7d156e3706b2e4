# Two flexible links with three clamped_mass modes each (each beam's modes computed with
# everything outboard of it as its tip load; with two, the arm's fourth frequency, 99 Hz, which a
# 200 Hz controller sees, would be 17 % high), moving in the horizontal plane like the paper's arm
# (in the vertical plane its first link would sag 50 mm, a tenth of its length: beyond a
# small-deflection model).
name: two_link_flexible
chain:
  - joint: {name: j1, rotor_inertia: 0.2}
  - body: {name: hub1, length: 0.05, mass: 1.0, first_moment: 0.025, inertia: 0.001}
  - body:
      name: link1
      length: 0.5
      mass: 0.3
      flexible: {EI: 60.0, modes: 3, shape: clamped_mass, damping_ratio: 0.02}
  - joint: {name: j2, rotor_inertia: 0.05}
  - body: {name: hub2, length: 0.04, mass: 0.6, first_moment: 0.012, inertia: 0.0004}
  - body:
      name: link2
      length: 0.4
      mass: 0.2
      flexible: {EI: 30.0, modes: 3, shape: clamped_mass, damping_ratio: 0.02}
payload: {mass: 2.0, first_moment: 0.1, inertia: 0.01}
