# Benchmark arm: a rigid planar 4R (the chain of the PyDy / sympy.physics.mechanics comparison).
name: planar_4r
chain:
  - joint: {name: j1, rotor_inertia: 0.05}
  - body: {name: l1, length: 0.4, mass: 2.0, first_moment: 0.4, inertia: 0.107}
  - joint: {name: j2, rotor_inertia: 0.04}
  - body: {name: l2, length: 0.35, mass: 1.6, first_moment: 0.28, inertia: 0.0653}
  - joint: {name: j3, rotor_inertia: 0.03}
  - body: {name: l3, length: 0.3, mass: 1.2, first_moment: 0.18, inertia: 0.036}
  - joint: {name: j4, rotor_inertia: 0.02}
  - body: {name: l4, length: 0.25, mass: 0.8, first_moment: 0.1, inertia: 0.0167}
payload: {mass: 0.5}
