# Made by: flexarm import-urdf "$(python -c "import importlib.metadata as m; print(m.distribution('example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf'))")" --tip tool0 --flexible upper_arm_link:EI=3.17e4,EIz=3.17e4,GJ=2.36e4,polar_inertia=0.0355,modes=2,damping_ratio=0.02 --flexible forearm_link:EI=1.53e4,EIz=1.53e4,GJ=1.14e4,polar_inertia=0.0104,modes=2,damping_ratio=0.02 --name ur5_flexible -o robot_specs/ur5_flexible.yaml
# from the URDF ur5_robot.urdf (robot 'ur5'): base frame world, end effector the frame of tool0;
# revolute joints as spec joints (rotor inertia 0: URDF has none), the links rigidly attached to each
# moving link merged into one rigid body in its frame (mass, first moment, inertia about its origin):
#   shoulder_link: alone
#   upper_arm_link (a flexible beam; the rest rigid): alone
#   forearm_link (a flexible beam; the rest rigid): alone
#   wrist_1_link: alone
#   wrist_2_link: alone
#   wrist_3_link: ee_link, tool0
#
# The URDF is pip's example-robot-data (pip install example-robot-data): the command above finds
# it where pip put it, <site-packages>/cmeel.prefix/share/example-robot-data/robots/ur_description/
# urdf/ur5_robot.urdf. Run it from the repository's top folder.
#
# The UR5's upper arm and forearm as flexible beams (flexarm import-urdf's rule: each along the
# link's +z axis, which carries the offset to the next joint: 0.425 m and 0.39225 m), bending in
# both planes (2 clamped_mass modes each) and twisting (1 mode); every other link rigid, as in
# the URDF. The numbers are estimates, not measurements of a UR5:
# * the links as aluminium tubes (E = 70 GPa, G = 26 GPa): the upper arm 70 mm outside
#   diameter with a 4 mm wall, the forearm 60 mm with 3 mm (UR5 tubes are about 60-80 mm across;
#   the wall thicknesses are a guess). I = pi/64 (D^4 - d^4): 4.53e-7 and 2.19e-7 m^4, so
#   EI = EIz = 3.17e4 and 1.53e4 N m^2 (a round tube is as stiff in both planes), and
#   GJ = G 2I = 2.36e4 and 1.14e4 N m^2.
# * each beam's mass is the URDF link's (8.393 and 2.275 kg: motors, housings and tube),
#   spread uniformly, which replaces the URDF's rigid inertia of the link (its centre of mass
#   moves from 0.28 m to 0.2125 m along the upper arm, from 0.25 m to 0.196 m along the forearm);
#   polar_inertia, the inertia per unit length about the beam's axis, is the URDF's own:
#   izz / length = 0.0151074 / 0.425 = 0.0355 and 0.004095 / 0.39225 = 0.0104 kg m (the URDF's
#   cylinders of radius 0.06 m).
# * damping_ratio 0.02: bolted aluminium structure, 1-2 %.
# The joints' compliance (harmonic drives), which dominates a real UR5's lowest modes, is not in
# this model: the links' alone are.
name: ur5_flexible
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
  # turns upper_arm_link's frame so the beam's x is its +z axis
  - body:
      name: upper_arm_link_root
      length: 0.0
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.0]
      rotation: [0.0, -1.5707963267948966, 0.0]
  # link upper_arm_link as a uniform beam along its +z axis, its mass from the URDF; the URDF's rigid inertia of upper_arm_link is replaced by the beam's
  - body:
      name: upper_arm_link
      length: 0.425
      mass: 8.393
      flexible: {EI: 31700.0, modes: 2, shape: clamped_mass, damping_ratio: 0.02}
      bending_z: {EI: 31700.0, modes: 2, shape: clamped_mass}
      torsion: {GJ: 23600.0, polar_inertia: 0.0355, modes: 1, shape: clamped_mass}
  # turns back from the beam's tip to the next frame
  - body:
      name: upper_arm_link_tip
      length: 0.1197
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, -0.1197, 0.0]
      rotation: [0.0, 1.5707963267948966, 0.0]
  - joint: {name: elbow_joint, axis: [0.0, 1.0, 0.0], rotor_inertia: 0.0, lower_limit: -3.14159265359, upper_limit: 3.14159265359, torque_limit: 150.0, velocity_limit: 3.15}
  # turns forearm_link's frame so the beam's x is its +z axis
  - body:
      name: forearm_link_root
      length: 0.0
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.0]
      rotation: [0.0, -1.5707963267948966, 0.0]
  # link forearm_link as a uniform beam along its +z axis, its mass from the URDF; the URDF's rigid inertia of forearm_link is replaced by the beam's
  - body:
      name: forearm_link
      length: 0.39225
      mass: 2.275
      flexible: {EI: 15300.0, modes: 2, shape: clamped_mass, damping_ratio: 0.02}
      bending_z: {EI: 15300.0, modes: 2, shape: clamped_mass}
      torsion: {GJ: 11400.0, polar_inertia: 0.0104, modes: 1, shape: clamped_mass}
  # turns back from the beam's tip to the next frame
  - body:
      name: forearm_link_tip
      length: 0.0
      mass: 0.0
      first_moment: [0.0, 0.0, 0.0]
      inertia: {xx: 0.0, yy: 0.0, zz: 0.0, xy: 0.0, xz: 0.0, yz: 0.0}
      offset: [0.0, 0.0, 0.0]
      rotation: [0.0, 3.1415926535848966, 0.0]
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
