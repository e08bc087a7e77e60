<!-- e-puck (GCtronic/EPFL) for MuJoCo and MJX: body 74 mm across, 45 mm high, 0.15 kg; wheels of
     radius 20 mm on a 52 mm axle, at most 6.28 rad/s; camera 'eye' 30 mm ahead of the centre,
     28 mm up, looking forward (+x). Built from shapes MJX handles (docs/design.md, known traps):
     the chassis is a 12-sided convex prism mesh (24 vertices), drawn but not colliding; an
     invisible bumper sphere of the chassis' radius collides with walls and blocks only
     (sphere-box contacts are 7x cheaper in MJX than mesh-box ones, measured on the CPU with
     the same trajectories to 1 mm); the cylinder wheels and two frictionless caster spheres collide with the
     floor only. Collision bits: floor 1, walls/blocks 2. Include it from an arena file.
     The casters need priority="1": otherwise a contact takes the larger condim of its two
     geoms (the floor's 3) and the casters drag. The wheel joints carry armature (the
     gearbox's reflected inertia); without it the velocity servo slips and the robot
     pitches up under the motor's reaction torque. -->
<mujoco model="epuck">
  <compiler angle="radian"/>
  <option timestep="0.005" integrator="implicitfast" iterations="4" ls_iterations="8">
    <flag eulerdamp="disable"/>
  </option>
  <asset>
    <mesh name="epuck_chassis" vertex="0.03700 0.00000 0.006  0.03204 0.01850 0.006  0.01850 0.03204 0.006  0.00000 0.03700 0.006  -0.01850 0.03204 0.006  -0.03204 0.01850 0.006  -0.03700 0.00000 0.006  -0.03204 -0.01850 0.006  -0.01850 -0.03204 0.006  -0.00000 -0.03700 0.006  0.01850 -0.03204 0.006  0.03204 -0.01850 0.006  0.03700 0.00000 0.045  0.03204 0.01850 0.045  0.01850 0.03204 0.045  0.00000 0.03700 0.045  -0.01850 0.03204 0.045  -0.03204 0.01850 0.045  -0.03700 0.00000 0.045  -0.03204 -0.01850 0.045  -0.01850 -0.03204 0.045  -0.00000 -0.03700 0.045  0.01850 -0.03204 0.045  0.03204 -0.01850 0.045"/>
    <material name="epuck_shell" rgba="0.2 0.6 0.3 1"/>
    <material name="epuck_wheel" rgba="0.1 0.1 0.1 1"/>
  </asset>
  <worldbody>
    <body name="epuck" pos="0 0 0">
      <freejoint name="epuck_root"/>
      <geom name="epuck_chassis" type="mesh" mesh="epuck_chassis" mass="0.13" material="epuck_shell"
            contype="0" conaffinity="0"/>
      <geom name="epuck_bumper" type="sphere" size="0.037" pos="0 0 0.04" mass="0" group="3" contype="2" conaffinity="2" rgba="0 0 0 0"/>
      <geom name="caster_front" type="sphere" size="0.004" pos="0.028 0 0.004" mass="0.001"
            condim="1" priority="1" contype="1" conaffinity="0" material="epuck_wheel"/>
      <geom name="caster_back" type="sphere" size="0.004" pos="-0.028 0 0.004" mass="0.001"
            condim="1" priority="1" contype="1" conaffinity="0" material="epuck_wheel"/>
      <camera name="eye" pos="0.03 0 0.028" xyaxes="0 -1 0 0 0 1" fovy="45"/>
      <site name="epuck_centre" pos="0 0 0.02" size="0.002"/>
      <body name="wheel_left" pos="0 0.026 0.02">
        <joint name="wheel_left" type="hinge" axis="0 1 0" damping="0.0005" armature="0.0002"/>
        <geom name="wheel_left" type="cylinder" size="0.02 0.003" euler="1.5708 0 0" mass="0.01"
              friction="1.2 0.005 0.0001" contype="1" conaffinity="0" material="epuck_wheel"/>
      </body>
      <body name="wheel_right" pos="0 -0.026 0.02">
        <joint name="wheel_right" type="hinge" axis="0 1 0" damping="0.0005" armature="0.0002"/>
        <geom name="wheel_right" type="cylinder" size="0.02 0.003" euler="1.5708 0 0" mass="0.01"
              friction="1.2 0.005 0.0001" contype="1" conaffinity="0" material="epuck_wheel"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_left" joint="wheel_left" kv="0.05" ctrlrange="-6.28 6.28" ctrllimited="true"/>
    <velocity name="wheel_right" joint="wheel_right" kv="0.05" ctrlrange="-6.28 6.28" ctrllimited="true"/>
  </actuator>
</mujoco>
