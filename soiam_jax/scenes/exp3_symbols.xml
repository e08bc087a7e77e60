<!-- Experiment 3 and 4 (paper Sec. 5.5-5.6, Fig. 15-16): eight blocks on a circle, photographs and the
     digits 1-4; a digit block's place has an English and a Japanese name (place_one, place_ichi). -->
<mujoco model="exp3_symbols">
  <include file="epuck.xml"/>
  <asset>
    <texture name="photo_brick" type="2d" file="textures/photo_brick.png"/>
    <texture name="photo_camera" type="2d" file="textures/photo_camera.png"/>
    <texture name="photo_coffee" type="2d" file="textures/photo_coffee.png"/>
    <texture name="photo_chelsea" type="2d" file="textures/photo_chelsea.png"/>
    <texture name="photo_rocket" type="2d" file="textures/photo_rocket.png"/>
    <texture name="digit_1" type="2d" file="textures/digit_1.png"/>
    <texture name="digit_2" type="2d" file="textures/digit_2.png"/>
    <texture name="digit_3" type="2d" file="textures/digit_3.png"/>
    <texture name="digit_4" type="2d" file="textures/digit_4.png"/>
    <material name="floor" rgba="0.55 0.55 0.55 1"/>
    <material name="wall" texture="photo_brick" rgba="1 1 1 1"/>
    <material name="photo_camera" texture="photo_camera" rgba="1 1 1 1"/>
    <material name="photo_coffee" texture="photo_coffee" rgba="1 1 1 1"/>
    <material name="photo_chelsea" texture="photo_chelsea" rgba="1 1 1 1"/>
    <material name="photo_rocket" texture="photo_rocket" rgba="1 1 1 1"/>
    <material name="digit_1" texture="digit_1" rgba="1 1 1 1"/>
    <material name="digit_2" texture="digit_2" rgba="1 1 1 1"/>
    <material name="digit_3" texture="digit_3" rgba="1 1 1 1"/>
    <material name="digit_4" texture="digit_4" rgba="1 1 1 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" material="floor" contype="1" conaffinity="1"/>
    <geom name="wall_north" type="box" pos="0 0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_south" type="box" pos="0 -0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_east" type="box" pos="0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_west" type="box" pos="-0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="block_one" type="box" pos="0.45 0.0 0.06" size="0.06 0.06 0.06" material="digit_1" contype="2" conaffinity="2"/>
    <site name="place_one" pos="0.250 0.000 0" euler="0 0 0.0000" size="0.01"/>
    <site name="place_ichi" pos="0.250 0.000 0" euler="0 0 0.0000" size="0.01"/>
    <geom name="block_camera" type="box" pos="0.318 0.318 0.06" size="0.06 0.06 0.06" material="photo_camera" contype="2" conaffinity="2"/>
    <site name="place_camera" pos="0.177 0.177 0" euler="0 0 0.7854" size="0.01"/>
    <geom name="block_two" type="box" pos="0.0 0.45 0.06" size="0.06 0.06 0.06" material="digit_2" contype="2" conaffinity="2"/>
    <site name="place_two" pos="0.000 0.250 0" euler="0 0 1.5708" size="0.01"/>
    <site name="place_ni" pos="0.000 0.250 0" euler="0 0 1.5708" size="0.01"/>
    <geom name="block_coffee" type="box" pos="-0.318 0.318 0.06" size="0.06 0.06 0.06" material="photo_coffee" contype="2" conaffinity="2"/>
    <site name="place_coffee" pos="-0.177 0.177 0" euler="0 0 2.3562" size="0.01"/>
    <geom name="block_three" type="box" pos="-0.45 0.0 0.06" size="0.06 0.06 0.06" material="digit_3" contype="2" conaffinity="2"/>
    <site name="place_three" pos="-0.250 0.000 0" euler="0 0 3.1416" size="0.01"/>
    <site name="place_san" pos="-0.250 0.000 0" euler="0 0 3.1416" size="0.01"/>
    <geom name="block_chelsea" type="box" pos="-0.318 -0.318 0.06" size="0.06 0.06 0.06" material="photo_chelsea" contype="2" conaffinity="2"/>
    <site name="place_chelsea" pos="-0.177 -0.177 0" euler="0 0 -2.3562" size="0.01"/>
    <geom name="block_four" type="box" pos="-0.0 -0.45 0.06" size="0.06 0.06 0.06" material="digit_4" contype="2" conaffinity="2"/>
    <site name="place_four" pos="0.000 -0.250 0" euler="0 0 -1.5708" size="0.01"/>
    <site name="place_yon" pos="0.000 -0.250 0" euler="0 0 -1.5708" size="0.01"/>
    <geom name="block_rocket" type="box" pos="0.318 -0.318 0.06" size="0.06 0.06 0.06" material="photo_rocket" contype="2" conaffinity="2"/>
    <site name="place_rocket" pos="0.177 -0.177 0" euler="0 0 -0.7854" size="0.01"/>
    <site name="spawn_centre" pos="0 0 0" size="0.01"/>
  </worldbody>
</mujoco>
