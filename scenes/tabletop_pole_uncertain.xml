<!-- tabletop_pole.xml with the pole's position known to 1 cm (issue 27, item 4): the pole is a body
     whose horizontal position is Gaussian with std 0.01 m on x and y (docs/scenes.md, section 4).
     World frame = Baxter base frame. -->
<mujoco model="baxter_tabletop_pole_uncertain">
  <include file="../models/baxter/baxter.xml"/>

  <statistic center="0.5 -0.3 0" extent="1.6"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="-140" elevation="-25"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <custom>
    <text name="pchekov:title" data="Tabletop with an Uncertain Pole"/>
    <text name="pchekov:planning_arm" data="right"/>
    <text name="pchekov:paper_scenario" data="pole"/>
    <!-- queries (docs/scenes.md): the gripper 0.07-0.40 m above the table top, pointing down
         within 30 degrees, the start on one side of the pole and the goal on the other (0.10 m
         from its axis at y = -0.35; the bounds are -0.35 -+ 0.10 to the last digit, as the
         committed runs sampled them) -->
    <numeric name="pchekov:queries:start_region" data="0.50 -0.70 -0.08 0.85 -0.44999999999999996 0.25"/>
    <numeric name="pchekov:queries:goal_region" data="0.50 -0.24999999999999997 -0.08 0.85 0.00 0.25"/>
    <numeric name="pchekov:queries:max_tilt" data="0.5235987755982988"/>
    <text name="pchekov:queries:either_way" data="true"/>
    <!-- the pole's axis is known to 1 cm horizontally; its height is not in doubt -->
    <numeric name="pchekov:obstacle:pole_body:position_std" data="0.01 0.01 0"/>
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

    <!-- pole: radius 0.04, axis at (0.70, -0.35), from the table top (z -0.15) to z +0.55 (the
         capsule segment ends 0.04 below, so its rounded top is at 0.55; the lower end dips into the table) -->
    <body name="pole_body" pos="0.70 -0.35 0">
      <geom name="pole" class="env" type="capsule" size="0.04" fromto="0 0 -0.15 0 0 0.51" rgba="0.15 0.45 0.75 1"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- qpos: right_s0 s1 e0 e1 w0 w1 w2, left_s0 s1 e0 e1 w0 w1 w2, head_pan.
         right arm: neutral pose with s0 = 0.2 (gripper at (0.738, -0.706, 0.195), pointing down);
         left arm: neutral pose (held there by the simulator). ctrl = gravity torques at this pose. -->
    <key name="home" qpos="0.2 -0.55 0 0.75 0 1.26 0  0 -0.55 0 0.75 0 1.26 0  0"
         ctrl="0 -47.5825 0.0256 -13.539 0.1972 -0.0646 0.0006  0 -47.5825 0.0256 -13.539 0.1972 -0.0646 0.0006"/>
  </keyframe>
</mujoco>
