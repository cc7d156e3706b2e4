# One flexible aluminium beam (6 x 30 mm section, bending about the 6 mm side) clamped to a hub
# and carrying a tip mass with rotary inertia: the reference case for the beam frequency
# equation of docs/physics.md. Its clamped_mass modes are that equation's own; clamped-free ones
# would put the arm's second frequency 22 % high (flexarm check).
name: clamped_beam
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body:
      name: beam
      length: 0.5
      mass: 0.243
      flexible: {EI: 37.8, modes: 3, shape: clamped_mass, damping_ratio: 0.01}
payload: {mass: 1.5, inertia: 0.004}
