# The flexible UR5 (ur5_flexible.yaml: upper arm and forearm bending in two planes and twisting)
# moves its tool in all six task coordinates: a task quintic of the pose (the position on a line,
# the orientation on SO(3)) from F_r(-pi/8, -pi/4, pi/2, pi/2, pi/2, pi/2) to
# F_r(pi/8, -3pi/8, 3pi/8, 3pi/8, 3pi/8, 3pi/8) in 3 s, 8 s in all, 200 Hz, with the gains
# `flexarm tune` certifies for that motion over payloads x0.5 to x2 (bandwidth 20 rad/s, damping
# ratio 0.3, mu = 0.92). Gains are 6 x 6 over (x, y, z: N/m, N s/m; rx, ry, rz: N m/rad,
# N m s/rad).
name: ur5_pose
duration: 8.0
sample_rate: 200.0
substeps: 151   # 30 kHz RK4: 10 steps per period of the stiff links' fastest mode
trajectory:
  kind: task_quintic
  start: [-pi/8, -pi/4, pi/2, pi/2, pi/2, pi/2]
  end: [pi/8, -3*pi/8, 3*pi/8, 3*pi/8, 3*pi/8, 3*pi/8]
  move_time: 3.0
controller:
  mode: fixed
  mu: 0.92
  Kp: [[2393.0, 332.5, -779.6, -33.61, 104.8, 71.17], [332.5, 2794.0, 372.7, -161.7, 21.61, 157.6], [-779.6, 372.7, 2217.0, -103.8, -243.6, 2.678], [-33.61, -161.7, -103.8, 71.9, 26.43, -49.98], [104.8, 21.61, -243.6, 26.43, 123.7, 20.29], [71.17, 157.6, 2.678, -49.98, 20.29, 60.8]]
  Kd: [[71.79, 9.975, -23.39, -1.008, 3.145, 2.135], [9.975, 83.83, 11.18, -4.85, 0.6484, 4.729], [-23.39, 11.18, 66.5, -3.114, -7.308, 0.08033], [-1.008, -4.85, -3.114, 2.157, 0.7928, -1.5], [3.145, 0.6484, -7.308, 0.7928, 3.71, 0.6087], [2.135, 4.729, 0.08033, -1.5, 0.6087, 1.824]]
sensing: {model: ideal}
