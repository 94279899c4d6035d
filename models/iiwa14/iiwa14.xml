<!--
  KUKA LBR iiwa 14 for pchekov: robot only (no floor), meant to be <include>d by a scene.

  Kinematics, joint ranges, efforts, velocity limits, damping, inertials and the collision spheres
  come from Drake's manipulation/models/iiwa_description/urdf/iiwa14_spheres_dense_collision.urdf
  (RobotLocomotion/drake @ 007f5fc9, BSD-3-Clause, see LICENSE in this folder).
  MuJoCo world frame = URDF `base` frame = iiwa_link_0: the base is welded at the world origin; a
  scene puts its floor and stand below z = 0 (scenes/iiwa_shelf.xml: floor at z = -0.60).
  Collision geometry: the URDF's 46 spheres, nothing else (MuJoCo 2.2.2's general convex collider
  gives wrong distances with margins). Visual geometry: capsules / cylinders without contacts.
  Collision classes (contype / conaffinity):
    env       1 / 2   every scene obstacle and floor
    iiwa_col  2 / 7   the arm: collides with env and with itself
  Qpos order: iiwa_joint_1..iiwa_joint_7 (0-6).
  See README.md in this folder.
-->
<mujoco model="iiwa14">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="Euler"/>
  <!-- room for the many (inactive) contacts that signed-distance queries with a margin produce -->
  <size nconmax="2000" njmax="500"/>

  <custom>
    <text name="pchekov:arm:iiwa:joints"
          data="iiwa_joint_1 iiwa_joint_2 iiwa_joint_3 iiwa_joint_4 iiwa_joint_5 iiwa_joint_6 iiwa_joint_7"/>
    <text name="pchekov:arm:iiwa:end_effector" data="iiwa_link_ee_kuka"/>
    <numeric name="pchekov:arm:iiwa:approach_axis" data="0 0 1"/>
    <!-- rad/s, the URDF's <limit velocity> (85 85 100 75 130 135 135 deg/s) -->
    <numeric name="pchekov:arm:iiwa:velocity_limits"
             data="1.4835298641951802 1.4835298641951802 1.7453292519943295 1.3089969389957472 2.2689280275926285 2.356194490192345 2.356194490192345"/>
    <!-- noise model: the base values at scale 1, which tools/calibrate_noise.sh --scene iiwa_shelf
         0.75 1 1.5 puts in the 20-45% band (models/iiwa14/README.md) -->
    <numeric name="pchekov:noise:initial_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:initial_velocity_std" data="0.0125"/>
    <numeric name="pchekov:noise:acceleration_psd" data="7.8125e-4"/>
    <numeric name="pchekov:noise:camera_position_std" data="0.0125"/>
    <numeric name="pchekov:noise:camera_orientation_std" data="0.0625"/>
    <numeric name="pchekov:noise:encoder_std" data="0.025"/>
  </custom>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0.5" armature="0.01"/>
    <geom contype="0" conaffinity="0" condim="3" margin="0" gap="0" friction="1 0.005 0.0001"/>
    <site group="4"/>
    <default class="env">
      <geom contype="1" conaffinity="2" group="0" rgba="0.55 0.55 0.58 1"/>
    </default>
    <default class="iiwa_col">
      <geom type="sphere" contype="2" conaffinity="7" group="3" rgba="0.85 0.35 0.10 0.5"/>
    </default>
    <default class="iiwa_vis">
      <geom contype="0" conaffinity="0" group="2" rgba="0.40 0.40 0.40 1"/>
      <default class="iiwa_vis_orange">
        <geom rgba="1 0.4235 0.0392 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- base (URDF iiwa_link_0 = URDF base), welded to the world at the origin -->
    <body name="iiwa_link_0" pos="0 0 0">
      <inertial pos="-0.1 0 0.07" mass="5" fullinertia="0.05 0.06 0.03 0 0 0"/>
      <geom name="iiwa_link_0_c0" class="iiwa_col" size="0.12" pos="0 0 0.03"/>
      <geom name="iiwa_link_0_c1" class="iiwa_col" size="0.08" pos="-0.08 0 0.103"/>
      <geom name="iiwa_link_0_c2" class="iiwa_col" size="0.08" pos="-0.08 0 0.04"/>
      <geom name="iiwa_link_0_c3" class="iiwa_col" size="0.1" pos="0 0 0.14"/>
      <geom name="iiwa_link_0_v0" class="iiwa_vis" type="cylinder" size="0.11" fromto="0 0 0 0 0 0.1575"/>
      <geom name="iiwa_link_0_v1" class="iiwa_vis" type="box" size="0.06 0.07 0.06" pos="-0.11 0 0.065"/>

      <body name="iiwa_link_1" pos="0 0 0.1575">
        <inertial pos="0 -0.03 0.12" mass="5.76" fullinertia="0.033 0.0333 0.0123 0 0 0"/>
        <joint name="iiwa_joint_1" range="-2.96705972839 2.96705972839"/>
        <geom name="iiwa_link_1_c0" class="iiwa_col" size="0.08" pos="0 0 -0.0005"/>
        <geom name="iiwa_link_1_c1" class="iiwa_col" size="0.075" pos="0.01 -0.025 0.0425"/>
        <geom name="iiwa_link_1_c2" class="iiwa_col" size="0.075" pos="-0.01 -0.025 0.0425"/>
        <geom name="iiwa_link_1_c3" class="iiwa_col" size="0.07" pos="0.01 -0.045 0.1025"/>
        <geom name="iiwa_link_1_c4" class="iiwa_col" size="0.07" pos="-0.01 -0.045 0.1025"/>
        <geom name="iiwa_link_1_v0" class="iiwa_vis" type="capsule" size="0.075" fromto="0 0 0.01 0 -0.025 0.13"/>
        <geom name="iiwa_link_1_v1" class="iiwa_vis" type="cylinder" size="0.07" fromto="0 -0.075 0.2025 0 0.02 0.2025"/>

        <!-- URDF rpy (pi/2, 0, pi) -->
        <body name="iiwa_link_2" pos="0 0 0.2025" quat="0 0 1 1">
          <inertial pos="0.0003 0.059 0.042" mass="6.35" fullinertia="0.0305 0.0304 0.011 0 0 0"/>
          <joint name="iiwa_joint_2" range="-2.09439510239 2.09439510239"/>
          <geom name="iiwa_link_2_c0" class="iiwa_col" size="0.095" pos="0 0 -0.01"/>
          <geom name="iiwa_link_2_c1" class="iiwa_col" size="0.09" pos="0 0 0.045"/>
          <geom name="iiwa_link_2_c2" class="iiwa_col" size="0.07" pos="-0.01 0.04 0.054"/>
          <geom name="iiwa_link_2_c3" class="iiwa_col" size="0.065" pos="-0.01 0.09 0.04"/>
          <geom name="iiwa_link_2_c4" class="iiwa_col" size="0.065" pos="-0.01 0.13 0.02"/>
          <geom name="iiwa_link_2_c5" class="iiwa_col" size="0.07" pos="0.01 0.04 0.054"/>
          <geom name="iiwa_link_2_c6" class="iiwa_col" size="0.065" pos="0.01 0.09 0.04"/>
          <geom name="iiwa_link_2_c7" class="iiwa_col" size="0.065" pos="0.01 0.13 0.02"/>
          <geom name="iiwa_link_2_c8" class="iiwa_col" size="0.075" pos="0 0.18 0"/>
          <geom name="iiwa_link_2_v0" class="iiwa_vis_orange" type="cylinder" size="0.08" fromto="0 0 -0.06 0 0 0.07"/>
          <geom name="iiwa_link_2_v1" class="iiwa_vis_orange" type="capsule" size="0.065" fromto="0 0.04 0.045 0 0.15 0.015"/>
          <geom name="iiwa_link_2_v2" class="iiwa_vis" type="cylinder" size="0.07" fromto="0 0.15 0 0 0.2045 0"/>

          <!-- URDF rpy (pi/2, 0, pi) -->
          <body name="iiwa_link_3" pos="0 0.2045 0" quat="0 0 1 1">
            <inertial pos="0 0.03 0.13" mass="3.5" fullinertia="0.025 0.0238 0.0076 0 0 0"/>
            <joint name="iiwa_joint_3" range="-2.96705972839 2.96705972839"/>
            <geom name="iiwa_link_3_c0" class="iiwa_col" size="0.075" pos="0 0 0.0355"/>
            <geom name="iiwa_link_3_c1" class="iiwa_col" size="0.06" pos="0.01 0.023 0.0855"/>
            <geom name="iiwa_link_3_c2" class="iiwa_col" size="0.055" pos="0.01 0.048 0.1255"/>
            <geom name="iiwa_link_3_c3" class="iiwa_col" size="0.06" pos="0.01 0.056 0.1755"/>
            <geom name="iiwa_link_3_c4" class="iiwa_col" size="0.06" pos="-0.01 0.023 0.0855"/>
            <geom name="iiwa_link_3_c5" class="iiwa_col" size="0.055" pos="-0.01 0.048 0.1255"/>
            <geom name="iiwa_link_3_c6" class="iiwa_col" size="0.06" pos="-0.01 0.056 0.1755"/>
            <geom name="iiwa_link_3_c7" class="iiwa_col" size="0.075" pos="0 0.045 0.2155"/>
            <geom name="iiwa_link_3_c8" class="iiwa_col" size="0.075" pos="0 0 0.2155"/>
            <geom name="iiwa_link_3_v0" class="iiwa_vis" type="cylinder" size="0.07" fromto="0 0 0 0 0 0.06"/>
            <geom name="iiwa_link_3_v1" class="iiwa_vis" type="capsule" size="0.06" fromto="0 0.02 0.07 0 0.05 0.17"/>
            <geom name="iiwa_link_3_v2" class="iiwa_vis" type="cylinder" size="0.072" fromto="0 -0.06 0.2155 0 0.06 0.2155"/>

            <!-- URDF rpy (pi/2, 0, 0) -->
            <body name="iiwa_link_4" pos="0 0 0.2155" quat="1 1 0 0">
              <inertial pos="0 0.067 0.034" mass="3.5" fullinertia="0.017 0.0164 0.006 0 0 0"/>
              <joint name="iiwa_joint_4" range="-2.09439510239 2.09439510239"/>
              <geom name="iiwa_link_4_c0" class="iiwa_col" size="0.078" pos="0 0.01 0.046"/>
              <geom name="iiwa_link_4_c1" class="iiwa_col" size="0.06" pos="0.01 0.06 0.052"/>
              <geom name="iiwa_link_4_c2" class="iiwa_col" size="0.065" pos="0.01 0.12 0.034"/>
              <geom name="iiwa_link_4_c3" class="iiwa_col" size="0.06" pos="-0.01 0.06 0.052"/>
              <geom name="iiwa_link_4_c4" class="iiwa_col" size="0.065" pos="-0.01 0.12 0.034"/>
              <geom name="iiwa_link_4_c5" class="iiwa_col" size="0.075" pos="0 0.184 0"/>
              <geom name="iiwa_link_4_v0" class="iiwa_vis_orange" type="cylinder" size="0.072" fromto="0 0 -0.04 0 0 0.08"/>
              <geom name="iiwa_link_4_v1" class="iiwa_vis_orange" type="capsule" size="0.06" fromto="0 0.04 0.05 0 0.13 0.025"/>
              <geom name="iiwa_link_4_v2" class="iiwa_vis" type="cylinder" size="0.065" fromto="0 0.13 0 0 0.1845 0"/>

              <!-- URDF rpy (-pi/2, pi, 0) -->
              <body name="iiwa_link_5" pos="0 0.1845 0" quat="0 0 1 1">
                <inertial pos="0.0001 0.021 0.076" mass="3.5" fullinertia="0.01 0.0087 0.00449 0 0 0"/>
                <joint name="iiwa_joint_5" range="-2.96705972839 2.96705972839"/>
                <geom name="iiwa_link_5_c0" class="iiwa_col" size="0.075" pos="0 0 0.0335"/>
                <geom name="iiwa_link_5_c1" class="iiwa_col" size="0.05" pos="-0.012 0.031 0.0755"/>
                <geom name="iiwa_link_5_c2" class="iiwa_col" size="0.05" pos="0.012 0.031 0.0755"/>
                <geom name="iiwa_link_5_c3" class="iiwa_col" size="0.04" pos="-0.012 0.06 0.1155"/>
                <geom name="iiwa_link_5_c4" class="iiwa_col" size="0.04" pos="0.012 0.06 0.1155"/>
                <geom name="iiwa_link_5_c5" class="iiwa_col" size="0.04" pos="-0.01 0.065 0.1655"/>
                <geom name="iiwa_link_5_c6" class="iiwa_col" size="0.04" pos="0.01 0.065 0.1655"/>
                <geom name="iiwa_link_5_c7" class="iiwa_col" size="0.035" pos="-0.012 0.065 0.1855"/>
                <geom name="iiwa_link_5_c8" class="iiwa_col" size="0.035" pos="0.012 0.065 0.1855"/>
                <geom name="iiwa_link_5_v0" class="iiwa_vis" type="cylinder" size="0.068" fromto="0 0 0 0 0 0.06"/>
                <geom name="iiwa_link_5_v1" class="iiwa_vis" type="capsule" size="0.045" fromto="0 0.02 0.075 0 0.06 0.17"/>
                <geom name="iiwa_link_5_v2" class="iiwa_vis" type="cylinder" size="0.062" fromto="0 -0.05 0.2155 0 0.05 0.2155"/>

                <!-- URDF rpy (pi/2, 0, 0) -->
                <body name="iiwa_link_6" pos="0 0 0.2155" quat="1 1 0 0">
                  <inertial pos="0 0.0006 0.0004" mass="1.8" fullinertia="0.0049 0.0047 0.0036 0 0 0"/>
                  <joint name="iiwa_joint_6" range="-2.09439510239 2.09439510239"/>
                  <geom name="iiwa_link_6_c0" class="iiwa_col" size="0.055" pos="0 0 -0.059"/>
                  <geom name="iiwa_link_6_c1" class="iiwa_col" size="0.065" pos="0 -0.03 0.011"/>
                  <geom name="iiwa_link_6_c2" class="iiwa_col" size="0.08" pos="0 0 0"/>
                  <geom name="iiwa_link_6_v0" class="iiwa_vis_orange" type="cylinder" size="0.065" fromto="0 0 -0.06 0 0 0.05"/>
                  <geom name="iiwa_link_6_v1" class="iiwa_vis" type="cylinder" size="0.055" fromto="0 0.02 0 0 0.081 0"/>

                  <!-- URDF rpy (-pi/2, pi, 0) -->
                  <body name="iiwa_link_7" pos="0 0.081 0" quat="0 0 1 1">
                    <inertial pos="0 0 0.02" mass="1.2" fullinertia="0.001 0.001 0.001 0 0 0"/>
                    <joint name="iiwa_joint_7" range="-3.05432619099 3.05432619099"/>
                    <geom name="iiwa_link_7_c0" class="iiwa_col" size="0.06" pos="0 0 0.001"/>
                    <geom name="iiwa_link_7_v0" class="iiwa_vis" type="cylinder" size="0.045" fromto="0 0 0 0 0 0.04"/>
                    <geom name="iiwa_link_7_v1" class="iiwa_vis" type="cylinder" size="0.032" fromto="0 0 0.04 0 0 0.045"
                          rgba="0.6 0.6 0.6 1"/>
                    <!-- flange (URDF iiwa_link_ee_kuka, rpy (pi, pi, pi) = identity): the planner's end effector;
                         approach axis = its z axis, pointing out of the flange -->
                    <site name="iiwa_link_ee_kuka" pos="0 0 0.045" size="0.012" rgba="0 0.8 0 1"/>
                    <!-- ROS tool0 frame (URDF iiwa_link_ee, rpy (0, -pi/2, 0)): x axis out of the flange -->
                    <site name="iiwa_link_ee" pos="0 0 0.045" quat="1 0 -1 0" size="0.008" rgba="0 0 0.8 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the base's spheres overlap link 1's at every configuration (MuJoCo's parent-child filter
         does not apply: the base is welded to the world) -->
    <exclude body1="iiwa_link_0" body2="iiwa_link_1"/>
    <!-- the fat wrist spheres of links 5 and 7 meet when joint 6 bends far (15 % of random
         configurations); the real wrist cannot hit itself within the joint 6 range, and Drake's
         URDF filters links 5-7 as one collision group ("wrist") -->
    <exclude body1="iiwa_link_5" body2="iiwa_link_7"/>
    <!-- links two apart (and the base and link 3) never touch, but pass within 2-6 cm of each
         other at the joint between them, which would cap every safety distance planning can ask
         for at that gap; excluded, as on Baxter -->
    <exclude body1="iiwa_link_0" body2="iiwa_link_2"/>
    <exclude body1="iiwa_link_0" body2="iiwa_link_3"/>
    <exclude body1="iiwa_link_1" body2="iiwa_link_3"/>
    <exclude body1="iiwa_link_2" body2="iiwa_link_4"/>
    <exclude body1="iiwa_link_3" body2="iiwa_link_5"/>
    <exclude body1="iiwa_link_4" body2="iiwa_link_6"/>
  </contact>

  <actuator>
    <!-- torque motors, gear 1, ctrlrange = URDF effort (N m) -->
    <motor name="iiwa_joint_1" joint="iiwa_joint_1" gear="1" ctrllimited="true" ctrlrange="-320 320"/>
    <motor name="iiwa_joint_2" joint="iiwa_joint_2" gear="1" ctrllimited="true" ctrlrange="-320 320"/>
    <motor name="iiwa_joint_3" joint="iiwa_joint_3" gear="1" ctrllimited="true" ctrlrange="-176 176"/>
    <motor name="iiwa_joint_4" joint="iiwa_joint_4" gear="1" ctrllimited="true" ctrlrange="-176 176"/>
    <motor name="iiwa_joint_5" joint="iiwa_joint_5" gear="1" ctrllimited="true" ctrlrange="-110 110"/>
    <motor name="iiwa_joint_6" joint="iiwa_joint_6" gear="1" ctrllimited="true" ctrlrange="-40 40"/>
    <motor name="iiwa_joint_7" joint="iiwa_joint_7" gear="1" ctrllimited="true" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
