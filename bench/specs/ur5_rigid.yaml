# Made by: flexarm import-urdf "$(python -c "import importlib.metadata as m; print(m.distribution('example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf'))")" --tip tool0 --name ur5_rigid -o bench/specs/ur5_rigid.yaml
# from the URDF ur5_robot.urdf (robot 'ur5'): base frame world, end effector the frame of tool0;
# revolute joints as spec joints (rotor inertia 0: URDF has none), the links rigidly attached to each
# moving link merged into one rigid body in its frame (mass, first moment, inertia about its origin):
#   shoulder_link: alone
#   upper_arm_link: alone
#   forearm_link: alone
#   wrist_1_link: alone
#   wrist_2_link: alone
#   wrist_3_link: ee_link, tool0
#
# The URDF is pip's example-robot-data (pip install example-robot-data): the command above finds
# it where pip put it. Run it from the repository's top folder. The rigid UR5 of the Pinocchio
# benchmark (bench/pinocchio_spatial.py), checked there to be what the command writes.
name: ur5_rigid
chain:
  # the fixed base world through base_link (massless: it does not move)
  - body:
      name: world
      length: 0.089159
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.089159]
  - joint: {name: shoulder_pan_joint, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.28318530718, upper_limit: 6.28318530718, torque_limit: 150.0, velocity_limit: 3.15}
  # link shoulder_link
  - body:
      name: shoulder_link
      length: 0.13585
      mass: 3.7
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.010267495893, yy: 0.010267495893, zz: 0.00666, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.13585, 0.0]
      rotation: [0.0, 1.57079632679, 0.0]
  - joint: {name: shoulder_lift_joint, axis: [0.0, 1.0, 0.0], rotor_inertia: 0.0, lower_limit: -6.28318530718, upper_limit: 6.28318530718, torque_limit: 150.0, velocity_limit: 3.15}
  # link upper_arm_link
  - body:
      name: upper_arm_link
      length: 0.44153492500593877
      mass: 8.393
      first_moment: [0.0, 0.0, 2.3500400000000004]
      inertia: {xx: 0.8849018759100001, yy: 0.8849018759100001, zz: 0.0151074, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, -0.1197, 0.425]
  - joint: {name: elbow_joint, axis: [0.0, 1.0, 0.0], rotor_inertia: 0.0, lower_limit: -3.14159265359, upper_limit: 3.14159265359, torque_limit: 150.0, velocity_limit: 3.15}
  # link forearm_link
  - body:
      name: forearm_link
      length: 0.39225
      mass: 2.275
      first_moment: [0.0, 0.0, 0.56875]
      inertia: {xx: 0.19163081355599998, yy: 0.19163081355599998, zz: 0.004095, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.39225]
      rotation: [0.0, 1.57079632679, 0.0]
  - joint: {name: wrist_1_joint, axis: [0.0, 1.0, 0.0], rotor_inertia: 0.0, lower_limit: -6.28318530718, upper_limit: 6.28318530718, torque_limit: 28.0, velocity_limit: 3.2}
  # link wrist_1_link
  - body:
      name: wrist_1_link
      length: 0.093
      mass: 1.219
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.111172755531, yy: 0.111172755531, zz: 0.21942, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.093, 0.0]
  - joint: {name: wrist_2_joint, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.28318530718, upper_limit: 6.28318530718, torque_limit: 28.0, velocity_limit: 3.2}
  # link wrist_2_link
  - body:
      name: wrist_2_link
      length: 0.09465
      mass: 1.219
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.111172755531, yy: 0.111172755531, zz: 0.21942, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.09465]
  - joint: {name: wrist_3_joint, axis: [0.0, 1.0, 0.0], rotor_inertia: 0.0, lower_limit: -6.28318530718, upper_limit: 6.28318530718, torque_limit: 28.0, velocity_limit: 3.2}
  # link wrist_3_link, merged with ee_link, tool0
  - body:
      name: wrist_3_link
      length: 0.0823
      mass: 0.1879
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0171364731454, yy: 0.0171364731454, zz: 0.033822, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0823, 0.0]
      rotation: [-1.57079632679, 0.0, 0.0]
payload: {mass: 0.0}
end_effector: {offset: [0.0, 0.0, 0.0]}
gravity: [0.0, 0.0, -9.81]
