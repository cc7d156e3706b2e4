# A cantilever on a hub that spins about z: a steel bar 1 m long, 10 x 10 mm (rhoA = 0.785 kg/m,
# EI = 200 GPa x 0.01^4 / 12 = 166.7 N m^2 in both planes), clamped on the spin axis. Its
# chordwise modes (along y, in the plane of rotation) and flapwise modes (along z, out of it)
# stiffen as it spins when foreshortening is on, the geometric stiffness of the rotating beam.
# `flexarm check robot_specs/spinning_beam.yaml --spin j1=145.7` puts it at the dimensionless
# speed gamma = Omega sqrt(rhoA L^4 / EI) = 10.
name: spinning_beam
chain:
  - joint: {name: j1, rotor_inertia: 0.5}
  - body:
      name: bar
      length: 1.0
      mass: 0.785
      flexible: {EI: 166.67, modes: 5, shape: clamped_free}
      bending_z: {EI: 166.67, modes: 5, shape: clamped_free}
      foreshortening: true
