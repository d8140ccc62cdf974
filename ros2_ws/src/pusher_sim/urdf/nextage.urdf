<?xml version="1.0"?>
<!--
  Kawada Nextage Open, written by this project from the facts in shared/nextage/KINEMATICS.md
  (joint origins, axes, position limits; velocity limits of the real robot in rad/s, with
  the published deg/s beside each). Visuals are plain boxes, cylinders and spheres.

  effort="0": the URDF format requires the attribute; no effort limit is published and
  nothing here simulates dynamics.

  Two fixed frames are added for the pushing cell:
  - `table`: the table surface (z = 0 of this frame), posed in WAIST;
  - `tool`: the tip of a rod below the right flange; its +z axis points out of the tip,
    so "pointing down" means tool +z = table -z.
  The values below are the defaults of config/robot.yaml and config/nextage_sim.yaml;
  nextage_sim rewrites both frames from its configuration before it publishes
  /robot_description, and a test checks that this file matches the defaults.
-->
<robot name="nextage">
  <material name="body_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="arm_grey"><color rgba="0.70 0.72 0.75 1"/></material>
  <material name="table_wood"><color rgba="0.76 0.60 0.42 1"/></material>
  <material name="tool_red"><color rgba="0.85 0.15 0.10 1"/></material>

  <link name="WAIST">
    <visual>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.10"/></geometry>
      <material name="body_white"/>
    </visual>
  </link>

  <joint name="CHEST_JOINT0" type="revolute">
    <parent link="WAIST"/>
    <child link="CHEST_JOINT0_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.84489" upper="2.84489" velocity="1.9198621771937625" effort="0"/>  <!-- 110 deg/s -->
  </joint>
  <link name="CHEST_JOINT0_Link">
    <visual>
      <origin xyz="-0.02 0 0.24" rpy="0 0 0"/>
      <geometry><box size="0.20 0.26 0.44"/></geometry>
      <material name="body_white"/>
    </visual>
  </link>

  <joint name="HEAD_JOINT0" type="revolute">
    <parent link="CHEST_JOINT0_Link"/>
    <child link="HEAD_JOINT0_Link"/>
    <origin xyz="0 0 0.5695" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.22173" upper="1.22173" velocity="2.6179938779914944" effort="0"/>  <!-- 150 deg/s -->
  </joint>
  <link name="HEAD_JOINT0_Link">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.10"/></geometry>
      <material name="body_white"/>
    </visual>
  </link>

  <joint name="HEAD_JOINT1" type="revolute">
    <parent link="HEAD_JOINT0_Link"/>
    <child link="HEAD_JOINT1_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349066" upper="1.22173" velocity="4.363323129985824" effort="0"/>  <!-- 250 deg/s -->
  </joint>
  <link name="HEAD_JOINT1_Link">
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.14 0.18 0.12"/></geometry>
      <material name="body_white"/>
    </visual>
  </link>

  <!-- right arm -->
  <joint name="RARM_JOINT0" type="revolute">
    <parent link="CHEST_JOINT0_Link"/>
    <child link="RARM_JOINT0_Link"/>
    <origin xyz="0 -0.145 0.370296" rpy="0.261799 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="1.53589" velocity="3.001966313430247" effort="0"/>  <!-- 172 deg/s -->
  </joint>
  <link name="RARM_JOINT0_Link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="RARM_JOINT1" type="revolute">
    <parent link="RARM_JOINT0_Link"/>
    <child link="RARM_JOINT1_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.44346" upper="1.0472" velocity="2.321287905152458" effort="0"/>  <!-- 133 deg/s -->
  </joint>
  <link name="RARM_JOINT1_Link">
    <visual>
      <origin xyz="0 -0.0475 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.095"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.095 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.25"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="RARM_JOINT2" type="revolute">
    <parent link="RARM_JOINT1_Link"/>
    <child link="RARM_JOINT2_Link"/>
    <origin xyz="0 -0.095 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.75762" upper="0" velocity="3.7524578917878086" effort="0"/>  <!-- 215 deg/s -->
  </joint>
  <link name="RARM_JOINT2_Link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.015 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="RARM_JOINT3" type="revolute">
    <parent link="RARM_JOINT2_Link"/>
    <child link="RARM_JOINT3_Link"/>
    <origin xyz="-0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.87979" upper="1.8326" velocity="4.60766922526503" effort="0"/>  <!-- 264 deg/s -->
  </joint>
  <link name="RARM_JOINT3_Link">
    <visual>
      <origin xyz="0 0 -0.1175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.235"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="RARM_JOINT4" type="revolute">
    <parent link="RARM_JOINT3_Link"/>
    <child link="RARM_JOINT4_Link"/>
    <origin xyz="0 0 -0.235" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.74533" upper="1.74533" velocity="3.9095375244672983" effort="0"/>  <!-- 224 deg/s -->
  </joint>
  <link name="RARM_JOINT4_Link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.047 0 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.09"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="RARM_JOINT5" type="revolute">
    <parent link="RARM_JOINT4_Link"/>
    <child link="RARM_JOINT5_Link"/>
    <origin xyz="-0.047 0 -0.09" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.84489" upper="2.84489" velocity="5.235987755982989" effort="0"/>  <!-- 300 deg/s -->
  </joint>
  <link name="RARM_JOINT5_Link">
    <visual>
      <origin xyz="-0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0325 0 0" rpy="0 0 0"/>
      <geometry><box size="0.065 0.06 0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>

  <!-- left arm -->
  <joint name="LARM_JOINT0" type="revolute">
    <parent link="CHEST_JOINT0_Link"/>
    <child link="LARM_JOINT0_Link"/>
    <origin xyz="0 0.145 0.370296" rpy="-0.261799 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="1.53589" velocity="3.001966313430247" effort="0"/>  <!-- 172 deg/s -->
  </joint>
  <link name="LARM_JOINT0_Link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="LARM_JOINT1" type="revolute">
    <parent link="LARM_JOINT0_Link"/>
    <child link="LARM_JOINT1_Link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.44346" upper="1.0472" velocity="2.321287905152458" effort="0"/>  <!-- 133 deg/s -->
  </joint>
  <link name="LARM_JOINT1_Link">
    <visual>
      <origin xyz="0 0.0475 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.095"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0.095 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.25"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="LARM_JOINT2" type="revolute">
    <parent link="LARM_JOINT1_Link"/>
    <child link="LARM_JOINT2_Link"/>
    <origin xyz="0 0.095 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.75762" upper="0" velocity="3.9968039870670147" effort="0"/>  <!-- 229 deg/s -->
  </joint>
  <link name="LARM_JOINT2_Link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.015 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="LARM_JOINT3" type="revolute">
    <parent link="LARM_JOINT2_Link"/>
    <child link="LARM_JOINT3_Link"/>
    <origin xyz="-0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.8326" upper="2.87979" velocity="4.60766922526503" effort="0"/>  <!-- 264 deg/s -->
  </joint>
  <link name="LARM_JOINT3_Link">
    <visual>
      <origin xyz="0 0 -0.1175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.235"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="LARM_JOINT4" type="revolute">
    <parent link="LARM_JOINT3_Link"/>
    <child link="LARM_JOINT4_Link"/>
    <origin xyz="0 0 -0.235" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.74533" upper="1.74533" velocity="3.9095375244672983" effort="0"/>  <!-- 224 deg/s -->
  </joint>
  <link name="LARM_JOINT4_Link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.047 0 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.09"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="LARM_JOINT5" type="revolute">
    <parent link="LARM_JOINT4_Link"/>
    <child link="LARM_JOINT5_Link"/>
    <origin xyz="-0.047 0 -0.09" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.84489" upper="2.84489" velocity="5.235987755982989" effort="0"/>  <!-- 300 deg/s -->
  </joint>
  <link name="LARM_JOINT5_Link">
    <visual>
      <origin xyz="-0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="arm_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0325 0 0" rpy="0 0 0"/>
      <geometry><box size="0.065 0.06 0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>

  <!-- pushing cell: table surface and pushing tool (see the header) -->
  <joint name="table_joint" type="fixed">
    <parent link="WAIST"/>
    <child link="table"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="table">
    <visual>
      <origin xyz="0.5 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.7 1.2 0.02"/></geometry>
      <material name="table_wood"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="RARM_JOINT5_Link"/>
    <child link="tool"/>
    <origin xyz="-0.13 0 0" rpy="0 -1.5707963267948966 0"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="tool_red"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.005" length="0.13"/></geometry>
      <material name="tool_red"/>
    </visual>
  </link>
</robot>
