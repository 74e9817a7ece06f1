<?xml version="1.0"?>
<!-- Sony AIBO ERS-7, simplified for the gaitfmu plant. Written from the numbers in
     shared/reference/ers7.md (Webots ERS-7 model numbers, Tekkotsu geometry); see models/README.md.
     Frame: x forward, y left, z up. All joints at 0 = legs straight down.
     Head, neck, ears and tail are folded into the trunk (no head joints). -->
<robot name="ers7">
  <!-- trunk 0.613 kg, CoM (0,0,-0.02), plus head/neck/ears/tail 0.231 kg folded in: 0.844 kg, CoM (0.0365,0,0.0093).
       Inertia: solid box 0.22 x 0.10 x 0.09 m of 0.844 kg about the CoM. -->
  <link name="trunk">
    <inertial>
      <origin xyz="0.0365 0 0.0093" rpy="0 0 0"/>
      <mass value="0.844"/>
      <inertia ixx="0.00127303" ixy="0" ixz="0" iyy="0.00397383" iyz="0" izz="0.00410747"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.22 0.10 0.09"/></geometry>
    </collision>
  </link>
  <!-- ===== FL leg ===== -->
  <link name="FL_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
  </link>
  <link name="FL_upper">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="3.2012e-05" ixy="0" ixz="0" iyy="3.2012e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
  </link>
  <link name="FL_lower">
    <inertial>
      <origin xyz="-0.00126603 0 -0.03998" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="2.455e-05" ixy="0" ixz="0" iyy="2.455e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
    <collision>
      <origin xyz="-0.0019 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.017"/></geometry>
    </collision>
  </link>
  <joint name="FL_J1" type="revolute">
    <parent link="trunk"/>
    <child link="FL_shoulder"/>
    <origin xyz="0.065 0.0625 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.35619" effort="5.4542" velocity="2.81"/>
  </joint>
  <joint name="FL_J2" type="revolute">
    <parent link="FL_shoulder"/>
    <child link="FL_upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.62316" effort="5.4542" velocity="2.5"/>
  </joint>
  <joint name="FL_J3" type="revolute">
    <parent link="FL_upper"/>
    <child link="FL_lower"/>
    <origin xyz="0.009 0.0047 -0.0695" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.523599" upper="2.21657" effort="5.4542" velocity="2.84"/>
  </joint>
  <!-- ===== FR leg ===== -->
  <link name="FR_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
  </link>
  <link name="FR_upper">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="3.2012e-05" ixy="0" ixz="0" iyy="3.2012e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
  </link>
  <link name="FR_lower">
    <inertial>
      <origin xyz="-0.00126603 0 -0.03998" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="2.455e-05" ixy="0" ixz="0" iyy="2.455e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
    <collision>
      <origin xyz="-0.0019 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.017"/></geometry>
    </collision>
  </link>
  <joint name="FR_J1" type="revolute">
    <parent link="trunk"/>
    <child link="FR_shoulder"/>
    <origin xyz="0.065 -0.0625 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.35619" effort="5.4542" velocity="2.81"/>
  </joint>
  <joint name="FR_J2" type="revolute">
    <parent link="FR_shoulder"/>
    <child link="FR_upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.261799" upper="1.62316" effort="5.4542" velocity="2.5"/>
  </joint>
  <joint name="FR_J3" type="revolute">
    <parent link="FR_upper"/>
    <child link="FR_lower"/>
    <origin xyz="0.009 -0.0047 -0.0695" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.523599" upper="2.21657" effort="5.4542" velocity="2.84"/>
  </joint>
  <!-- ===== HL leg ===== -->
  <link name="HL_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
  </link>
  <link name="HL_upper">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="3.2012e-05" ixy="0" ixz="0" iyy="3.2012e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
  </link>
  <link name="HL_lower">
    <inertial>
      <origin xyz="0.00790309 0 -0.0392115" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="2.89643e-05" ixy="0" ixz="0" iyy="2.89643e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
    <collision>
      <origin xyz="0.013 0 -0.0645" rpy="0 0 0"/>
      <geometry><sphere radius="0.017"/></geometry>
    </collision>
  </link>
  <joint name="HL_J1" type="revolute">
    <parent link="trunk"/>
    <child link="HL_shoulder"/>
    <origin xyz="-0.065 0.0625 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.35619" upper="2.0944" effort="5.4542" velocity="2.81"/>
  </joint>
  <joint name="HL_J2" type="revolute">
    <parent link="HL_shoulder"/>
    <child link="HL_upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.62316" effort="5.4542" velocity="2.5"/>
  </joint>
  <joint name="HL_J3" type="revolute">
    <parent link="HL_upper"/>
    <child link="HL_lower"/>
    <origin xyz="-0.009 0.0047 -0.0695" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.523599" upper="2.21657" effort="5.4542" velocity="2.84"/>
  </joint>
  <!-- ===== HR leg ===== -->
  <link name="HR_shoulder">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
  </link>
  <link name="HR_upper">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="3.2012e-05" ixy="0" ixz="0" iyy="3.2012e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
  </link>
  <link name="HR_lower">
    <inertial>
      <origin xyz="0.00790309 0 -0.0392115" rpy="0 0 0"/>
      <mass value="0.073"/>
      <inertia ixx="2.89643e-05" ixy="0" ixz="0" iyy="2.89643e-05" iyz="0" izz="5.256e-06"/>
    </inertial>
    <collision>
      <origin xyz="0.013 0 -0.0645" rpy="0 0 0"/>
      <geometry><sphere radius="0.017"/></geometry>
    </collision>
  </link>
  <joint name="HR_J1" type="revolute">
    <parent link="trunk"/>
    <child link="HR_shoulder"/>
    <origin xyz="-0.065 -0.0625 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.35619" upper="2.0944" effort="5.4542" velocity="2.81"/>
  </joint>
  <joint name="HR_J2" type="revolute">
    <parent link="HR_shoulder"/>
    <child link="HR_upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.261799" upper="1.62316" effort="5.4542" velocity="2.5"/>
  </joint>
  <joint name="HR_J3" type="revolute">
    <parent link="HR_upper"/>
    <child link="HR_lower"/>
    <origin xyz="-0.009 -0.0047 -0.0695" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.523599" upper="2.21657" effort="5.4542" velocity="2.84"/>
  </joint>
</robot>
