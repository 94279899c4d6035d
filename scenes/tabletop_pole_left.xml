<!-- pchekov tabletop scene with a vertical pole, mirrored (y -> -y) so that Baxter's LEFT arm
     plans and the right arm, held at its neutral pose, is an obstacle. World frame = Baxter base
     frame. Otherwise as scenes/tabletop_pole.xml. -->
<mujoco model="baxter_tabletop_pole_left">
  <include file="../models/baxter/baxter.xml"/>

  <custom>
    <text name="pchekov:title" data="Tabletop with a Pole, left arm"/>
    <text name="pchekov:planning_arm" data="left"/>
    <!-- queries (docs/scenes.md): the gripper 0.07-0.40 m above the table top, pointing down
         within 30 degrees, start and goal on either side of the pole (0.10 m from its axis) -->
    <numeric name="pchekov:queries:start_region" data="0.50 0.45 -0.08 0.85 0.70 0.25"/>
    <numeric name="pchekov:queries:goal_region" data="0.50 0.00 -0.08 0.85 0.25 0.25"/>
    <numeric name="pchekov:queries:max_tilt" data="0.5235987755982988"/>
    <text name="pchekov:queries:either_way" data="true"/>
  </custom>

  <statistic center="0.5 0.3 0" extent="1.6"/>
  <visual>
    <global offwidth="1280" offheight="720" azimuth="140" elevation="-25"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.5 1.5 2.5" dir="-0.5 -0.5 -1" directional="true" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-1 -1 2.5" dir="0.3 0.3 -1" directional="true" diffuse="0.3 0.3 0.3" castshadow="false"/>

    <camera name="workspace" pos="2.40 2.10 1.20" xyaxes="-0.688 0.725 0 -0.285 -0.271 0.919" fovy="45"/>
    <camera name="overhead" pos="0.55 0.20 2.60" xyaxes="0 -1 0 1 0 0" fovy="45"/>

    <geom name="floor" class="env" type="plane" pos="0 0 -0.93" size="3 3 0.1" material="floor" rgba="1 1 1 1"/>

    <!-- table: top surface at z = -0.15, x 0.475..1.225, y -0.40..0.80 -->
    <geom name="table_top" class="env" type="box" pos="0.85 0.20 -0.175" size="0.375 0.60 0.025" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg0" class="env" type="box" pos="0.515 0.76 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg1" class="env" type="box" pos="0.515 -0.36 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg2" class="env" type="box" pos="1.185 0.76 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>
    <geom name="table_leg3" class="env" type="box" pos="1.185 -0.36 -0.565" size="0.025 0.025 0.365" rgba="0.62 0.47 0.32 1"/>

    <!-- pole: radius 0.04, axis at (0.70, 0.35), from the table top to z +0.55 -->
    <geom name="pole" class="env" type="capsule" size="0.04" fromto="0.70 0.35 -0.15 0.70 0.35 0.51" rgba="0.15 0.45 0.75 1"/>
  </worldbody>

  <keyframe>
    <!-- qpos: right_s0 s1 e0 e1 w0 w1 w2, left_s0 s1 e0 e1 w0 w1 w2, head_pan.
         right arm: neutral pose (held there by the simulator); left arm: the mirror of the pole
         scene's right-arm home (s0 = -0.2) -->
    <key name="home" qpos="0 -0.55 0 0.75 0 1.26 0  -0.2 -0.55 0 0.75 0 1.26 0  0"/>
  </keyframe>
</mujoco>
