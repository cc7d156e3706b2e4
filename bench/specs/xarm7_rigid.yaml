# Made by: flexarm import-urdf "$(python -c "import importlib.metadata as m; print(m.distribution('example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/robots/xarm_description/urdf/xarm7.urdf'))")" --tip link7 --name xarm7_rigid -o bench/specs/xarm7_rigid.yaml
# from the URDF xarm7.urdf (robot 'UF_ROBOT'): base frame world, end effector the frame of link7;
# revolute joints as spec joints (rotor inertia 0: URDF has none), the links rigidly attached to each
# moving link merged into one rigid body in its frame (mass, first moment, inertia about its origin):
#   link1: alone
#   link2: alone
#   link3: alone
#   link4: alone
#   link5: alone
#   link6: alone
#   link7: link_eef
#
# The URDF is pip's example-robot-data (pip install example-robot-data): the command above finds
# it where pip put it. Run it from the repository's top folder. The rigid xArm7 of the Pinocchio
# benchmark (bench/pinocchio_spatial.py), checked there to be what the command writes. Its
# joints' rpy are the URDF's 1.5708, not pi/2: the axes are 3.7e-6 rad off perpendicular.
name: xarm7_rigid
chain:
  # the fixed base world through link_base (massless: it does not move)
  - body:
      name: world
      length: 0.267
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.267]
  - joint: {name: joint1, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.283185307179586, upper_limit: 6.283185307179586, torque_limit: 50.0, velocity_limit: 3.14}
  # link link1
  - body:
      name: link1
      length: 0.0
      mass: 2.382
      first_moment: [-0.00047640000000000003, 0.0691971, -0.029370060000000003]
      inertia: {xx: 0.0080628085948, yy: 0.0053188281198, zz: 0.005326925035, xy: -1.950579999999998e-06, xz: -7.490120000000003e-07, yz: -2.0177756999999815e-05}
      offset: [0.0, 0.0, 0.0]
      rotation: [-1.5708, 0.0, 0.0]
  - joint: {name: joint2, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -2.059, upper_limit: 2.0944, torque_limit: 50.0, velocity_limit: 3.14}
  # link link2
  - body:
      name: link2
      length: 0.293
      mass: 1.869
      first_moment: [0.00041118000000000003, -0.24027864000000002, 0.03242715]
      inertia: {xx: 0.0410517330109, yy: 0.004387421512100004, zz: 0.038455981418, xy: 5.4402300800000005e-05, xz: -1.573973e-06, yz: 0.000997274404}
      offset: [0.0, -0.293, 0.0]
      rotation: [1.5708, 0.0, 0.0]
  - joint: {name: joint3, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.283185307179586, upper_limit: 6.283185307179586, torque_limit: 30.0, velocity_limit: 3.14}
  # link link3
  - body:
      name: link3
      length: 0.0525
      mass: 1.6383
      first_moment: [0.07634478000000001, -0.040351329, -0.012582144000000002]
      inertia: {xx: 0.00420003409919, yy: 0.006299127613920001, zz: 0.00721391998127, xy: 0.0021887419314000002, xz: 1.7979104000001751e-06, yz: 2.899479327999997e-05}
      offset: [0.0525, 0.0, 0.0]
      rotation: [1.5708, 0.0, 0.0]
  - joint: {name: joint4, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -0.19198, upper_limit: 3.927, torque_limit: 30.0, velocity_limit: 3.14}
  # link link4
  - body:
      name: link4
      length: 0.35115879598836763
      mass: 1.7269
      first_moment: [0.12169464300000002, -0.19988867500000002, 0.020722800000000003]
      inertia: {xx: 0.02927478773125, yy: 0.012421525092209996, zz: 0.03714537562346, xy: 0.01545727492725, xz: -0.0005789057160000001, yz: 0.0006365091}
      offset: [0.0775, -0.3425, 0.0]
      rotation: [1.5708, 0.0, 0.0]
  - joint: {name: joint5, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.283185307179586, upper_limit: 6.283185307179586, torque_limit: 30.0, velocity_limit: 3.14}
  # link link5
  - body:
      name: link5
      length: 0.0
      mass: 1.3203
      first_moment: [-0.00042249600000000007, 0.021177612, -0.0343278]
      inertia: {xx: 0.00657886169648, yy: 0.00587055799872, zz: 0.0017022240952, xy: 2.1893835839999998e-05, xz: -1.1353895999999999e-05, yz: 0.0003292979119999999}
      offset: [0.0, 0.0, 0.0]
      rotation: [1.5708, 0.0, 0.0]
  - joint: {name: joint6, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -1.69297, upper_limit: 3.141592653589793, torque_limit: 20.0, velocity_limit: 3.14}
  # link link6
  - body:
      name: link6
      length: 0.12322743201089602
      mass: 1.325
      first_moment: [0.08571424999999999, 0.04343349999999999, 0.028368249999999998]
      inertia: {xx: 0.0035056143625000003, yy: 0.008055919065, zz: 0.0093338049625, xy: -0.0032977131149999994, xz: -0.0015398420924999997, yz: -0.0007824212349999998}
      offset: [0.076, 0.097, 0.0]
      rotation: [-1.5708, 0.0, 0.0]
  - joint: {name: joint7, axis: [0.0, 0.0, 1.0], rotor_inertia: 0.0, lower_limit: -6.283185307179586, upper_limit: 6.283185307179586, torque_limit: 20.0, velocity_limit: 3.14}
  # link link7, merged with link_eef
  - body:
      name: link7
      length: 0.0
      mass: 0.17
      first_moment: [0.0, -0.0011509, -0.0018666000000000002]
      inertia: {xx: 0.00012128686099999999, yy: 7.9195268e-05, zz: 0.00013979159300000002, xy: 0.0, xz: 0.0, yz: -1.6236882e-05}
      offset: [0.0, 0.0, 0.0]
payload: {mass: 0.0}
end_effector: {offset: [0.0, 0.0, 0.0]}
gravity: [0.0, 0.0, -9.81]
