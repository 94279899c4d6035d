<?xml version="1.0"?>
<!--
  Baxter: kinematic data of the two arms only (no meshes, no visual, collision or inertial
  elements), transcribed for pchekov's Baxter model test (tests/model_test.cc) from
  RethinkRobotics/baxter_common baxter_description/urdf/baxter.urdf
  (@ 6c4b0f375fe4e356a3b12df26ef7c0d5e58df86e, BSD-3-Clause, Copyright (c) 2013-2015, Rethink
  Robotics; see LICENSE and SOURCE.md in this folder). The chain base - torso - <arm>_arm_mount -
  ... - <arm>_hand - <arm>_gripper_base - <arm>_gripper of each arm keeps the source's link and
  joint names, joint types, origins (xyz, rpy), axes, limits (lower, upper, effort, velocity) and
  dynamics; everything else (head, pedestal, sensors, cameras, visual helper links) is left out.
-->
<robot name="baxter">
  <link name="base"/>
  <link name="torso"/>
  <joint name="torso_t0" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="base"/>
    <child link="torso"/>
  </joint>

  <!-- right arm -->
  <link name="right_arm_mount"/>
  <link name="right_upper_shoulder"/>
  <link name="right_lower_shoulder"/>
  <link name="right_upper_elbow"/>
  <link name="right_lower_elbow"/>
  <link name="right_upper_forearm"/>
  <link name="right_lower_forearm"/>
  <link name="right_wrist"/>
  <link name="right_hand"/>
  <link name="right_gripper_base"/>
  <link name="right_gripper"/>
  <joint name="right_torso_arm_mount" type="fixed">
    <origin rpy="0 0 -0.7854" xyz="0.024645 -0.219645 0.118588"/>
    <parent link="torso"/>
    <child link="right_arm_mount"/>
  </joint>
  <joint name="right_s0" type="revolute">
    <origin rpy="0 0 0" xyz="0.055695 0 0.011038"/>
    <axis xyz="0 0 1"/>
    <parent link="right_arm_mount"/>
    <child link="right_upper_shoulder"/>
    <limit effort="50.0" lower="-1.70167993878" upper="1.70167993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_s1" type="revolute">
    <origin rpy="-1.57079632679 0 0" xyz="0.069 0 0.27035"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_shoulder"/>
    <child link="right_lower_shoulder"/>
    <limit effort="100.0" lower="-2.147" upper="1.047" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_e0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.102 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_shoulder"/>
    <child link="right_upper_elbow"/>
    <limit effort="50.0" lower="-3.05417993878" upper="3.05417993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_e1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.069 0 0.26242"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_elbow"/>
    <child link="right_lower_elbow"/>
    <limit effort="50.0" lower="-0.05" upper="2.618" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.10359 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_elbow"/>
    <child link="right_upper_forearm"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.01 0 0.2707"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_forearm"/>
    <child link="right_lower_forearm"/>
    <limit effort="15.0" lower="-1.57079632679" upper="2.094" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w2" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.115975 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_forearm"/>
    <child link="right_wrist"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_hand" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.11355"/>
    <parent link="right_wrist"/>
    <child link="right_hand"/>
  </joint>
  <joint name="right_gripper_base" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="right_hand"/>
    <child link="right_gripper_base"/>
  </joint>
  <joint name="right_endpoint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0 0.025"/>
    <parent link="right_gripper_base"/>
    <child link="right_gripper"/>
  </joint>

  <!-- left arm -->
  <link name="left_arm_mount"/>
  <link name="left_upper_shoulder"/>
  <link name="left_lower_shoulder"/>
  <link name="left_upper_elbow"/>
  <link name="left_lower_elbow"/>
  <link name="left_upper_forearm"/>
  <link name="left_lower_forearm"/>
  <link name="left_wrist"/>
  <link name="left_hand"/>
  <link name="left_gripper_base"/>
  <link name="left_gripper"/>
  <joint name="left_torso_arm_mount" type="fixed">
    <origin rpy="0 0 0.7854" xyz="0.024645 0.219645 0.118588"/>
    <parent link="torso"/>
    <child link="left_arm_mount"/>
  </joint>
  <joint name="left_s0" type="revolute">
    <origin rpy="0 0 0" xyz="0.055695 0 0.011038"/>
    <axis xyz="0 0 1"/>
    <parent link="left_arm_mount"/>
    <child link="left_upper_shoulder"/>
    <limit effort="50.0" lower="-1.70167993878" upper="1.70167993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_s1" type="revolute">
    <origin rpy="-1.57079632679 0 0" xyz="0.069 0 0.27035"/>
    <axis xyz="0 0 1"/>
    <parent link="left_upper_shoulder"/>
    <child link="left_lower_shoulder"/>
    <limit effort="100.0" lower="-2.147" upper="1.047" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_e0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.102 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="left_lower_shoulder"/>
    <child link="left_upper_elbow"/>
    <limit effort="50.0" lower="-3.05417993878" upper="3.05417993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_e1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.069 0 0.26242"/>
    <axis xyz="0 0 1"/>
    <parent link="left_upper_elbow"/>
    <child link="left_lower_elbow"/>
    <limit effort="50.0" lower="-0.05" upper="2.618" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_w0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.10359 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="left_lower_elbow"/>
    <child link="left_upper_forearm"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_w1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.01 0 0.2707"/>
    <axis xyz="0 0 1"/>
    <parent link="left_upper_forearm"/>
    <child link="left_lower_forearm"/>
    <limit effort="15.0" lower="-1.57079632679" upper="2.094" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_w2" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.115975 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="left_lower_forearm"/>
    <child link="left_wrist"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="left_hand" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.11355"/>
    <parent link="left_wrist"/>
    <child link="left_hand"/>
  </joint>
  <joint name="left_gripper_base" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="left_hand"/>
    <child link="left_gripper_base"/>
  </joint>
  <joint name="left_endpoint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0 0.025"/>
    <parent link="left_gripper_base"/>
    <child link="left_gripper"/>
  </joint>
</robot>
