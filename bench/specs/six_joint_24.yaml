# Benchmark arm: 6 joints, 6 flexible beams of 3 modes each (24 coordinates).
name: six_joint_24
chain:
  - joint: {name: j1, rotor_inertia: 0.30}
  - body: {name: hub1, length: 0.05, mass: 1.50, first_moment: 0.040, inertia: 0.004}
  - body: {name: beam1, length: 0.45, mass: 0.30, flexible: {EI: 60, modes: 3, shape: clamped_mass, damping_ratio: 0.01}}
  - joint: {name: j2, rotor_inertia: 0.26}
  - body: {name: hub2, length: 0.05, mass: 1.30, first_moment: 0.035, inertia: 0.004}
  - body: {name: beam2, length: 0.42, mass: 0.28, flexible: {EI: 54, modes: 3, shape: polynomial, damping_ratio: 0.01}}
  - joint: {name: j3, rotor_inertia: 0.22}
  - body: {name: hub3, length: 0.05, mass: 1.10, first_moment: 0.030, inertia: 0.004}
  - body: {name: beam3, length: 0.39, mass: 0.26, flexible: {EI: 48, modes: 3, shape: clamped_free, damping_ratio: 0.01}}
  - joint: {name: j4, rotor_inertia: 0.18}
  - body: {name: hub4, length: 0.05, mass: 0.90, first_moment: 0.025, inertia: 0.004}
  - body: {name: beam4, length: 0.36, mass: 0.24, flexible: {EI: 42, modes: 3, shape: clamped_mass, damping_ratio: 0.01}}
  - joint: {name: j5, rotor_inertia: 0.14}
  - body: {name: hub5, length: 0.05, mass: 0.70, first_moment: 0.020, inertia: 0.004}
  - body: {name: beam5, length: 0.33, mass: 0.22, flexible: {EI: 36, modes: 3, shape: polynomial, damping_ratio: 0.01}}
  - joint: {name: j6, rotor_inertia: 0.10}
  - body: {name: hub6, length: 0.05, mass: 0.50, first_moment: 0.015, inertia: 0.004}
  - body: {name: beam6, length: 0.30, mass: 0.20, flexible: {EI: 30, modes: 3, shape: clamped_free, damping_ratio: 0.01}}
payload: {mass: 5.0, first_moment: 0.25, inertia: 0.08}
