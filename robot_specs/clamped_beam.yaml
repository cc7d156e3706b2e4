# One flexible aluminium beam (6 x 30 mm section, bending about the 6 mm side) clamped to a hub
# and carrying a tip mass with rotary inertia: the reference case for the beam frequency
# equation of docs/physics.md.
name: clamped_beam
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body:
      name: beam
      length: 0.5
      mass: 0.243
      flexible: {EI: 37.8, modes: 3, shape: clamped_free, damping_ratio: 0.01}
payload: {mass: 1.5, inertia: 0.004}
