<!--
  redundant_arm_7dof: a 7-DOF redundant test arm written for robotctl's tests, laid out as a published
  torque-controlled arm comes: `general` actuators with an affine bias (position servos written out, as in
  MuJoCo Menagerie's Franka and iiwa models), the implicit integrator, dry friction and armature on every
  joint, a hand fixed to the flange, a `home` keyframe and no site at all: its end effector is a body.
  Every number and why: README.md in this folder.
-->
<mujoco model="redundant_arm_7dof">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" integrator="implicit"/>

  <default>
    <default class="redundant_arm_7dof">
      <joint type="hinge"/>
      <geom type="capsule" contype="1" conaffinity="1" group="2" material="link"/>
      <general biastype="affine" forcelimited="true"/>
      <default class="size_large">
        <joint damping="1.0" armature="0.1" frictionloss="1.0"/>
        <general gainprm="2000" biasprm="0 -2000 -200" forcerange="-87 87"/>
      </default>
      <default class="size_small">
        <joint damping="0.5" armature="0.05" frictionloss="0.5"/>
        <general gainprm="500" biasprm="0 -500 -50" forcerange="-12 12"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.9 0.9 0.9 1"/>
    <material name="base" rgba="0.2 0.2 0.22 1"/>
    <material name="hand" rgba="0.3 0.3 0.32 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="redundant_arm_7dof">
      <geom name="base_plate" type="cylinder" size="0.1 0.01" pos="0 0 0.01" material="base"/>
      <!-- joint 1: base yaw; the column up to the shoulder at 0.33 m -->
      <body name="link1" pos="0 0 0.02">
        <joint name="joint1" class="size_large" axis="0 0 1" range="-2.9 2.9"/>
        <geom name="link1_column" fromto="0 0 0.07 0 0 0.24" size="0.06" mass="3.0"/>
        <!-- joint 2: shoulder pitch about y (positive leans the arm towards +x) -->
        <body name="link2" pos="0 0 0.31">
          <joint name="joint2" class="size_large" axis="0 1 0" range="-1.76 1.76"/>
          <geom name="link2_shoulder" fromto="0 -0.05 0 0 0.05 0" size="0.055" mass="2.0"/>
          <!-- joint 3: upper-arm roll about its own axis (the arm's redundancy) -->
          <body name="link3">
            <joint name="joint3" class="size_large" axis="0 0 1" range="-2.9 2.9"/>
            <geom name="link3_upper_arm" fromto="0 0 0.08 0 0 0.22" size="0.05" mass="2.5"/>
            <!-- joint 4: elbow pitch, 0.30 m up the upper arm; it bends one way only -->
            <body name="link4" pos="0 0 0.30">
              <joint name="joint4" class="size_large" axis="0 1 0" range="-0.1 3.0"/>
              <geom name="link4_elbow" fromto="0 -0.045 0 0 0.045 0" size="0.05" mass="1.5"/>
              <!-- joint 5: forearm roll -->
              <body name="link5">
                <joint name="joint5" class="size_small" axis="0 0 1" range="-2.9 2.9"/>
                <geom name="link5_forearm" fromto="0 0 0.08 0 0 0.22" size="0.04" mass="1.5"/>
                <!-- joint 6: wrist pitch, 0.30 m up the forearm -->
                <body name="link6" pos="0 0 0.30">
                  <joint name="joint6" class="size_small" axis="0 1 0" range="-1.0 3.0"/>
                  <geom name="link6_wrist" fromto="0 -0.04 0 0 0.04 0" size="0.04" mass="0.8"/>
                  <!-- joint 7: flange roll -->
                  <body name="link7">
                    <joint name="joint7" class="size_small" axis="0 0 1" range="-2.9 2.9"/>
                    <geom name="link7_flange" fromto="0 0 0.05 0 0 0.09" size="0.035" mass="0.4"/>
                    <!-- the hand, fixed to the flange face 0.107 m past the wrist centre: no joint, no site -->
                    <body name="hand" pos="0 0 0.107">
                      <geom name="hand_palm" type="box" size="0.02 0.08 0.025" pos="0 0 0.025" mass="0.6" material="hand"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="joint1" joint="joint1" class="size_large" ctrlrange="-2.9 2.9"/>
    <general name="joint2" joint="joint2" class="size_large" ctrlrange="-1.76 1.76"/>
    <general name="joint3" joint="joint3" class="size_large" ctrlrange="-2.9 2.9"/>
    <general name="joint4" joint="joint4" class="size_large" ctrlrange="-0.1 3.0"/>
    <general name="joint5" joint="joint5" class="size_small" ctrlrange="-2.9 2.9"/>
    <general name="joint6" joint="joint6" class="size_small" ctrlrange="-1.0 3.0"/>
    <general name="joint7" joint="joint7" class="size_small" ctrlrange="-2.9 2.9"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.6 0 1.6 0 0.9 0" ctrl="0 0.6 0 1.6 0 0.9 0"/>
  </keyframe>
</mujoco>
