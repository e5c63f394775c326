<!-- Task scene of gym_door: floor, light, the fixed `front` camera and a hinged door with a handle bar.
     Our own model (Apache-2.0, like the rest of this repository). The robot is attached at run time by
     gym_door/scene.py, which also scales the door, places it and points the camera.

     Door frame convention (paper section 3.1): in the `door_frame` and `door` bodies, +X is the normal of the
     face that carries the handle (pointing out of the door, towards the robot), +Z is the hinge axis (up),
     Y = Z x X (right-handed; the paper's "Y = X x Z" would make a reflection, not a rotation).
     `door_frame`'s origin is on the floor under the centre of the closed panel. Opening the door is a
     positive rotation about the hinge, swinging the handle towards +X. -->
<mujoco model="door_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.4 0.4 0.4" specular="0 0 0"/>
    <global offwidth="640" offheight="640"/>
    <!-- Shadows and multisampling off: 3 -> 45 frames/s for CPU (llvmpipe) rendering. -->
    <quality shadowsize="0" offsamples="0"/>
    <map znear="0.02" zfar="20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.25 0.27 0.3"
      rgb2="0.35 0.37 0.4"/>
    <material name="floor" texture="grid" texrepeat="6 6" texuniform="true" reflectance="0"/>
    <material name="wood" rgba="0.62 0.42 0.25 1"/>
    <material name="frame" rgba="0.85 0.85 0.82 1"/>
    <material name="handle" rgba="0.75 0.75 0.78 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0.5 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor" group="1"/>
    <!-- Pose set by gym_door.scene from `camera_xyz` / `camera_lookat`. -->
    <camera name="front" pos="0 0 1" fovy="60"/>

    <body name="door_frame">
      <!-- Jambs and header: static, collide with the robot; the panel (a child body) is filtered out. -->
      <geom name="jamb_hinge" type="box" size="0.02 0.02 0.44" pos="0 0.2525 0.44" material="frame"/>
      <geom name="jamb_latch" type="box" size="0.02 0.02 0.44" pos="0 -0.2525 0.44" material="frame"/>
      <geom name="header" type="box" size="0.02 0.2725 0.02" pos="0 0 0.9" material="frame"/>
      <body name="door" pos="0 0 0.45">
        <joint name="door_hinge" type="hinge" axis="0 0 1" pos="0.01 0.2275 0" range="0 1.92" damping="1"
          frictionloss="0.1" armature="0.01"/>
        <geom name="door_panel" type="box" size="0.01 0.2275 0.4" mass="2" material="wood"/>
        <!-- Handle: horizontal bar along Y, centre 8 cm off the face, kept at this size by door_scale. -->
        <body name="handle" pos="0.09 -0.1275 0">
          <geom name="handle_bar" type="capsule" size="0.012" fromto="0 -0.06 0 0 0.06 0" mass="0.1"
            material="handle" friction="1.0 0.01 0.001"/>
          <geom name="handle_post_left" type="cylinder" size="0.007" fromto="-0.08 -0.055 0 0 -0.055 0"
            mass="0.05" material="handle"/>
          <geom name="handle_post_right" type="cylinder" size="0.007" fromto="-0.08 0.055 0 0 0.055 0"
            mass="0.05" material="handle"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
