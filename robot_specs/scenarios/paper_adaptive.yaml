# The paper's adaptive experiment (section 7.4 of the paper): the rigid image of the
# joint quintic (eqs. 53-54) between (pi/4, pi/4, 0) and (7pi/16, 7pi/16, pi/3), 3 s moves and 3 s
# rests, back and forth, 8 moves; all ten parameters adapted from zero.
name: paper_adaptive
duration: 48.0
sample_rate: 200.0
integrator: dop853  # one 8th-order step a 5 ms period: 2.9 steps per period of the
substeps: 1         # fastest mode (70 Hz, joints free); DOP853's rule is 2, RK4's 10 (4 substeps)
trajectory:
  kind: joint_quintic
  start: [pi/4, pi/4, 0]
  end: [7*pi/16, 7*pi/16, pi/3]
  move_time: 3.0
  rest_time: 3.0
  moves: 8
controller:
  mode: adaptive
  mu: 0.92
  Kd: [22.7, 35.2, 0.97]
  Lambda: [1.0, 1.0, 1.0]
  adapt: [link2.m, link3.m, link1.Izz, link2.Izz, link3.Izz, link2.mx, link3.mx, rotor1.I, rotor2.I, rotor3.I]
  Gamma: [14, 10, 8, 0.7, 0.05, 15, 1, 8, 7, 2]
  initial: zero
sensing: {model: ideal}
