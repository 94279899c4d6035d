<!-- pchekov scene: the KUKA iiwa 14 on a stand in front of a shelf (see models/iiwa14/README.md).
     World frame = the robot's base frame (iiwa_link_0); the floor is 0.60 m below it.
     Shelf (all boards and panels 0.02 m thick, class env): open front at x = 0.55, back panel at
     x = 0.90..0.92, side panels at |y| = 0.40..0.42, boards spanning x 0.55..0.90, |y| <= 0.40:
       bottom board  z -0.02..0.00
       middle board  z  0.38..0.40   lower compartment z 0.00..0.38 (0.38 m clear)
       top board     z  0.78..0.80   upper compartment z 0.40..0.78 (0.38 m clear)
     Queries: the end effector 0.03..0.09 m inside the lower compartment (start region) and the
     upper one (goal region), within 0.05 m of the compartment's mid-height, approach axis
     horizontal into the shelf (+x) within 0.5 rad; motions between them pass the middle board's
     front edge. -->
<mujoco model="iiwa_shelf">
  <include file="../models/iiwa14/iiwa14.xml"/>

  <custom>
    <text name="pchekov:title" data="KUKA iiwa 14 at a shelf"/>
    <numeric name="pchekov:queries:start_region" data="0.58 -0.15 0.14 0.64 0.15 0.24"/>
    <numeric name="pchekov:queries:goal_region" data="0.58 -0.15 0.54 0.64 0.15 0.64"/>
    <numeric name="pchekov:queries:approach_direction" data="1 0 0"/>
    <numeric name="pchekov:queries:max_tilt" data="0.5"/>
    <text name="pchekov:queries:either_way" data="true"/>
  </custom>

  <statistic center="0.35 0 0.2" extent="1.4"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="-130" elevation="-20"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.5 -1.5 2.5" dir="-0.5 0.5 -1" directional="true" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-1 1 2.5" dir="0.3 -0.3 -1" directional="true" diffuse="0.3 0.3 0.3" castshadow="false"/>

    <!-- from behind the robot's right, looking into the shelf's openings -->
    <camera name="workspace" pos="-1.15 -1.25 1.05" xyaxes="0.623 -0.782 0 0.320 0.255 0.912" fovy="45"/>

    <geom name="floor" class="env" type="plane" pos="0 0 -0.6" size="3 3 0.1" material="floor" rgba="1 1 1 1"/>

    <!-- stand under the base: x -0.24..0.16, |y| <= 0.16, from the floor to z = -0.05, the base's
         lowest spheres resting on it (link 1, the first to turn, stays 0.13 m clear of it) -->
    <geom name="stand" class="env" type="box" pos="-0.04 0 -0.325" size="0.2 0.16 0.275" rgba="0.30 0.30 0.32 1"/>

    <!-- shelf -->
    <geom name="shelf_side_left" class="env" type="box" pos="0.735 0.41 0.10" size="0.185 0.01 0.70" rgba="0.62 0.47 0.32 1"/>
    <geom name="shelf_side_right" class="env" type="box" pos="0.735 -0.41 0.10" size="0.185 0.01 0.70" rgba="0.62 0.47 0.32 1"/>
    <geom name="shelf_back" class="env" type="box" pos="0.91 0 0.10" size="0.01 0.40 0.70" rgba="0.55 0.42 0.29 1"/>
    <geom name="shelf_board_bottom" class="env" type="box" pos="0.725 0 -0.01" size="0.175 0.40 0.01" rgba="0.62 0.47 0.32 1"/>
    <geom name="shelf_board_middle" class="env" type="box" pos="0.725 0 0.39" size="0.175 0.40 0.01" rgba="0.62 0.47 0.32 1"/>
    <geom name="shelf_board_top" class="env" type="box" pos="0.725 0 0.79" size="0.175 0.40 0.01" rgba="0.62 0.47 0.32 1"/>
  </worldbody>

  <keyframe>
    <!-- qpos: iiwa_joint_1..7. Home: elbow up, the flange 0.14 m in front of the shelf's open
         front at about the upper compartment's height, pointing down and slightly forward
         (end effector at (0.409, 0, 0.528)); the arm is 0.09 m from the shelf.
         ctrl = gravity torques at this pose (qfrc_bias at rest, = mj_inverse with qacc = 0). -->
    <key name="home" qpos="0 0 0 -1.9 0 1.0 0"
         ctrl="0 -22.0501 0 22.0688 -0.6756 -0.2870 0"/>
  </keyframe>
</mujoco>
