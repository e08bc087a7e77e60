<!-- Experiment 1 (paper Sec. 5.3, Fig. 7-8): a walled room, 1.2 m x 1.2 m, with four blocks
     textured with photographs. Places: one per block (place_<photo>), the robot faces the
     block from 0.2 m. Spawn: the centre of the room. Conventions: docs/design.md "Scenes". -->
<mujoco model="exp1_blocks">
  <include file="epuck.xml"/>
  <asset>
    <texture name="photo_camera" type="2d" file="textures/photo_camera.png"/>
    <texture name="photo_coffee" type="2d" file="textures/photo_coffee.png"/>
    <texture name="photo_chelsea" type="2d" file="textures/photo_chelsea.png"/>
    <texture name="photo_rocket" type="2d" file="textures/photo_rocket.png"/>
    <texture name="photo_brick" type="2d" file="textures/photo_brick.png"/>
    <material name="floor" rgba="0.55 0.55 0.55 1"/>
    <material name="wall" texture="photo_brick" rgba="1 1 1 1"/>
    <material name="camera" texture="photo_camera" rgba="1 1 1 1"/>
    <material name="coffee" texture="photo_coffee" rgba="1 1 1 1"/>
    <material name="chelsea" texture="photo_chelsea" rgba="1 1 1 1"/>
    <material name="rocket" texture="photo_rocket" rgba="1 1 1 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" material="floor" contype="1" conaffinity="1"/>
    <geom name="wall_north" type="box" pos="0 0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_south" type="box" pos="0 -0.61 0.075" size="0.62 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_east" type="box" pos="0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_west" type="box" pos="-0.61 0 0.075" size="0.01 0.62 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="block_camera" type="box" pos="0.35 0.35 0.06" size="0.06 0.06 0.06" material="camera" contype="2" conaffinity="2"/>
    <geom name="block_coffee" type="box" pos="-0.35 0.35 0.06" size="0.06 0.06 0.06" material="coffee" contype="2" conaffinity="2"/>
    <geom name="block_chelsea" type="box" pos="-0.35 -0.35 0.06" size="0.06 0.06 0.06" material="chelsea" contype="2" conaffinity="2"/>
    <geom name="block_rocket" type="box" pos="0.35 -0.35 0.06" size="0.06 0.06 0.06" material="rocket" contype="2" conaffinity="2"/>
    <!-- A place is where the robot stands to see the block: 0.2 m from it, facing it. -->
    <site name="place_camera" pos="0.21 0.21 0" euler="0 0 0.7854" size="0.01"/>
    <site name="place_coffee" pos="-0.21 0.21 0" euler="0 0 2.3562" size="0.01"/>
    <site name="place_chelsea" pos="-0.21 -0.21 0" euler="0 0 -2.3562" size="0.01"/>
    <site name="place_rocket" pos="0.21 -0.21 0" euler="0 0 -0.7854" size="0.01"/>
    <site name="spawn_centre" pos="0 0 0" size="0.01"/>
  </worldbody>
</mujoco>
