<?xml version="1.0"?>
<!--
  Test fixture: a made-up 6-joint arm unlike the Motoman one, to show the loader is general.
  A lift (prismatic) on a tilted base, revolute and continuous joints with tilted origins and
  oblique (non-unit) axes, a telescopic (prismatic) forearm, fixed joints inside the chain, and
  side branches (a sensor mast, a two-finger gripper with a mimic joint) that the chain to
  tool_tip must ignore.
-->
<robot name="tilted_arm">
  <link name="world"/>
  <link name="base"/>
  <link name="carriage"/>
  <link name="shoulder"/>
  <link name="upper_arm"/>
  <link name="elbow_bracket"/>
  <link name="forearm"/>
  <link name="wrist"/>
  <link name="hand"/>
  <link name="tool_tip"/>
  <link name="mast"/>
  <link name="mast_camera"/>
  <link name="finger_left"/>
  <link name="finger_right"/>

  <joint name="world-base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0.10 -0.05 0.02" rpy="0.1 -0.2 0.3"/>
  </joint>
  <joint name="lift" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.4" effort="100" velocity="0.25"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="carriage"/>
    <child link="shoulder"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.2 0.1 -0.4"/>
    <axis xyz="0.3 0.1 0.95"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="1.5"/>
  </joint>
  <joint name="pitch" type="continuous">
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <origin xyz="0.0 0.04 0.08" rpy="-0.3 0.0 0.25"/>
    <axis xyz="0 1 0"/>
    <limit effort="50" velocity="2.0"/>
  </joint>
  <joint name="upper_arm-elbow_bracket" type="fixed">
    <parent link="upper_arm"/>
    <child link="elbow_bracket"/>
    <origin xyz="0.30 0 0.01" rpy="0 0.3 0"/>
  </joint>
  <joint name="telescope" type="prismatic">
    <parent link="elbow_bracket"/>
    <child link="forearm"/>
    <origin xyz="0.02 0 0" rpy="0.05 0 0"/>
    <axis xyz="1 0 0.2"/>
    <limit lower="-0.05" upper="0.15" effort="30" velocity="0.2"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.25 0 0" rpy="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="3.0"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/>
    <child link="hand"/>
    <origin xyz="0.06 0.01 -0.02" rpy="0 -0.2 0.7"/>
    <axis xyz="1 0.2 -0.1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="4.0"/>
  </joint>
  <joint name="hand-tool_tip" type="fixed">
    <parent link="hand"/>
    <child link="tool_tip"/>
    <origin xyz="0.05 0 0.1" rpy="0 1.2 0.3"/>
  </joint>

  <joint name="mast_mount" type="fixed">
    <parent link="carriage"/>
    <child link="mast"/>
    <origin xyz="-0.1 0 0.3" rpy="0 0 1.0"/>
  </joint>
  <joint name="mast_pan" type="continuous">
    <parent link="mast"/>
    <child link="mast_camera"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0.05 0.02 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.03" effort="5" velocity="0.1"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0.05 -0.02 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.03" effort="5" velocity="0.1"/>
    <mimic joint="finger_left_joint" multiplier="1" offset="0"/>
  </joint>
</robot>
