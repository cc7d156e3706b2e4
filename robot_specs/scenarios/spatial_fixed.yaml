# The spatial three-joint arm (spatial_3dof.yaml) lifts its 3 kg payload against gravity and
# turns it: a task quintic of the tip's position from F_r(-pi/8, -pi/4, pi/2) to
# F_r(pi/8, -3pi/8, 3pi/8) in 3 s (the base turns 45 degrees, the shoulder lifts, the elbow
# opens; the tip rises 0.47 m), 6 s in all, 200 Hz, with the gains `flexarm tune` certifies for
# that motion over payloads x0.5 to x2. The feedforward carries the rigid robot's gravity at the
# fictitious joints, made the arm's own at rest (its links sag under their weight).
name: spatial_fixed
duration: 6.0
sample_rate: 200.0
substeps: 15    # 3 kHz RK4: 10 steps per period of the fastest mode (296 Hz, the torsion of the links)
trajectory:
  kind: task_quintic
  start: [-pi/8, -pi/4, pi/2]
  end: [pi/8, -3*pi/8, 3*pi/8]
  move_time: 3.0
controller:
  mode: fixed
  mu: 0.5
  Kp: [[129.0, -3.099, -9.247], [-3.099, 122.8, 3.83], [-9.247, 3.83, 119.5]]   # N/m
  Kd: [[14.36, -0.3449, -1.029], [-0.3449, 13.67, 0.4262], [-1.029, 0.4262, 13.3]]   # N/(m/s)
sensing: {model: ideal}
