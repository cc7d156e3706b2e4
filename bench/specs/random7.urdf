<?xml version="1.0"?>
<!-- Made by: python bench/pinocchio_spatial.py, option write-specs (random7_urdf,
     numpy default_rng(7)): a random 7-joint spatial arm for the Pinocchio benchmark
     (no double hyphen: XML comments may not hold one). -->
<robot name="random7">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.093157 0.101988 0.012563" rpy="0 0 0"/>
      <mass value="2.7598"/>
      <inertia ixx="0.0201086923" ixy="-0.0014758045" ixz="0.00468062224" iyy="0.0138330757" iyz="0.00472340987" izz="0.0185365473"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="-0.023639 -0.005168 -0.011889" rpy="0 0 0"/>
      <mass value="1.5274"/>
      <inertia ixx="0.0079475497" ixy="-0.00119087619" ixz="-0.00121481876" iyy="0.0108168982" iyz="-0.000796136494" izz="0.00770247015"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="-0.178233 -0.071747 -0.106805" rpy="0 0 0"/>
      <mass value="0.8072"/>
      <inertia ixx="0.00588496962" ixy="-0.000437436951" ixz="-0.00169269434" iyy="0.0060468816" iyz="0.000114540236" izz="0.00494583451"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.027774 -0.010641 -0.194278" rpy="0 0 0"/>
      <mass value="2.4131"/>
      <inertia ixx="0.0190871635" ixy="0.00485074422" ixz="0.00248176056" iyy="0.0159011805" iyz="0.00218206699" izz="0.0149497918"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.062732 -0.142385 -0.016264" rpy="0 0 0"/>
      <mass value="2.0712"/>
      <inertia ixx="0.00402200967" ixy="0.000293618358" ixz="0.000652872217" iyy="0.00426102275" iyz="-0.000576693471" izz="0.00344262119"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.006194 -0.059247 0.051972" rpy="0 0 0"/>
      <mass value="1.3502"/>
      <inertia ixx="0.0109474631" ixy="-0.00190926577" ixz="6.11316926e-05" iyy="0.00777794247" iyz="0.000187878441" izz="0.0118057143"/>
    </inertial>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0.001489 -0.068707 0.01511" rpy="0 0 0"/>
      <mass value="2.6955"/>
      <inertia ixx="0.0212075349" ixy="-0.00632585499" ixz="-0.00306382064" iyy="0.0155199251" iyz="-0.0033282573" izz="0.0190871607"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.000508 0.123459 -0.11329" rpy="-0.159867 0.298843 -0.395788"/>
    <axis xyz="0.365306944 -0.134162374 0.92116844"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.18595 0.135478 0.040016" rpy="0.003639 0.042798 0.3964"/>
    <axis xyz="-0.182649498 0.83769102 -0.514696917"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="-0.092726 -0.011836 -0.063812" rpy="-0.371456 0.011911 -0.027035"/>
    <axis xyz="-0.129845658 -0.011690589 0.991465297"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.250624 -0.078252 -0.160274" rpy="-0.239515 -0.104371 -0.397013"/>
    <axis xyz="0.250480013 0.967604717 -0.03163662"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.026181 0.015117 -0.290346" rpy="0.193417 -0.326804 0.032915"/>
    <axis xyz="0.019774392 -0.106277833 0.994139827"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.105481 -0.165956 0.010311" rpy="-0.27984 0.25307 -0.096443"/>
    <axis xyz="0.120860598 0.985096281 -0.122384776"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.090381 -0.206137 0.056625" rpy="-0.208349 -0.078001 -0.322637"/>
    <axis xyz="0.313582067 -0.362405348 0.877683685"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="3"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link7"/>
    <child link="tool"/>
    <origin xyz="0.030153 -0.092869 -0.021589" rpy="-0.294707 0.276059 0.355959"/>
  </joint>
</robot>
