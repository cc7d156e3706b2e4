# The paper's fixed-gain experiment (section 7.3 of the paper): a task-space quintic
# (eq. 52) from F_r(-pi/8, pi/4, 0) to F_r(pi/8, 7pi/16, pi/3) in 3 s, 6 s in all, mu = 0.92,
# 200 Hz, the arm starting at rest and undeflected at the initial pose.
name: paper_fixed
duration: 6.0
sample_rate: 200.0
integrator: dop853  # one 8th-order step a 5 ms period: 2.9 steps per period of the
substeps: 1         # fastest mode (70 Hz, joints free); DOP853's rule is 2, RK4's 10 (4 substeps)
trajectory:
  kind: task_quintic
  start: [-pi/8, pi/4, 0]
  end: [pi/8, 7*pi/16, pi/3]
  move_time: 3.0
controller:
  mode: fixed
  mu: 0.92
  Kp: [420.0, 560.0, 16.8]    # N/m, N/m, N m/rad
  Kd: [12.0, 16.0, 0.48]      # N/(m/s), N/(m/s), N m/(rad/s)
sensing: {model: ideal}
