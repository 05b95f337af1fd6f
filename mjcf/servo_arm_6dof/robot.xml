<!--
  servo_arm_6dof: a 6-DOF test arm written for robotctl's tests, laid out as a MuJoCo Menagerie model comes:
  position servos (not torque motors), a spherical wrist, capsule geoms that collide, a `home` keyframe and an
  `attachment_site` at the flange. Every number and why: README.md in this folder.
-->
<mujoco model="servo_arm_6dof">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" integrator="implicitfast"/>

  <default>
    <default class="servo_arm_6dof">
      <joint type="hinge" damping="0.5" armature="0.01"/>
      <geom type="capsule" contype="1" conaffinity="1" group="2" material="link"/>
      <position kv="5" inheritrange="1"/>
      <default class="size_large">
        <joint damping="2" armature="0.05"/>
        <position kp="400" kv="40" forcerange="-80 80"/>
      </default>
      <default class="size_medium">
        <joint damping="1" armature="0.03"/>
        <position kp="200" kv="20" forcerange="-40 40"/>
      </default>
      <default class="size_small">
        <joint damping="0.2" armature="0.005"/>
        <position kp="40" kv="2" forcerange="-8 8"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.7 0.72 0.78 1"/>
    <material name="base" rgba="0.25 0.25 0.3 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="servo_arm_6dof">
      <geom name="base_plate" type="cylinder" size="0.09 0.01" pos="0 0 0.01" material="base"/>
      <!-- joint 1: base yaw about the world vertical; the 0.25 m column up to the shoulder -->
      <body name="link1" pos="0 0 0.02">
        <joint name="joint1" class="size_large" axis="0 0 1" range="-3.0 3.0"/>
        <geom name="link1_column" fromto="0 0 0.05 0 0 0.18" size="0.045" mass="3.0"/>
        <!-- joint 2: shoulder pitch, axis world -y (positive raises the arm); q = 0 is the arm horizontal along +x -->
        <body name="link2" pos="0 0 0.23">
          <joint name="joint2" class="size_large" axis="0 -1 0" range="-0.5 2.6"/>
          <geom name="link2_upper_arm" fromto="0.05 0 0 0.25 0 0" size="0.04" mass="2.5"/>
          <!-- joint 3: elbow pitch, parallel to joint 2, 0.30 m along the upper arm -->
          <body name="link3" pos="0.30 0 0">
            <joint name="joint3" class="size_medium" axis="0 -1 0" range="-2.6 2.6"/>
            <geom name="link3_forearm" fromto="0.05 0 0 0.15 0 0" size="0.035" mass="1.5"/>
            <!-- joints 4-6: the spherical wrist; all three axes pass through the wrist centre, 0.25 m past the elbow -->
            <body name="link4" pos="0.25 0 0">
              <joint name="joint4" class="size_small" axis="1 0 0" range="-3.0 3.0"/>
              <geom name="link4_wrist_roll" fromto="-0.08 0 0 -0.045 0 0" size="0.03" mass="0.6"/>
              <body name="link5">
                <joint name="joint5" class="size_small" axis="0 -1 0" range="-2.0 2.0"/>
                <geom name="link5_wrist_pitch" fromto="0 -0.03 0 0 0.03 0" size="0.03" mass="0.4"/>
                <body name="link6">
                  <joint name="joint6" class="size_small" axis="1 0 0" range="-3.0 3.0"/>
                  <geom name="link6_flange" fromto="0.045 0 0 0.07 0 0" size="0.025" mass="0.2"/>
                  <site name="attachment_site" pos="0.08 0 0" size="0.008" rgba="1 0.2 0.2 1" group="2"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the wrist bodies share the wrist centre: the roll housing and the pitch hub touch by design -->
    <exclude body1="link4" body2="link6"/>
  </contact>

  <actuator>
    <position name="joint1" joint="joint1" class="size_large"/>
    <position name="joint2" joint="joint2" class="size_large"/>
    <position name="joint3" joint="joint3" class="size_medium"/>
    <position name="joint4" joint="joint4" class="size_small"/>
    <position name="joint5" joint="joint5" class="size_small"/>
    <position name="joint6" joint="joint6" class="size_small"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.8 -1.6 0 0.8 0" ctrl="0 0.8 -1.6 0 0.8 0"/>
  </keyframe>
</mujoco>
