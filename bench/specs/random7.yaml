# Made by: flexarm import-urdf bench/specs/random7.urdf --tip tool --name random7 -o bench/specs/random7.yaml
# from the URDF random7.urdf (robot 'random7'): base frame base, end effector the frame of tool;
# revolute joints as spec joints (rotor inertia 0: URDF has none), the links rigidly attached to each
# moving link merged into one rigid body in its frame (mass, first moment, inertia about its origin):
#   link1: alone
#   link2: alone
#   link3: alone
#   link4: alone
#   link5: alone
#   link6: alone
#   link7: tool
name: random7
chain:
  # the fixed base base (massless: it does not move)
  - body:
      name: base
      length: 0.16756194927548437
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.000508, 0.123459, -0.11329]
      rotation: [-0.15986700000000004, 0.298843, -0.39578800000000003]
  - joint: {name: joint1, axis: [0.365306944, -0.134162374, 0.92116844], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link1
  - body:
      name: link1
      length: 0.2335229565588788
      mass: 2.7598
      first_moment: [0.2570946886, 0.28146648239999994, 0.03467136739999999]
      inertia: {xx: 0.04925047229565739, yy: 0.038218821994556396, zz: 0.07119292081292139, xy: -0.027696377600936798, xz: 0.0014507416671181994, yz: 0.0011873464516088004}
      offset: [0.18595, 0.135478, 0.040016]
      rotation: [0.0036390000000000007, 0.042797999999999996, 0.39640000000000003]
  - joint: {name: joint2, axis: [-0.182649498, 0.83769102, -0.514696917], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link2
  - body:
      name: link2
      length: 0.11318203618949431
      mass: 1.5274
      first_moment: [-0.0361062086, -0.0078936032, -0.018159258600000002]
      inertia: {xx: 0.008204239266833, yy: 0.0118863082905908, zz: 0.008596778956433, xy: -0.0013774730760448, xz: -0.0016440854740454001, yz: -0.0008899835424448}
      offset: [-0.092726, -0.011836, -0.063812]
      rotation: [-0.371456, 0.011911, -0.027035]
  - joint: {name: joint3, axis: [-0.129845658, -0.011690589, 0.991465297], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link3
  - body:
      name: link3
      length: 0.3076093625948339
      mass: 0.8072
      first_moment: [-0.1438696776, -0.05791417840000001, -0.086212996]
      inertia: {xx: 0.019248117215444803, yy: 0.0408971848854608, zz: 0.0347433273153456, xy: -0.0107596547097672, xz: -0.017058695256068, yz: -0.0060709835880120005}
      offset: [-0.250624, -0.078252, -0.160274]
      rotation: [-0.239515, -0.10437099999999999, -0.39701299999999995]
  - joint: {name: joint4, axis: [0.250480013, 0.967604717, -0.03163662], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link4
  - body:
      name: link4
      length: 0.2919156867419084
      mass: 2.4131
      first_moment: [0.06702143940000001, -0.0256777971, -0.46881224180000003]
      inertia: {xx: 0.11044030565136151, yy: 0.108842538670316, zz: 0.0170844826968367, xy: 0.0055639193566554, xz: 0.015502551763753203, yz: -0.0028065640749938008}
      offset: [0.026181, 0.015117, -0.290346]
      rotation: [0.19341699999999998, -0.32680400000000004, 0.032915]
  - joint: {name: joint5, axis: [0.019774392, -0.106277833, 0.994139827], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link5
  - body:
      name: link5
      length: 0.19691102563848475
      mass: 2.0712
      first_moment: [0.1299305184, -0.29490781200000005, -0.033685996800000007]
      inertia: {xx: 0.04656032753357521, yy: 0.012959693082224003, zz: 0.053583871281888816, xy: 0.018793775220384, xz: 0.0027660621682576002, yz: -0.005373074125368001}
      offset: [0.105481, -0.165956, 0.010311]
      rotation: [-0.2798399999999999, 0.25307, -0.096443]
  - joint: {name: joint6, axis: [0.120860598, 0.985096281, -0.122384776], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link6
  - body:
      name: link6
      length: 0.23209390029684104
      mass: 1.3502
      first_moment: [0.0083631388, -0.07999529940000001, 0.0701725944]
      inertia: {xx: 0.019333954679708602, yy: 0.011476753827884, zz: 0.016596997085279, xy: -0.0014137748855164, xz: -0.0003735173571136, yz: 0.004345394141416801}
      offset: [0.090381, -0.206137, 0.056625]
      rotation: [-0.208349, -0.078001, -0.322637]
  - joint: {name: joint7, axis: [0.313582067, -0.362405348, 0.877683685], rotor_inertia: 0.0, lower_limit: -3.14159265, upper_limit: 3.14159265, torque_limit: 100.0, velocity_limit: 3.0}
  # link link7, merged with tool
  - body:
      name: link7
      length: 0.09999969745454232
      mass: 2.6955
      first_moment: [0.0040135995, -0.1851997185, 0.040729005]
      inertia: {xx: 0.034547467224529504, yy: 0.0161413166152055, zz: 0.031817654008635, xy: -0.0060500926091535, xz: -0.003124466128445, yz: -0.0005298895534649999}
      offset: [0.030153, -0.092869, -0.021589]
      rotation: [-0.29470700000000005, 0.27605900000000005, 0.3559590000000001]
payload: {mass: 0.0}
end_effector: {offset: [0.0, 0.0, 0.0]}
gravity: [0.0, 0.0, -9.81]
