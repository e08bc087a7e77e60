<!-- Experiment 2 (paper Sec. 5.4, Fig. 13-14), navigation test: the room of both training
     phases with neither the red nor the blue wall, blocks "1" (start) and "2" (goal). -->
<mujoco model="exp2_open">
  <include file="epuck.xml"/>
  <asset>
    <texture name="photo_brick" type="2d" file="textures/photo_brick.png"/>
    <texture name="digit_1" type="2d" file="textures/digit_1.png"/>
    <texture name="digit_2" type="2d" file="textures/digit_2.png"/>
    <material name="floor" rgba="0.55 0.55 0.55 1"/>
    <material name="wall" texture="photo_brick" rgba="1 1 1 1"/>
    <material name="digit_1" texture="digit_1" rgba="1 1 1 1"/>
    <material name="digit_2" texture="digit_2" rgba="1 1 1 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" material="floor" contype="1" conaffinity="1"/>
    <geom name="wall_north" type="box" pos="0 0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_south" type="box" pos="0 -0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_east" type="box" pos="0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_west" type="box" pos="-0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <!-- Navigation test after both phases (Fig. 14): the room with neither wall. -->
    <geom name="block_one" type="box" pos="-0.45 0.0 0.06" size="0.06 0.06 0.06" material="digit_1" contype="2" conaffinity="2"/>
    <geom name="block_two" type="box" pos="0.45 0.0 0.06" size="0.06 0.06 0.06" material="digit_2" contype="2" conaffinity="2"/>
    <site name="place_one" pos="-0.30 0 0" euler="0 0 3.1416" size="0.01"/>
    <site name="place_two" pos="0.30 0 0" euler="0 0 0" size="0.01"/>
    <site name="spawn_centre" pos="0 0 0" size="0.01"/>
  </worldbody>
</mujoco>
