<?xml version="1.0"?>
<!--
  Motoman UPJ-class 6-axis arm: an ESTIMATE, not manufacturer data.

  No datasheet, DH table or URDF of the Motoman UPJ (the arm of the thesis) is public. These
  numbers are the geometry of Motoman's small SV3X arm, as fixed in docs/reference.md section 6 of
  this project (standard DH, m and deg):

      i  theta offset   d      a      alpha
      1    0          0.300  0.150   -90
      2  -90          0      0.260     0
      3    0          0      0.060   -90
      4    0          0.260  0       +90
      5    0          0      0       -90
      6    0          0.090  0         0

  Position limits (deg): S +-170, L -45/+150, U -70/+190, R +-180, B +-135, T +-350.
  Velocity limits are estimates for an arm of this class (deg/s): S 210, L 150, U 190,
  R 300, B 300, T 420. Effort is not modelled (0).

  Naming follows ROS-Industrial's Motoman packages. Every link frame is parallel to base_link
  at q = 0 and sits on its joint axis; each joint axis is the DH z axis of the previous frame,
  so joint values equal the DH joint variables (theta_i = offset_i + q_i) and their signs.
  At q = 0 the flange is at (0.500, 0, 0.620) m, pointing along +x (flange x out of the flange,
  as in ROS-Industrial); tool0 has z out of the flange and equals DH frame 6.
  camera_optical_frame (z forward along the optical axis, x right, y down in the image)
  coincides with tool0: in the thesis the camera frame is the end-effector frame.
-->
<robot name="motoman_upj">
  <link name="base_link"/>
  <link name="link_1_s"/>
  <link name="link_2_l"/>
  <link name="link_3_u"/>
  <link name="link_4_r"/>
  <link name="link_5_b"/>
  <link name="link_6_t"/>
  <link name="flange"/>
  <link name="tool0"/>
  <link name="camera_optical_frame"/>

  <joint name="joint_1_s" type="revolute">
    <parent link="base_link"/>
    <child link="link_1_s"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="0" velocity="3.6651914291880923"/>
  </joint>
  <joint name="joint_2_l" type="revolute">
    <parent link="link_1_s"/>
    <child link="link_2_l"/>
    <origin xyz="0.150 0 0.300" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="2.6179938779914944" effort="0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="joint_3_u" type="revolute">
    <parent link="link_2_l"/>
    <child link="link_3_u"/>
    <origin xyz="0 0 0.260" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2217304763960306" upper="3.3161255787892263" effort="0" velocity="3.3161255787892263"/>
  </joint>
  <joint name="joint_4_r" type="revolute">
    <parent link="link_3_u"/>
    <child link="link_4_r"/>
    <origin xyz="0 0 0.060" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="5.235987755982989"/>
  </joint>
  <joint name="joint_5_b" type="revolute">
    <parent link="link_4_r"/>
    <child link="link_5_b"/>
    <origin xyz="0.260 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.356194490192345" upper="2.356194490192345" effort="0" velocity="5.235987755982989"/>
  </joint>
  <joint name="joint_6_t" type="revolute">
    <parent link="link_5_b"/>
    <child link="link_6_t"/>
    <origin xyz="0.090 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="0" velocity="7.330382858376184"/>
  </joint>
  <joint name="joint_6_t-flange" type="fixed">
    <parent link="link_6_t"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
  </joint>
  <joint name="tool0-camera_optical_frame" type="fixed">
    <parent link="tool0"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
