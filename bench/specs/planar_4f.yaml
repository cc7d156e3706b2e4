# Benchmark arm: a planar 4-joint arm with four flexible links, two modes each (12 coordinates):
# the size of arm a user iterates on, for the generation-time goal (<= 2 s).
name: planar_4f
chain:
  - joint: {name: j1, rotor_inertia: 0.05}
  - body: {name: hub1, length: 0.05, mass: 1.0, first_moment: 0.025, inertia: 0.001}
  - body: {name: l1, length: 0.5, mass: 0.4, flexible: {EI: 40.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}}
  - joint: {name: j2, rotor_inertia: 0.04}
  - body: {name: hub2, length: 0.05, mass: 0.8, first_moment: 0.02, inertia: 0.0008}
  - body: {name: l2, length: 0.45, mass: 0.3, flexible: {EI: 30.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}}
  - joint: {name: j3, rotor_inertia: 0.03}
  - body: {name: hub3, length: 0.05, mass: 0.6, first_moment: 0.015, inertia: 0.0006}
  - body: {name: l3, length: 0.4, mass: 0.25, flexible: {EI: 20.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}}
  - joint: {name: j4, rotor_inertia: 0.02}
  - body: {name: hub4, length: 0.05, mass: 0.4, first_moment: 0.01, inertia: 0.0004}
  - body: {name: l4, length: 0.35, mass: 0.2, flexible: {EI: 15.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}}
payload: {mass: 0.5, inertia: 0.002}
