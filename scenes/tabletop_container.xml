<!-- pchekov tabletop scene with an open-top container (reconstruction, see models/baxter/README.md). World frame = Baxter base frame. -->
<mujoco model="baxter_tabletop_container">
  <include file="../models/baxter/baxter.xml"/>

  <statistic center="0.5 -0.3 0" extent="1.6"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="-140" elevation="-25"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <custom>
    <text name="pchekov:title" data="Tabletop with a Container"/>
    <text name="pchekov:planning_arm" data="right"/>
    <text name="pchekov:paper_scenario" data="container"/>
    <!-- queries (docs/scenes.md): the start's gripper 0.07-0.40 m above the table top and not
         above the container's footprint grown by 0.05 m; the goal's inside the container,
         0.06-0.12 m above its floor and 0.06 m clear of its walls; pointing down within 30
         degrees. The bounds are written to the last digit, as the committed runs computed them
         from the container's geoms -->
    <numeric name="pchekov:queries:start_region" data="0.50 -0.70 -0.08 0.85 0.00 0.25"/>
    <numeric name="pchekov:queries:start_exclusion" data="0.49999999999999994 -0.55 -1e9 0.9 -0.14999999999999997 1e9"/>
    <numeric name="pchekov:queries:goal_region" data="0.6249999999999999 -0.425 -0.07499999999999998 0.775 -0.27499999999999997 -0.014999999999999986"/>
    <numeric name="pchekov:queries:max_tilt" data="0.5235987755982988"/>
  </custom>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.5 -1.5 2.5" dir="-0.5 0.5 -1" directional="true" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-1 1 2.5" dir="0.3 -0.3 -1" directional="true" diffuse="0.3 0.3 0.3" castshadow="false"/>

    <camera name="workspace" pos="2.40 -2.10 1.20" xyaxes="0.688 0.725 0 -0.285 0.271 0.919" fovy="45"/>
    <camera name="overhead" pos="0.55 -0.20 2.60" xyaxes="0 -1 0 1 0 0" fovy="45"/>

    <!-- floor: 0.93 m below the base frame -->
    <geom name="floor" class="env" type="plane" pos="0 0 -0.93" size="3 3 0.1" material="floor" rgba="1 1 1 1"/>

    <!-- table: top surface at z = -0.15, x 0.475..1.225, y -0.80..0.40 -->
    <geom name="table_top" class="env" type="box" pos="0.85 -0.20 -0.175" size="0.375 0.60 0.025" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg0" class="env" type="box" pos="0.515 -0.76 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg1" class="env" type="box" pos="0.515 0.36 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg2" class="env" type="box" pos="1.185 -0.76 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg3" class="env" type="box" pos="1.185 0.36 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>

    <!-- open-top container on the table: centre (0.70, -0.35), outer 0.30 x 0.30 x 0.20 m
         (z -0.15..0.05), walls 0.015 m, floor 0.015 m -->
    <geom name="container_floor" class="env" type="box" pos="0.70 -0.35 -0.1425" size="0.15 0.15 0.0075" rgba="0.15 0.45 0.75 1"/>
    <geom name="container_wall_xn" class="env" type="box" pos="0.5575 -0.35 -0.0425" size="0.0075 0.15 0.0925" rgba="0.15 0.45 0.75 1"/>
    <geom name="container_wall_xp" class="env" type="box" pos="0.8425 -0.35 -0.0425" size="0.0075 0.15 0.0925" rgba="0.15 0.45 0.75 1"/>
    <geom name="container_wall_yn" class="env" type="box" pos="0.70 -0.4925 -0.0425" size="0.135 0.0075 0.0925" rgba="0.15 0.45 0.75 1"/>
    <geom name="container_wall_yp" class="env" type="box" pos="0.70 -0.2075 -0.0425" size="0.135 0.0075 0.0925" rgba="0.15 0.45 0.75 1"/>
  </worldbody>

  <keyframe>
    <!-- qpos: right_s0 s1 e0 e1 w0 w1 w2, left_s0 s1 e0 e1 w0 w1 w2, head_pan.
         right arm: neutral pose with s0 = 0.2 (gripper at (0.738, -0.706, 0.195), pointing down);
         left arm: neutral pose (held there by the simulator). ctrl = gravity torques at this pose. -->
    <key name="home" qpos="0.2 -0.55 0 0.75 0 1.26 0  0 -0.55 0 0.75 0 1.26 0  0"
         ctrl="0 -47.5825 0.0256 -13.539 0.1972 -0.0646 0.0006  0 -47.5825 0.0256 -13.539 0.1972 -0.0646 0.0006"/>
  </keyframe>
</mujoco>
