<!--
  mg parallel-jaw gripper, written for mg (no vendor model). It mounts on the 7-DoF arm's flange:
  mg_envs/robots.py attaches this file's world at the arm's site "flange" with MjSpec.attach
  (robot "iiwa14_gripper"), every name here taking the prefix "gripper_" (body gripper_palm,
  site gripper_tcp, actuator gripper_fingers, ...). This file's world frame is thus the flange
  frame: z out of the flange, towards the fingers.

  palm: a coupling (z 0 ... 0.02 m, render only: it lies inside the arm's link 7 and the cap of
    link 6's capsule, which would otherwise touch it at every configuration) and a box
    0.06 x 0.11 x 0.05 m (z 0.02 ... 0.07); 0.7 kg.
  fingers: finger_left and finger_right, 0.1 kg each, on slide joints finger_left_slide (+y) and
    finger_right_slide (-y) from 0 (closed: the pads touch at y = 0) to 0.04 m (open: 0.08 m
    between the pads), on the palm's top face. The equality "finger_coupling" keeps
    finger_right_slide = finger_left_slide (stiff: solref 0.005, solimp 0.99 0.999).
    Each finger is a box 0.024 x 0.012 x 0.05 m with a pad 0.024 x 0.004 x 0.04 m on its inner
    face. Pads: condim 4 (slip and twist friction), friction 1.2, and priority 1, so that their
    stiff solref 0.005 / solimp 0.99 0.999 set every pad contact: with MuJoCo's default contact
    softness a held 0.1 kg cube creeps down the pads by ~2 mm/s, with these by ~0.1 mm/s.
  actuator "fingers": the one actuator, a position servo on finger_left_slide; ctrl is each
    finger's target opening in m (-0.01 closes: 1 cm past the pads' meeting, 0.04 opens);
    kp 1000 N/m, critically damped (dampratio 1), force within ±40 N. Commanders move the
    target at the fingers' 0.1 m/s velocity limit (ArmEnv's gripper group does): a jump of the
    target from open to closed would slam them shut at ~1 m/s. Through the coupling each
    pad squeezes an object of width w with kp (w/2 - ctrl) / 2: 5 N on the thinnest object
    (a mug's 3 mm rim: its weight of 2.5 N held with friction 1.2 at both pads, and a shake's
    inertia), 15 N on a 4 cm one. With kp 200 and a closed target of 0 a 7 mm rim got 0.36 N and
    every mug slipped out.
  site "tcp": the tool centre point, midway between the pads' centres, 0.10 m from the flange,
    axes those of the flange (z the approach direction, y the closing direction).
  Fingers collide with the world; not with the palm (MuJoCo skips contacts between a body and
  its parent), nor with each other (an <exclude>: the joint limits stop them at 0).
  Velocity limits 0.1 m/s per finger. Total mass 0.9 kg; inertias are those of solid boxes.
  Collision spheres for planners: gripper_spheres.json beside this file.
-->
<mujoco model="gripper">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <custom>
    <!-- m/s -->
    <numeric name="velocity_limits" data="0.1 0.1"/>
  </custom>

  <default>
    <default class="jaw">
      <joint type="slide" range="0 0.04" damping="1" armature="0.01"/>
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.8 0.02 0.0001" rgba="0.2 0.2 0.2 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1"/>
      </default>
      <default class="pad">
        <geom condim="4" friction="1.2 0.01 0.0001" priority="1" solref="0.005 1" solimp="0.99 0.999 0.001"
              rgba="0.1 0.5 0.9 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="palm" childclass="jaw">
      <inertial pos="0 0 0.04" mass="0.7" diaginertia="0.000992 0.000496 0.000916"/>
      <geom name="palm_coupling" class="visual" type="cylinder" fromto="0 0 0 0 0 0.02" size="0.04"/>
      <geom name="palm_geom" pos="0 0 0.045" size="0.03 0.055 0.025"/>
      <site name="tcp" pos="0 0 0.10" size="0.005" rgba="0 1 0 1"/>

      <body name="finger_left" pos="0 0 0.07">
        <joint name="finger_left_slide" axis="0 1 0"/>
        <inertial pos="0 0.008 0.025" mass="0.1" diaginertia="2.30e-5 2.56e-5 6.93e-6"/>
        <geom name="finger_left_geom" pos="0 0.010 0.025" size="0.012 0.006 0.025"/>
        <geom name="finger_left_pad" class="pad" pos="0 0.002 0.03" size="0.012 0.002 0.02"/>
      </body>

      <body name="finger_right" pos="0 0 0.07">
        <joint name="finger_right_slide" axis="0 -1 0"/>
        <inertial pos="0 -0.008 0.025" mass="0.1" diaginertia="2.30e-5 2.56e-5 6.93e-6"/>
        <geom name="finger_right_geom" pos="0 -0.010 0.025" size="0.012 0.006 0.025"/>
        <geom name="finger_right_pad" class="pad" pos="0 -0.002 0.03" size="0.012 0.002 0.02"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude name="finger_exclude" body1="finger_left" body2="finger_right"/>
  </contact>

  <equality>
    <joint name="finger_coupling" joint1="finger_right_slide" joint2="finger_left_slide" polycoef="0 1 0 0 0"
           solref="0.005 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <actuator>
    <position name="fingers" joint="finger_left_slide" kp="1000" dampratio="1" ctrlrange="-0.01 0.04" forcerange="-40 40"/>
  </actuator>
</mujoco>
