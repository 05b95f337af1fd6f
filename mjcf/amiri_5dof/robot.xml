<!--
  amiri_5dof: the 5-DOF arm of Soleimani Amiri & Ramli, Sensors 2021, 21, 3171.
  Every number and where it comes from: README.md in this folder.
  Body frames follow the paper's modified D-H table (Table 2): every joint turns about the local z axis of its body
  and every link points along the local x axis of its body (link 5, the wrist roll, along its local z).
-->
<mujoco model="amiri_5dof">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" integrator="implicitfast"/>

  <default>
    <default class="amiri_5dof">
      <joint type="hinge" axis="0 0 1" limited="true" solreflimit="0.005 1"/>
      <!-- every geom collides (README step 10): self-collision and the floor; MuJoCo skips parent-child pairs -->
      <geom type="capsule" contype="1" conaffinity="1" group="2" density="0" material="link"/>
      <motor gear="1" ctrllimited="true"/>
      <!-- torque limits (Nm), not published: README step 8 -->
      <default class="motor_large">
        <motor ctrlrange="-15 15"/>
      </default>
      <default class="motor_medium">
        <motor ctrlrange="-6 6"/>
      </default>
      <default class="motor_small">
        <motor ctrlrange="-2 2"/>
      </default>
      <default class="motor_housing">
        <geom type="cylinder" material="motor"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.85 0.85 0.88 1"/>
    <material name="motor" rgba="0.15 0.15 0.18 1"/>
    <material name="base" rgba="0.3 0.3 0.35 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="amiri_5dof">
      <geom name="base_plate" type="cylinder" size="0.07 0.005" pos="0 0 0.005" material="base"/>
      <!-- link 1: the 0.30 m column, turning about the vertical (joint 1 at its bottom, on the world origin) -->
      <body name="link1">
        <inertial pos="0 0 0.15" mass="0.748" diaginertia="0.00626 0.00626 0.0013"/>
        <joint name="joint1" range="-3.02 2.89" damping="0.72"/>
        <geom name="link1_column" type="cylinder" fromto="0 0 0.01 0 0 0.27" size="0.03"/>
        <geom name="link1_motor" class="motor_housing" fromto="0 -0.035 0.30 0 0.035 0.30" size="0.03"/>
        <!-- link 2: shoulder pitch on top of the column; mD-H alpha_1 = pi/2 turns the joint axis to world -y -->
        <body name="link2" pos="0 0 0.30" quat="1 1 0 0">
          <inertial pos="0.095 0 0" mass="0.802" diaginertia="0.00036 0.0043 0.0043"/>
          <joint name="joint2" range="-0.13 2.16" damping="0.83"/>
          <geom name="link2_beam" fromto="0.03 0 0 0.16 0 0" size="0.02"/>
          <geom name="link2_motor" class="motor_housing" fromto="0.19 0 -0.03 0.19 0 0.03" size="0.025"/>
          <!-- link 3: elbow pitch, axis parallel to joint 2 (alpha_2 = 0) -->
          <body name="link3" pos="0.19 0 0">
            <inertial pos="0.07 0 0" mass="0.792" diaginertia="0.00036 0.0023 0.0023"/>
            <joint name="joint3" range="-2.22 2.05" damping="0.95"/>
            <geom name="link3_beam" fromto="0.025 0 0 0.115 0 0" size="0.018"/>
            <geom name="link3_motor" class="motor_housing" fromto="0.14 0 -0.025 0.14 0 0.025" size="0.022"/>
            <!-- link 4: wrist pitch, axis parallel to joints 2 and 3 (alpha_3 = 0) -->
            <body name="link4" pos="0.14 0 0">
              <inertial pos="0.075 0 0" mass="0.691" diaginertia="0.00031 0.0015 0.0015"/>
              <joint name="joint4" range="-2.03 1.87" damping="1.88"/>
              <geom name="link4_beam" fromto="0.022 0 0 0.13 0 0" size="0.016"/>
              <geom name="link4_motor" class="motor_housing" fromto="0.13 0 0 0.15 0 0" size="0.02"/>
              <!-- link 5: wrist roll about the axis of link 4 (local z of this body = local x of link 4) -->
              <body name="link5" pos="0.15 0 0" quat="1 0 1 0">
                <inertial pos="0 0 0.02" mass="0.2562" diaginertia="0.0000942 0.0000942 0.00012"/>
                <joint name="joint5" range="-3.14159 3.14159" damping="0.83"/>
                <geom name="link5_flange" type="cylinder" fromto="0 0 0 0 0 0.01" size="0.02"/>
                <geom name="link5_jaw_a" type="box" pos="0.01 0 0.025" size="0.003 0.01 0.015"/>
                <geom name="link5_jaw_b" type="box" pos="-0.01 0 0.025" size="0.003 0.01 0.015"/>
                <site name="end_effector" pos="0 0 0.04" size="0.006" rgba="1 0.2 0.2 1" group="2"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the column stands on the static base plate: they touch by design -->
    <exclude body1="base" body2="link1"/>
  </contact>

  <actuator>
    <motor name="joint1" joint="joint1" class="motor_large"/>
    <motor name="joint2" joint="joint2" class="motor_large"/>
    <motor name="joint3" joint="joint3" class="motor_medium"/>
    <motor name="joint4" joint="joint4" class="motor_small"/>
    <motor name="joint5" joint="joint5" class="motor_small"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0" ctrl="0 0 0 0 0"/>
  </keyframe>
</mujoco>
