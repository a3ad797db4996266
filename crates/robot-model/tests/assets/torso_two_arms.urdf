<?xml version="1.0" ?>
<!-- A test robot of another shape than the Panda: a tree. A base with a prismatic torso lift, a continuous
     head pan, a left arm (revolute joints about tilted axes, a fixed mount with a full rpy origin) ending in a
     two-finger gripper whose second finger mimics the first (multiplier -1), and a right arm with a
     continuous elbow and a jaw whose second part mimics it on the same path (multiplier 0.5, offset 0.1).
     Collision elements of every kind urdf-rs reads. Dimensions are made up. -->
<robot name="torso_two_arms">
  <link name="base_link">
    <collision name="base_box">
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><box size="0.6 0.5 0.2"/></geometry>
    </collision>
  </link>
  <link name="torso">
    <collision>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="head">
    <collision><geometry><sphere radius="0.12"/></geometry></collision>
  </link>
  <link name="l_upper">
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.05" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="l_mount"/>
  <link name="l_fore"/>
  <link name="l_hand">
    <collision>
      <origin xyz="0.02 0 0" rpy="0.1 0.2 0.3"/>
      <geometry><mesh filename="package://test/meshes/hand.stl" scale="0.001 0.001 0.002"/></geometry>
    </collision>
  </link>
  <link name="l_finger_a"/>
  <link name="l_finger_b"/>
  <link name="r_upper"/>
  <link name="r_fore">
    <collision name="r_fore_shaft">
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
    </collision>
    <collision name="r_fore_ball">
      <origin xyz="0.2 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <link name="r_jaw1"/>
  <link name="r_jaw2"/>
  <link name="r_tip"/>

  <joint name="torso_lift" type="prismatic">
    <origin xyz="0.05 0 0.3" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="torso"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.4" velocity="0.1" effort="500"/>
  </joint>
  <joint name="head_pan" type="continuous">
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="head"/>
    <axis xyz="0 0 1"/>
    <limit velocity="1.5" effort="5"/>
  </joint>
  <joint name="l_shoulder" type="revolute">
    <origin xyz="0 0.2 0.45" rpy="1.5707963267948966 0 0.3"/>
    <parent link="torso"/>
    <child link="l_upper"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="2" effort="40"/>
  </joint>
  <joint name="l_mount_joint" type="fixed">
    <origin xyz="0.3 0 0.02" rpy="0.1 0.2 0.3"/>
    <parent link="l_upper"/>
    <child link="l_mount"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="l_mount"/>
    <child link="l_fore"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2.5" upper="0.5" velocity="2.5" effort="30"/>
  </joint>
  <joint name="l_wrist" type="revolute">
    <origin xyz="0.25 0 0" rpy="0 -0.4 0"/>
    <parent link="l_fore"/>
    <child link="l_hand"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" velocity="3" effort="10"/>
  </joint>
  <joint name="l_finger_a_joint" type="prismatic">
    <origin xyz="0.05 0.01 0" rpy="0 0 0"/>
    <parent link="l_hand"/>
    <child link="l_finger_a"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.05" effort="20"/>
  </joint>
  <joint name="l_finger_b_joint" type="prismatic">
    <origin xyz="0.05 -0.01 0" rpy="0 0 0"/>
    <parent link="l_hand"/>
    <child link="l_finger_b"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="0.05" velocity="0.05" effort="20"/>
    <mimic joint="l_finger_a_joint" multiplier="-1" offset="0"/>
  </joint>
  <joint name="r_shoulder" type="revolute">
    <origin xyz="0 -0.2 0.45" rpy="-1.5707963267948966 0 0"/>
    <parent link="torso"/>
    <child link="r_upper"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="2" effort="40"/>
  </joint>
  <joint name="r_elbow" type="continuous">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="r_upper"/>
    <child link="r_fore"/>
    <axis xyz="0 1 0"/>
    <limit velocity="2.5" effort="30"/>
  </joint>
  <joint name="r_jaw" type="revolute">
    <origin xyz="0.2 0.01 0" rpy="0 0 0"/>
    <parent link="r_fore"/>
    <child link="r_jaw1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" velocity="1" effort="5"/>
  </joint>
  <joint name="r_jaw_follower" type="revolute">
    <origin xyz="0.04 0 0" rpy="0 0.2 0"/>
    <parent link="r_jaw1"/>
    <child link="r_jaw2"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="5"/>
    <mimic joint="r_jaw" multiplier="0.5" offset="0.1"/>
  </joint>
  <joint name="r_tip_joint" type="fixed">
    <origin xyz="0.03 0.005 -0.01" rpy="0 0 0"/>
    <parent link="r_jaw2"/>
    <child link="r_tip"/>
  </joint>
</robot>
