# The spatial three-joint arm (spatial_3dof.yaml) moves back and forth, lifting and lowering its
# payload: the rigid image of a joint quintic (eqs. 53-54) between (-pi/8, -pi/4, pi/2) and
# (pi/8, -3pi/8, 3pi/8), 3 s moves and 2 s rests, 6 moves, 30 s in all, with the adaptive law
# (eqs. 44-49) and the gains `flexarm tune --mode adaptive` certifies at 400 Hz over payloads
# x0.9 to x1.1 (its adaptation gains). The outer links' mass, first moments along the links and
# inertias about the pitch and yaw axes (the payload lumped into link3) are adapted from zero,
# gravity's among them: the feedforward starts without the payload's weight; the rest are known.
name: spatial_adaptive
duration: 30.0
sample_rate: 400.0
substeps: 8     # 3.2 kHz RK4: 10 steps per period of the fastest mode (296 Hz, the torsion)
trajectory:
  kind: joint_quintic
  start: [-pi/8, -pi/4, pi/2]
  end: [pi/8, -3*pi/8, 3*pi/8]
  move_time: 3.0
  rest_time: 2.0
  moves: 6
controller:
  mode: adaptive
  mu: 0.5
  Kd: [[31.89, -0.7661, -2.286], [-0.7661, 30.35, 0.9467], [-2.286, 0.9467, 29.54]]   # N s/m
  Lambda: [7.186, 7.186, 7.186]   # 1/s
  adapt: [link2.mx, link2.Iyy, link3.m, link3.mx, link3.Iyy, link3.Izz]
  Gamma: [0.0007544, 0.003426, 2.855, 0.08359, 0.7799, 0.9199]
  initial: zero
sensing: {model: ideal}
