<!--
  reyes_3dof: the 3-DOF direct-drive arm of Reyes-Cortes & Al-Hadithi (2020), Automatika 61(4):574-586.
  q = 0 hangs straight down; base yaw about the vertical, shoulder and elbow about horizontal (parallel) axes.
  Every number and its source: README.md beside this file (masses, lengths and inertias are INFERRED from the
  paper's gravity vector; friction and armature are ASSUMED).
-->
<mujoco model="reyes_3dof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast"/>

  <custom>
    <!-- Table 1 of the paper: incremental encoder pulses per revolution, in joint order base, shoulder, elbow. -->
    <numeric name="encoder_counts" data="1638400 1015808 2621440"/>
  </custom>

  <default>
    <default class="reyes_3dof">
      <joint type="hinge" armature="0.01"/>
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <site group="4"/>
      <!-- one class per Parker Compumotor direct-drive servo (Table 1): torque limit in Nm, gear 1 (direct drive) -->
      <default class="DR1060B60">
        <joint damping="1.0" frictionloss="0.3"/>
        <motor ctrlrange="-60 60" gear="1"/>
      </default>
      <default class="DR1100D100">
        <joint damping="1.0" frictionloss="0.5"/>
        <motor ctrlrange="-100 100" gear="1"/>
      </default>
      <default class="DM1004C">
        <joint damping="0.1" frictionloss="0.04" armature="0.001"/>
        <motor ctrlrange="-4 4" gear="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pedestal" childclass="reyes_3dof">
      <geom name="pedestal" type="cylinder" size="0.08 0.6" pos="0 0 0.6" rgba="0.3 0.3 0.35 1"/>
      <body name="link1" pos="0 0 1.2">
        <joint name="base" class="DR1060B60" axis="0 0 1"/>
        <!-- rotating housing carrying the shoulder motor; its centre of mass is on the yaw axis (g1 = 0) -->
        <inertial pos="0 0 0" mass="8.0" diaginertia="0.06 0.06 0.04"/>
        <geom name="shoulder_motor" type="cylinder" size="0.1 0.06" pos="0 0 0" euler="1.5708 0 0"
              rgba="0.15 0.15 0.15 1"/>
        <body name="link2" pos="0 0 0">
          <joint name="shoulder" class="DR1100D100" axis="0 1 0"/>
          <!-- m2 = 2.50 kg, centre of mass a2 = 0.3250561 m along the link, b2 = -0.0082569 m across it (pos x = -b2) -->
          <inertial pos="0.0082569 0 -0.3250561" mass="2.5" diaginertia="0.06928 0.06928 0.002"/>
          <geom name="upper_arm" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.025" rgba="0.75 0.77 0.8 1"/>
          <geom name="elbow_motor" type="cylinder" size="0.05 0.04" pos="0 0 -0.5" euler="1.5708 0 0"
                rgba="0.15 0.15 0.15 1"/>
          <body name="link3" pos="0 0 -0.5">
            <joint name="elbow" class="DM1004C" axis="0 1 0"/>
            <!-- m3 = 0.60 kg, a3 = 0.1858308 m along the link, b3 = 0.0113320 m across it (pos x = -b3) -->
            <inertial pos="-0.0113320 0 -0.1858308" mass="0.6" diaginertia="0.01645 0.01645 0.0003"/>
            <geom name="forearm" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.018" rgba="0.75 0.77 0.8 1"/>
            <site name="end_effector" pos="0 0 -0.5" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="base" class="DR1060B60" joint="base"/>
    <motor name="shoulder" class="DR1100D100" joint="shoulder"/>
    <motor name="elbow" class="DM1004C" joint="elbow"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
