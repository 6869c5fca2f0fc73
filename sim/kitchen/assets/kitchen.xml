<!--
  Vis2Plan kitchen, modeled on LIBERO KITCHEN_SCENE9.
  Frame: x to the right, y away from the agentview camera, z up; the table top is z = 0.
  Units: meters, kilograms, seconds.  The offscreen buffer matches the 128x128 images and the
  lights cast no shadows: that is what keeps CPU rendering under a millisecond per frame.
-->
<mujoco model="vis2plan_kitchen">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" cone="elliptic" impratio="10" noslip_iterations="2">
    <flag multiccd="enable"/>
  </option>

  <visual>
    <global offwidth="128" offheight="128"/>
    <quality shadowsize="0" offsamples="0" numslices="20" numstacks="2" numquads="1"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
  </visual>

  <default>
    <geom solref="0.008 1" solimp="0.95 0.99 0.001" friction="1 0.01 0.001"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="collision">
      <geom group="3" rgba="0.5 0.5 0.5 0"/>
    </default>
    <default class="wood">
      <geom rgba="0.55 0.36 0.20 1" friction="0.8 0.01 0.001"/>
    </default>
    <default class="pad">
      <geom friction="2.0 0.1 0.001" condim="4" rgba="0.15 0.15 0.17 1"/>
    </default>
  </default>

  <asset>
    <texture name="table_tex" type="2d" builtin="flat" rgb1="0.78 0.74 0.66" width="16" height="16"/>
    <material name="table_mat" texture="table_tex"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.2 -0.6 1.6" dir="-0.1 0.4 -1" castshadow="false" diffuse="0.55 0.55 0.55"/>
    <light name="fill" pos="-0.6 0.4 1.2" dir="0.4 -0.2 -1" castshadow="false" diffuse="0.25 0.25 0.25"/>
    <camera name="agentview" pos="-0.02 -0.60 0.80" xyaxes="1 0 0 0 0.80 0.60" fovy="50"/>
    <geom name="backdrop" class="visual" type="box" size="3 0.01 1.5" pos="0 0.9 0.3" rgba="0.62 0.66 0.70 1"/>
    <geom name="floor" class="visual" type="box" size="3 3 0.01" pos="0 0 -0.76" rgba="0.30 0.30 0.32 1"/>

    <!-- table: top surface at z = 0 -->
    <body name="table">
      <geom name="table_top" type="box" size="0.56 0.42 0.025" pos="0 0.06 -0.025" material="table_mat"/>
    </body>

    <!-- flat stove on the right: base, burner (glows when the knob is on), knob on a hinge -->
    <body name="stove" pos="0.27 0.02 0">
      <geom name="stove_base" type="box" size="0.105 0.105 0.01" pos="0 0 0.01" rgba="0.12 0.12 0.13 1"/>
      <geom name="stove_burner" class="visual" type="cylinder" size="0.084 0.0015" pos="0 0 0.0205" rgba="0.25 0.25 0.26 1"/>
      <geom name="stove_grate" class="visual" type="cylinder" size="0.035 0.0018" pos="0 0 0.0206" rgba="0.17 0.17 0.18 1"/>
      <!-- power lamp: lit while the stove is on, visible even when a pan covers the burner -->
      <geom name="stove_lamp" class="visual" type="box" size="0.016 0.007 0.0015" pos="-0.07 -0.091 0.0205" rgba="0.30 0.12 0.12 1"/>
      <geom name="knob_base" class="visual" type="cylinder" size="0.013 0.004" pos="0.085 -0.09 0.024" rgba="0.7 0.7 0.72 1"/>
      <body name="knob" pos="0.085 -0.09 0.02">
        <!-- angle 0 = off (lever points to the front); turning it counter-clockwise seen from above turns it on -->
        <joint name="knob_hinge" type="hinge" axis="0 0 1" range="0 1.6" damping="0.02" frictionloss="0.01" armature="0.0005"/>
        <geom name="knob_lever" type="box" size="0.005 0.021 0.008" pos="0 -0.019 0.012" rgba="0.85 0.85 0.88 1" mass="0.02"/>
        <geom name="knob_cap" type="cylinder" size="0.009 0.009" pos="0 0 0.012" rgba="0.85 0.85 0.88 1" mass="0.01"/>
      </body>
    </body>

    <!-- wooden two-layer shelf on the left: bottom compartment (open to the front) and top surface -->
    <body name="shelf" pos="-0.31 0.06 0">
      <geom name="shelf_floor" class="wood" type="box" size="0.125 0.105 0.006" pos="0 0 0.006"/>
      <geom name="shelf_top" class="wood" type="box" size="0.125 0.105 0.007" pos="0 0 0.095"/>
      <geom name="shelf_left" class="wood" type="box" size="0.007 0.105 0.051" pos="-0.118 0 0.051"/>
      <geom name="shelf_right" class="wood" type="box" size="0.007 0.105 0.051" pos="0.118 0 0.051"/>
      <geom name="shelf_back" class="wood" type="box" size="0.125 0.006 0.051" pos="0 0.099 0.051"/>
    </body>

    <!-- frying pan; the handle points to the front so that it can be grasped from outside the shelf -->
    <body name="pan" pos="0 -0.03 0">
      <freejoint name="pan_joint"/>
      <geom name="pan_body" class="collision" type="cylinder" size="0.07 0.017" pos="0 0 0.017" mass="0.16"/>
      <geom name="pan_outer" class="visual" type="cylinder" size="0.07 0.016" pos="0 0 0.017" rgba="0.20 0.21 0.23 1"/>
      <geom name="pan_inner" class="visual" type="cylinder" size="0.061 0.0012" pos="0 0 0.0335" rgba="0.36 0.37 0.40 1"/>
      <geom name="pan_handle" type="box" size="0.011 0.065 0.007" pos="0 -0.13 0.026" rgba="0.12 0.08 0.05 1" mass="0.04" friction="1.5 0.05 0.001" condim="4"/>
    </body>

    <!-- white bowl, behind the pan -->
    <body name="bowl" pos="0 0.14 0">
      <freejoint name="bowl_joint"/>
      <geom name="bowl_body" class="collision" type="cylinder" size="0.045 0.024" pos="0 0 0.024" mass="0.12" friction="1.5 0.05 0.001" condim="4"/>
      <geom name="bowl_outer" class="visual" type="cylinder" size="0.045 0.0235" pos="0 0 0.024" rgba="0.95 0.95 0.93 1"/>
      <geom name="bowl_inner" class="visual" type="cylinder" size="0.037 0.0012" pos="0 0 0.0478" rgba="0.80 0.80 0.78 1"/>
    </body>

    <!-- floating parallel-jaw gripper: a mocap target pulls the hand through a weld -->
    <body name="gripper_target" mocap="true" pos="0.05 -0.12 0.30"/>
    <body name="gripper" pos="0.05 -0.12 0.30" gravcomp="1">
      <freejoint name="gripper_joint"/>
      <site name="grip_site" pos="0 0 0" size="0.004" rgba="1 0 0 0" group="4"/>
      <geom name="palm" type="box" size="0.075 0.02 0.012" pos="0 0 0.086" rgba="0.62 0.63 0.66 1" mass="0.4"/>
      <geom name="wrist" type="cylinder" size="0.022 0.03" pos="0 0 0.13" rgba="0.45 0.46 0.5 1" mass="0.1"/>
      <body name="finger_left" pos="0 0 0" gravcomp="1">
        <joint name="finger_left_joint" type="slide" axis="-1 0 0" range="0 0.062" damping="15" armature="0.05"/>
        <!-- the pad juts inward from the link's foot, so that only pads touch what is grasped -->
        <geom name="finger_left_link" type="box" size="0.005 0.012 0.031" pos="-0.013 0 0.043" rgba="0.55 0.56 0.6 1" mass="0.03"/>
        <geom name="finger_left_pad" class="pad" type="box" size="0.004 0.018 0.016" pos="-0.004 0 0" mass="0.01"/>
      </body>
      <body name="finger_right" pos="0 0 0" gravcomp="1">
        <joint name="finger_right_joint" type="slide" axis="1 0 0" range="0 0.062" damping="15" armature="0.05"/>
        <geom name="finger_right_link" type="box" size="0.005 0.012 0.031" pos="0.013 0 0.043" rgba="0.55 0.56 0.6 1" mass="0.03"/>
        <geom name="finger_right_pad" class="pad" type="box" size="0.004 0.018 0.016" pos="0.004 0 0" mass="0.01"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="finger_left" body2="finger_right"/>
  </contact>

  <equality>
    <weld name="gripper_weld" body1="gripper_target" body2="gripper" solref="0.02 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <position name="finger_left_act" joint="finger_left_joint" kp="2000" ctrlrange="0 0.062" forcerange="-25 25"/>
    <position name="finger_right_act" joint="finger_right_joint" kp="2000" ctrlrange="0 0.062" forcerange="-25 25"/>
  </actuator>
</mujoco>
