<!--
  Baxter (Rethink Robotics) for pchekov: robot only, meant to be <include>d by a scene.

  Kinematics, joint ranges, efforts and inertials are taken from baxter_description/urdf/baxter.urdf
  (RethinkRobotics/baxter_common @ 6c4b0f37, BSD-3-Clause); head_pan range from the newer xacro (+-1.3963).
  MuJoCo world frame = URDF `base` frame (the scene puts the floor at z = -0.93).
  Collision geometry: capsules on the arms (fitted to the visual shells), boxes / a sphere on the
  torso, head and pedestal. No meshes, cylinders or ellipsoids (MuJoCo 2.2.2 convex-collider bugs).
  Collision classes (contype / conaffinity):
    env        1 / 2   torso, head, pedestal and every scene obstacle
    right_col  2 / 7   right arm: collides with env, the left arm and itself
    left_col   4 / 7   left arm: collides with env, the right arm and itself
  Qpos order: right_s0..right_w2 (0-6), left_s0..left_w2 (7-13), head_pan (14).
  See README.md in this folder.
-->
<mujoco model="baxter">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="Euler"/>
  <!-- room for the many (inactive) contacts that signed-distance queries with a margin produce -->
  <size nconmax="1000" njmax="500"/>
  <!-- pchekov's declaration (docs/scenes.md): the two arms that can plan, with their joints in
       order, end-effector site (the null-gripper endpoint; its z axis points out of the hand) and
       velocity limits from the URDF (rad/s; MJCF has no field for them), and the noise model
       (calibrated with tools/calibrate_noise.sh so that deterministic Chekov collides in 20-45%
       of noisy executions on the pole scene) -->
  <custom>
    <text name="pchekov:arm:right:joints" data="right_s0 right_s1 right_e0 right_e1 right_w0 right_w1 right_w2"/>
    <text name="pchekov:arm:right:end_effector" data="right_gripper"/>
    <numeric name="pchekov:arm:right:approach_axis" data="0 0 1"/>
    <numeric name="pchekov:arm:right:velocity_limits" data="1.5 1.5 1.5 1.5 4.0 4.0 4.0"/>
    <text name="pchekov:arm:left:joints" data="left_s0 left_s1 left_e0 left_e1 left_w0 left_w1 left_w2"/>
    <text name="pchekov:arm:left:end_effector" data="left_gripper"/>
    <numeric name="pchekov:arm:left:approach_axis" data="0 0 1"/>
    <numeric name="pchekov:arm:left:velocity_limits" data="1.5 1.5 1.5 1.5 4.0 4.0 4.0"/>
    <numeric name="pchekov:noise:initial_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:initial_velocity_std" data="0.0125"/>
    <numeric name="pchekov:noise:acceleration_psd" data="7.8125e-4"/>
    <numeric name="pchekov:noise:camera_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:camera_orientation_std" data="0.0625"/>
    <numeric name="pchekov:noise:encoder_std" data="0.025"/>
  </custom>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0.7" armature="0.01"/>
    <geom contype="0" conaffinity="0" condim="3" margin="0" gap="0" friction="1 0.005 0.0001"/>
    <site group="4"/>
    <default class="env">
      <geom contype="1" conaffinity="2" group="0" rgba="0.55 0.55 0.58 1"/>
    </default>
    <default class="right_col">
      <geom contype="2" conaffinity="7" group="0" rgba="0.72 0.16 0.14 1"/>
    </default>
    <default class="left_col">
      <geom contype="4" conaffinity="7" group="0" rgba="0.60 0.22 0.20 1"/>
    </default>
  </default>

  <worldbody>
    <!-- torso (= URDF base/torso frame), welded to the world -->
    <body name="torso" pos="0 0 0">
      <inertial pos="0 0 0" mass="35.336455" fullinertia="1.849155 1.662671 0.802239 -0.000354 -0.154188 0.003292"/>
      <!-- central column: narrower than the mesh bbox (-0.218..0.200, +-0.336, -0.062..0.875);
           the shoulder capsules cover the arm mounts -->
      <geom name="torso_box" class="env" type="box" pos="-0.03 0 0.39" size="0.16 0.14 0.45"/>

      <body name="right_arm_mount" pos="0.024645 -0.219645 0.118588" quat="0.9238791811 0 0 -0.3826842808">
        <inertial pos="0 0 0" mass="0.0001" diaginertia="1e-08 1e-08 1e-08"/>
        <body name="right_upper_shoulder" pos="0.055695 0 0.011038">
          <inertial pos="0.01783 0.00086 0.19127" mass="5.70044" fullinertia="0.04709102262 0.03766976455 0.03595988478 0.00012787556 0.00614870039 0.00078086899"/>
          <joint name="right_s0" range="-1.7016799388 1.7016799388"/>
          <geom name="right_upper_shoulder_c0" class="right_col" type="capsule" size="0.151" fromto="0 0 0.04 0 0 0.19"/>
          <geom name="right_upper_shoulder_c1" class="right_col" type="capsule" size="0.127" fromto="0.069 -0.06 0.27035 0.069 0.06 0.27035"/>
          <body name="right_lower_shoulder" pos="0.069 0 0.27035" quat="0.7071067812 -0.7071067812 0 0">
            <inertial pos="0.06845 0.00269 -0.00529" mass="3.22698" fullinertia="0.01175209419 0.0278859752 0.02078749298 -0.00030096398 0.00207675762 -0.00018821993"/>
            <joint name="right_s1" range="-2.147 1.047"/>
            <geom name="right_lower_shoulder_c0" class="right_col" type="capsule" size="0.104" fromto="0 0 -0.04 0 0 0.04"/>
            <geom name="right_lower_shoulder_c1" class="right_col" type="capsule" size="0.108" fromto="0.03 0 0 0.06 0 0"/>
            <body name="right_upper_elbow" pos="0.102 0 0" quat="0.5 0.5 0.5 0.5">
              <inertial pos="-0.00276 0.00132 0.18086" mass="4.31272" fullinertia="0.02661733557 0.02844355207 0.01248008322 0.00029270634 0.00392189887 0.0010838933"/>
              <joint name="right_e0" range="-3.0541799388 3.0541799388"/>
              <geom name="right_upper_elbow_c0" class="right_col" type="capsule" size="0.135" fromto="0 0 0.03 0 0 0.19"/>
              <geom name="right_upper_elbow_c1" class="right_col" type="capsule" size="0.13" fromto="0.069 -0.03 0.26242 0.069 0.03 0.26242"/>
              <body name="right_lower_elbow" pos="0.069 0 0.26242" quat="0.5 -0.5 -0.5 -0.5">
                <inertial pos="0.02611 0.00159 -0.01117" mass="2.07206" fullinertia="0.00711582686 0.01318227876 0.00926852064 0.00036036173 0.0007459496 -0.00019663418"/>
                <joint name="right_e1" range="-0.05 2.618"/>
                <geom name="right_lower_elbow_c0" class="right_col" type="capsule" size="0.082" fromto="0 0 -0.04 0 0 0.04"/>
                <geom name="right_lower_elbow_c1" class="right_col" type="capsule" size="0.081" fromto="0.03 0 0 0.05 0 0"/>
                <body name="right_upper_forearm" pos="0.10359 0 0" quat="0.5 0.5 0.5 0.5">
                  <inertial pos="-0.00168 0.0046 0.13952" mass="2.24665" fullinertia="0.01667742825 0.01675457264 0.0037463115 0.00018403705 0.00018657629 -0.00064732352"/>
                  <joint name="right_w0" range="-3.059 3.059"/>
                  <geom name="right_upper_forearm_c0" class="right_col" type="capsule" size="0.086" fromto="0 0 0 0 0 0.2"/>
                  <geom name="right_upper_forearm_c1" class="right_col" type="capsule" size="0.053" fromto="0.01 -0.02 0.2707 0.01 0.02 0.2707"/>
                  <body name="right_lower_forearm" pos="0.01 0 0.2707" quat="0.5 -0.5 -0.5 -0.5">
                    <inertial pos="0.06041 0.00697 0.006" mass="1.60979" fullinertia="0.00387607152 0.00700537914 0.0055275524 -0.00044384784 -0.00021115038 0.00015348067"/>
                    <joint name="right_w1" range="-1.5707963268 2.094"/>
                    <geom name="right_lower_forearm_c0" class="right_col" type="capsule" size="0.075" fromto="0 0 -0.03 0 0 0.03"/>
                    <geom name="right_lower_forearm_c1" class="right_col" type="capsule" size="0.089" fromto="0.03 0 0 0.1 0 0"/>
                    <body name="right_wrist" pos="0.115975 0 0" quat="0.5 0.5 0.5 0.5">
                      <inertial pos="0.00198 0.00125 0.01855" mass="0.35093" fullinertia="0.00025289155 0.0002688601 0.0003074118 5.75311e-06 -1.59345e-06 -5.19818e-06"/>
                      <joint name="right_w2" range="-3.059 3.059"/>
                      <geom name="right_wrist_c0" class="right_col" type="capsule" size="0.059" fromto="0 0 0.07 0 0 0.125"/>
                      <body name="right_hand" pos="0 0 0.11355">
                        <inertial pos="0.01093 0.00042 -0.01532" mass="0.19125" fullinertia="0.00017588 0.00021166377 0.00023745397 1.47073e-06 2.43633e-05 1.72689e-06"/>
                        <geom name="right_hand_c0" class="right_col" type="capsule" size="0.04" fromto="0 0 -0.0464 0 0 0"/>
                        <site name="right_hand" pos="0 0 0" size="0.01"/>
                        <site name="right_gripper" pos="0 0 0.025" size="0.012" rgba="0 0.8 0 1"/>
                        <site name="right_hand_camera" pos="0.03825 0.012 0.015355" quat="0.7071067801 0 0 -0.7071067823" size="0.008" rgba="0 0 0.8 1"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_arm_mount" pos="0.024645 0.219645 0.118588" quat="0.9238791811 0 0 0.3826842808">
        <inertial pos="0 0 0" mass="0.0001" diaginertia="1e-08 1e-08 1e-08"/>
        <body name="left_upper_shoulder" pos="0.055695 0 0.011038">
          <inertial pos="0.01783 0.00086 0.19127" mass="5.70044" fullinertia="0.04709102262 0.03766976455 0.03595988478 0.00012787556 0.00614870039 0.00078086899"/>
          <joint name="left_s0" range="-1.7016799388 1.7016799388"/>
          <geom name="left_upper_shoulder_c0" class="left_col" type="capsule" size="0.151" fromto="0 0 0.04 0 0 0.19"/>
          <geom name="left_upper_shoulder_c1" class="left_col" type="capsule" size="0.127" fromto="0.069 -0.06 0.27035 0.069 0.06 0.27035"/>
          <body name="left_lower_shoulder" pos="0.069 0 0.27035" quat="0.7071067812 -0.7071067812 0 0">
            <inertial pos="0.06845 0.00269 -0.00529" mass="3.22698" fullinertia="0.01175209419 0.0278859752 0.02078749298 -0.00030096398 0.00207675762 -0.00018821993"/>
            <joint name="left_s1" range="-2.147 1.047"/>
            <geom name="left_lower_shoulder_c0" class="left_col" type="capsule" size="0.104" fromto="0 0 -0.04 0 0 0.04"/>
            <geom name="left_lower_shoulder_c1" class="left_col" type="capsule" size="0.108" fromto="0.03 0 0 0.06 0 0"/>
            <body name="left_upper_elbow" pos="0.102 0 0" quat="0.5 0.5 0.5 0.5">
              <inertial pos="-0.00276 0.00132 0.18086" mass="4.31272" fullinertia="0.02661733557 0.02844355207 0.01248008322 0.00029270634 0.00392189887 0.0010838933"/>
              <joint name="left_e0" range="-3.0541799388 3.0541799388"/>
              <geom name="left_upper_elbow_c0" class="left_col" type="capsule" size="0.135" fromto="0 0 0.03 0 0 0.19"/>
              <geom name="left_upper_elbow_c1" class="left_col" type="capsule" size="0.13" fromto="0.069 -0.03 0.26242 0.069 0.03 0.26242"/>
              <body name="left_lower_elbow" pos="0.069 0 0.26242" quat="0.5 -0.5 -0.5 -0.5">
                <inertial pos="0.02611 0.00159 -0.01117" mass="2.07206" fullinertia="0.00711582686 0.01318227876 0.00926852064 0.00036036173 0.0007459496 -0.00019663418"/>
                <joint name="left_e1" range="-0.05 2.618"/>
                <geom name="left_lower_elbow_c0" class="left_col" type="capsule" size="0.082" fromto="0 0 -0.04 0 0 0.04"/>
                <geom name="left_lower_elbow_c1" class="left_col" type="capsule" size="0.081" fromto="0.03 0 0 0.05 0 0"/>
                <body name="left_upper_forearm" pos="0.10359 0 0" quat="0.5 0.5 0.5 0.5">
                  <inertial pos="-0.00168 0.0046 0.13952" mass="2.24665" fullinertia="0.01667742825 0.01675457264 0.0037463115 0.00018403705 0.00018657629 -0.00064732352"/>
                  <joint name="left_w0" range="-3.059 3.059"/>
                  <geom name="left_upper_forearm_c0" class="left_col" type="capsule" size="0.086" fromto="0 0 0 0 0 0.2"/>
                  <geom name="left_upper_forearm_c1" class="left_col" type="capsule" size="0.053" fromto="0.01 -0.02 0.2707 0.01 0.02 0.2707"/>
                  <body name="left_lower_forearm" pos="0.01 0 0.2707" quat="0.5 -0.5 -0.5 -0.5">
                    <inertial pos="0.06041 0.00697 0.006" mass="1.60979" fullinertia="0.00387607152 0.00700537914 0.0055275524 -0.00044384784 -0.00021115038 0.00015348067"/>
                    <joint name="left_w1" range="-1.5707963268 2.094"/>
                    <geom name="left_lower_forearm_c0" class="left_col" type="capsule" size="0.075" fromto="0 0 -0.03 0 0 0.03"/>
                    <geom name="left_lower_forearm_c1" class="left_col" type="capsule" size="0.089" fromto="0.03 0 0 0.1 0 0"/>
                    <body name="left_wrist" pos="0.115975 0 0" quat="0.5 0.5 0.5 0.5">
                      <inertial pos="0.00198 0.00125 0.01855" mass="0.35093" fullinertia="0.00025289155 0.0002688601 0.0003074118 5.75311e-06 -1.59345e-06 -5.19818e-06"/>
                      <joint name="left_w2" range="-3.059 3.059"/>
                      <geom name="left_wrist_c0" class="left_col" type="capsule" size="0.059" fromto="0 0 0.07 0 0 0.125"/>
                      <body name="left_hand" pos="0 0 0.11355">
                        <inertial pos="0.01093 0.00042 -0.01532" mass="0.19125" fullinertia="0.00017588 0.00021166377 0.00023745397 1.47073e-06 2.43633e-05 1.72689e-06"/>
                        <geom name="left_hand_c0" class="left_col" type="capsule" size="0.04" fromto="0 0 -0.0464 0 0 0"/>
                        <site name="left_hand" pos="0 0 0" size="0.01"/>
                        <site name="left_gripper" pos="0 0 0.025" size="0.012" rgba="0 0.8 0 1"/>
                        <site name="left_hand_camera" pos="0.03825 0.012 0.015355" quat="0.7071067801 0 0 -0.7071067823" size="0.008" rgba="0 0 0.8 1"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="head" pos="0.06 0 0.686">
        <inertial pos="0 0 0" mass="0.547767" fullinertia="0.004641 0.003295 0.003415 0.000159 0.000242 -0.001324"/>
        <!-- passive spring keeps the (unactuated) head at 0 -->
        <joint name="head_pan" range="-1.3963 1.3963" stiffness="5"/>
        <!-- head dome (H0 mesh: +-0.075 x +-0.075, z -0.065..0.039) -->
        <geom name="head_c0" class="env" type="sphere" size="0.11" pos="0 0 -0.005"/>
        <body name="screen" pos="0.1227 0 0" quat="0.4530985272 0.5428643704 0.5428643704 0.4530985272">
          <inertial pos="0 0 0" mass="0.440171" fullinertia="0.004006 0.0028 0.001509 0.00023 2e-06 2.9e-05"/>
          <!-- display panel (H1 mesh bbox in the screen frame) -->
          <geom name="screen_box" class="env" type="box" pos="0 -0.0145 -0.0192" size="0.134 0.094 0.040"
                rgba="0.5 0.1 0.1 1"/>
        </body>
      </body>

      <body name="pedestal" pos="0 0 0">
        <inertial pos="0 0 0" mass="60.86397744" fullinertia="5.0635929 6.08689388 4.96191932 0.00103417 0.80199628 0.00105311"/>
        <!-- pedestal collision mesh bbox: x -0.502..0.417, y +-0.416, z -0.924..-0.062 -->
        <geom name="pedestal_box" class="env" type="box" pos="-0.0425 0 -0.493" size="0.4595 0.416 0.431"
              rgba="0.3 0.3 0.32 1"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- right arm: permanent overlaps between bodies two links apart along the chain
         (MuJoCo drops parent-child pairs itself; the hand is welded to the wrist, so
         hand-lower_forearm counts as parent-child) -->
    <exclude body1="right_upper_shoulder" body2="right_upper_elbow"/>
    <exclude body1="right_lower_shoulder" body2="right_lower_elbow"/>
    <exclude body1="right_upper_elbow" body2="right_upper_forearm"/>
    <exclude body1="right_lower_elbow" body2="right_lower_forearm"/>
    <exclude body1="right_upper_forearm" body2="right_wrist"/>
    <exclude body1="right_upper_forearm" body2="right_hand"/>
    <!-- right shoulder capsules overlap the torso column at the mount -->
    <exclude body1="torso" body2="right_upper_shoulder"/>
    <exclude body1="torso" body2="right_lower_shoulder"/>
    <!-- the same for the left arm, so that either arm can plan -->
    <exclude body1="left_upper_shoulder" body2="left_upper_elbow"/>
    <exclude body1="left_lower_shoulder" body2="left_lower_elbow"/>
    <exclude body1="left_upper_elbow" body2="left_upper_forearm"/>
    <exclude body1="left_lower_elbow" body2="left_lower_forearm"/>
    <exclude body1="left_upper_forearm" body2="left_wrist"/>
    <exclude body1="left_upper_forearm" body2="left_hand"/>
    <exclude body1="torso" body2="left_upper_shoulder"/>
    <exclude body1="torso" body2="left_lower_shoulder"/>
  </contact>

  <actuator>
    <!-- torque motors, ctrlrange = URDF effort (S1 100 N m as in baxter.urdf) -->
    <motor name="right_s0" joint="right_s0" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="right_s1" joint="right_s1" gear="1" ctrllimited="true" ctrlrange="-100 100"/>
    <motor name="right_e0" joint="right_e0" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="right_e1" joint="right_e1" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="right_w0" joint="right_w0" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="right_w1" joint="right_w1" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="right_w2" joint="right_w2" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="left_s0" joint="left_s0" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="left_s1" joint="left_s1" gear="1" ctrllimited="true" ctrlrange="-100 100"/>
    <motor name="left_e0" joint="left_e0" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="left_e1" joint="left_e1" gear="1" ctrllimited="true" ctrlrange="-50 50"/>
    <motor name="left_w0" joint="left_w0" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="left_w1" joint="left_w1" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="left_w2" joint="left_w2" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
  </actuator>
</mujoco>
