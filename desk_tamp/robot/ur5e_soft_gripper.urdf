<?xml version="1.0"?>
<robot name="ur5e">
  <material name="ur_grey">
    <color rgba="0.7 0.7 0.7 1" />
  </material>
  <material name="gripper_black">
    <color rgba="0.15 0.15 0.15 1" />
  </material>
  <material name="finger_white">
    <color rgba="0.95 0.95 0.92 1" />
  </material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.045000000000000005" rpy="0.0 0.0 0.0" />
      <mass value="2.9" />
      <inertia ixx="0.0061451" ixy="0" ixz="0" iyy="0.0061451" iyz="0" izz="0.0083752" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.045" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.076" length="0.09" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.045" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.076" length="0.09" />
      </geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0.0 -0.05078125000000001 0.154296875" rpy="-0.10380441949301661 0.0 0.0" />
      <mass value="3.761" />
      <inertia ixx="0.022643872104899092" ixy="0" ixz="0" iyy="0.007105945304960328" iyz="0" izz="0.02230772679993876" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.125" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.07" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <visual>
      <origin xyz="0.0 -0.065 0.1625" rpy="1.5707963267948966 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.25" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.125" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.07" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0 -0.065 0.1625" rpy="1.5707963267948966 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.25" />
      </geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.3160070628348758 0.0 0.10731320019483682" rpy="-0.24850524796766982 0.0 1.5707963267948966" />
      <mass value="8.058" />
      <inertia ixx="0.1622640788341359" ixy="0" ixz="0" iyy="0.031152425888377452" iyz="0" izz="0.14420256278112134" />
    </inertial>
    <visual>
      <origin xyz="-0.2125 0.0 0.138" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <cylinder radius="0.054" length="0.32499999999999996" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <visual>
      <origin xyz="-0.425 0.0 0.075" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.25" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="-0.2125 0.0 0.138" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <cylinder radius="0.054" length="0.32499999999999996" />
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.425 0.0 0.075" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.25" />
      </geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.21610000000000001 0.0 0.007" rpy="0.0 0.0 0.0" />
      <mass value="2.846" />
      <inertia ixx="0.002510172" ixy="0" ixz="0" iyy="0.021504575220000006" iyz="0" izz="0.021504575220000006" />
    </inertial>
    <visual>
      <origin xyz="-0.2161 0.0 0.007" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <cylinder radius="0.042" length="0.2922" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="-0.2161 0.0 0.007" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <cylinder radius="0.042" length="0.2922" />
      </geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0.0 0.0 0.085" rpy="0.0 0.0 0.0" />
      <mass value="1.37" />
      <inertia ixx="0.004814979166666666" ixy="0" ixz="0" iyy="0.004814979166666666" iyz="0" izz="0.0013871250000000001" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.085" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.19" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.085" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.19" />
      </geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0.0 0.0 0.04985" rpy="0.0 0.0 0.0" />
      <mass value="1.3" />
      <inertia ixx="0.0045566180833333325" ixy="0" ixz="0" iyy="0.0045566180833333325" iyz="0" izz="0.00131625" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.04985" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.18969999999999998" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.04985" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.18969999999999998" />
      </geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0598" rpy="0.0 0.0 0.0" />
      <mass value="0.365" />
      <inertia ixx="0.00033872486666666665" ixy="0" ixz="0" iyy="0.00033872486666666665" iyz="0" izz="0.000292" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0598" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.04" length="0.07959999999999999" />
      </geometry>
      <material name="ur_grey" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0598" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.04" length="0.07959999999999999" />
      </geometry>
    </collision>
  </link>
  <link name="tool0">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.001" />
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08" />
    </inertial>
  </link>
  <link name="gripper_body">
    <inertial>
      <origin xyz="0.0 0.0 0.0685" rpy="0.0 0.0 0.0" />
      <mass value="0.5" />
      <inertia ixx="0.0009820416666666669" ixy="0" ixz="0" iyy="0.0009820416666666669" iyz="0" izz="0.0004" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0685" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.04" length="0.137" />
      </geometry>
      <material name="gripper_black" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0685" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.04" length="0.137" />
      </geometry>
    </collision>
  </link>
  <link name="finger_1">
    <inertial>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <mass value="0.02" />
      <inertia ixx="1.180166666666667e-05" ixy="0" ixz="0" iyy="1.180166666666667e-05" iyz="0" izz="6.4e-07" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
      <material name="finger_white" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
    </collision>
  </link>
  <link name="finger_2">
    <inertial>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <mass value="0.02" />
      <inertia ixx="1.180166666666667e-05" ixy="0" ixz="0" iyy="1.180166666666667e-05" iyz="0" izz="6.4e-07" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
      <material name="finger_white" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
    </collision>
  </link>
  <link name="finger_3">
    <inertial>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <mass value="0.02" />
      <inertia ixx="1.180166666666667e-05" ixy="0" ixz="0" iyy="1.180166666666667e-05" iyz="0" izz="6.4e-07" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
      <material name="finger_white" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
    </collision>
  </link>
  <link name="finger_4">
    <inertial>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <mass value="0.02" />
      <inertia ixx="1.180166666666667e-05" ixy="0" ixz="0" iyy="1.180166666666667e-05" iyz="0" izz="6.4e-07" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
      <material name="finger_white" />
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0415" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.008" length="0.083" />
      </geometry>
    </collision>
  </link>
  <link name="tcp">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.001" />
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08" />
    </inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="base_link" />
    <child link="shoulder_link" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0.0 0.0 0.1625" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="shoulder_link" />
    <child link="upper_arm_link" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <joint name="elbow_joint" type="revolute">
    <origin xyz="-0.425 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="upper_arm_link" />
    <child link="forearm_link" />
    <axis xyz="0 0 1" />
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.141592653589793" />
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <origin xyz="-0.3922 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="forearm_link" />
    <child link="wrist_1_link" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <origin xyz="0.0 0.0 0.1333" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="wrist_1_link" />
    <child link="wrist_2_link" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <origin xyz="0.0 0.0 0.0997" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="wrist_2_link" />
    <child link="wrist_3_link" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793" />
  </joint>
  <joint name="tool0_joint" type="fixed">
    <origin xyz="0.0 0.0 0.0996" rpy="0.0 0.0 0.0" />
    <parent link="wrist_3_link" />
    <child link="tool0" />
  </joint>
  <joint name="gripper_mount_joint" type="fixed">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="tool0" />
    <child link="gripper_body" />
  </joint>
  <joint name="finger_1_joint" type="fixed">
    <origin xyz="0.015 0.015 0.137" rpy="0.0 0.0 0.0" />
    <parent link="gripper_body" />
    <child link="finger_1" />
  </joint>
  <joint name="finger_2_joint" type="fixed">
    <origin xyz="-0.015 0.015 0.137" rpy="0.0 0.0 0.0" />
    <parent link="gripper_body" />
    <child link="finger_2" />
  </joint>
  <joint name="finger_3_joint" type="fixed">
    <origin xyz="0.015 -0.015 0.137" rpy="0.0 0.0 0.0" />
    <parent link="gripper_body" />
    <child link="finger_3" />
  </joint>
  <joint name="finger_4_joint" type="fixed">
    <origin xyz="-0.015 -0.015 0.137" rpy="0.0 0.0 0.0" />
    <parent link="gripper_body" />
    <child link="finger_4" />
  </joint>
  <joint name="tcp_joint" type="fixed">
    <origin xyz="0.0 0.0 0.22" rpy="0.0 0.0 0.0" />
    <parent link="tool0" />
    <child link="tcp" />
  </joint>
</robot>
