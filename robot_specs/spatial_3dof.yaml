# A spatial three-joint arm: a base that yaws (j1, about z), a shoulder and an elbow that pitch
# (j2, j3, about y), two flexible links bending in both planes (stiffer in the vertical one) and
# twisting, and a 3 kg payload, six times the mass of the links, lifted against gravity (z up).
# Foreshortening is on: the links carry the payload's weight and its swing along their axes, the
# load that stiffens (in tension) or softens (in compression) a beam. At zero angles both links
# point along the base's x.
name: spatial_3dof
chain:
  - joint: {name: j1, rotor_inertia: 0.3}
  - body:
      name: column
      length: 0.3
      mass: 2.0
      first_moment: [0.0, 0.0, 0.3]
      inertia: {xx: 0.07, yy: 0.07, zz: 0.005}
      offset: [0.0, 0.0, 0.3]
  - joint: {name: j2, axis: [0, 1, 0], rotor_inertia: 0.2}
  - body:
      name: shoulder
      length: 0.05
      mass: 0.8
      first_moment: [0.02, 0.0, 0.0]
      inertia: {xx: 0.0008, yy: 0.0012, zz: 0.0012}
  - body:
      name: upper
      length: 0.5
      mass: 0.3
      flexible: {EI: 300.0, modes: 2, shape: clamped_mass, damping_ratio: 0.02}
      bending_z: {EI: 450.0, modes: 2, shape: clamped_mass}
      foreshortening: true
      torsion: {GJ: 250.0, polar_inertia: 0.00012, modes: 1, shape: clamped_mass}
  - joint: {name: j3, axis: [0, 1, 0], rotor_inertia: 0.05}
  - body:
      name: elbow
      length: 0.04
      mass: 0.5
      first_moment: [0.01, 0.0, 0.0]
      inertia: {xx: 0.0004, yy: 0.0006, zz: 0.0006}
  - body:
      name: fore
      length: 0.45
      mass: 0.2
      flexible: {EI: 180.0, modes: 2, shape: clamped_mass, damping_ratio: 0.02}
      bending_z: {EI: 270.0, modes: 2, shape: clamped_mass}
      foreshortening: true
      torsion: {GJ: 150.0, polar_inertia: 0.00008, modes: 1, shape: clamped_mass}
payload:
  mass: 3.0
  first_moment: [0.15, 0.0, 0.0]
  inertia: {xx: 0.006, yy: 0.0135, zz: 0.0135}
gravity: [0.0, 0.0, -9.81]
