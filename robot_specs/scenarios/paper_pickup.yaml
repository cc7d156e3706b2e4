# A pick-up on the paper's arm (Table I) with one build: the arm moves empty from
# F_r(-pi/8, pi/4, 0) to F_r(pi/8, 7pi/16, pi/3) in 3 s, grasps the 8.66 kg payload at rest
# (t = 4 s) and carries it back in 3 s (t = 5 to 8 s), then holds. The payload is a runtime
# parameter of the emitted code (the spec's default `runtime:`), so the plant's changes at the
# grasp, and the fixed-gain controller is told: its known payload and rigid parameters become the
# new ones. The paper's fixed gains and mu, 200 Hz, ideal sensing.
name: paper_pickup
duration: 14.0
sample_rate: 200.0
integrator: dop853  # one 8th-order step a period, as the paper's experiments
substeps: 1
trajectory:
  kind: task_quintic
  start: [-pi/8, pi/4, 0]
  end: [pi/8, 7*pi/16, pi/3]
  move_time: 3.0
  rest_time: 2.0
  moves: 2
controller:
  mode: fixed
  mu: 0.92
  Kp: [420.0, 560.0, 16.8]    # N/m, N/m, N m/rad
  Kd: [12.0, 16.0, 0.48]      # N/(m/s), N/(m/s), N m/(rad/s)
events:
  - {time: 0.0, action: release, mu: 0.5}             # the run starts empty
  - {time: 4.0, action: grasp, told: true, mu: 0.92}  # the spec's payload, 8.66 kg
settle_time: 4.0    # s after the last move: the loaded arm's slowest mode decays for 4 s
sensing: {model: ideal}
