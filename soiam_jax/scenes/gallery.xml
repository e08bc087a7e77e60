<!-- An arena no experiment of the paper uses, for trying navigators on a layout they were not
     tuned on: a 1.4 m x 1.0 m room with gravel walls and five photo blocks of three sizes at
     irregular bearings and distances. Places: the robot faces a block from 0.15-0.2 m
     (place_<word>, names unrelated to the photos). Spawn: off the room's centre.
     Conventions: docs/design.md, "Scenes". -->
<mujoco model="gallery">
  <include file="epuck.xml"/>
  <asset>
    <texture name="photo_astronaut" type="2d" file="textures/photo_astronaut.png"/>
    <texture name="photo_coins" type="2d" file="textures/photo_coins.png"/>
    <texture name="photo_hubble" type="2d" file="textures/photo_hubble_deep_field.png"/>
    <texture name="photo_cells" type="2d" file="textures/photo_immunohistochemistry.png"/>
    <texture name="photo_grass" type="2d" file="textures/photo_grass.png"/>
    <texture name="photo_gravel" type="2d" file="textures/photo_gravel.png"/>
    <material name="floor" rgba="0.45 0.47 0.5 1"/>
    <material name="wall" texture="photo_gravel" rgba="1 1 1 1"/>
    <material name="astronaut" texture="photo_astronaut" rgba="1 1 1 1"/>
    <material name="coins" texture="photo_coins" rgba="1 1 1 1"/>
    <material name="hubble" texture="photo_hubble" rgba="1 1 1 1"/>
    <material name="cells" texture="photo_cells" rgba="1 1 1 1"/>
    <material name="grass" texture="photo_grass" rgba="1 1 1 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.7 0.5 0.01" material="floor" contype="1" conaffinity="1"/>
    <geom name="wall_north" type="box" pos="0 0.51 0.075" size="0.72 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_south" type="box" pos="0 -0.51 0.075" size="0.72 0.01 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_east" type="box" pos="0.71 0 0.075" size="0.01 0.52 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="wall_west" type="box" pos="-0.71 0 0.075" size="0.01 0.52 0.075" material="wall" contype="2" conaffinity="2"/>
    <geom name="block_astronaut" type="box" pos="0.52 0.12 0.07" size="0.07 0.07 0.07" material="astronaut" contype="2" conaffinity="2"/>
    <geom name="block_coins" type="box" pos="0.1 0.38 0.05" size="0.05 0.05 0.05" material="coins" contype="2" conaffinity="2"/>
    <geom name="block_hubble" type="box" pos="-0.45 0.25 0.06" size="0.06 0.06 0.06" material="hubble" contype="2" conaffinity="2"/>
    <geom name="block_cells" type="box" pos="-0.4 -0.3 0.07" size="0.07 0.07 0.07" material="cells" contype="2" conaffinity="2"/>
    <geom name="block_grass" type="box" pos="0.3 -0.36 0.05" size="0.05 0.05 0.05" material="grass" contype="2" conaffinity="2"/>
    <!-- A place is where the robot stands to see its block, facing it. -->
    <site name="place_lamp" pos="0.3 0.07 0" euler="0 0 0.2244" size="0.01"/>
    <site name="place_desk" pos="0.05 0.2 0" euler="0 0 1.2998" size="0.01"/>
    <site name="place_door" pos="-0.27 0.13 0" euler="0 0 2.5536" size="0.01"/>
    <site name="place_sofa" pos="-0.23 -0.17 0" euler="0 0 -2.4872" size="0.01"/>
    <site name="place_plant" pos="0.2 -0.2 0" euler="0 0 -0.9505" size="0.01"/>
    <site name="spawn_hall" pos="-0.05 0.0 0" size="0.01"/>
  </worldbody>
</mujoco>
