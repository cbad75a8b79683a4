<?xml version="1.0"?>
<!-- lfd_ros default humanoid: an upper body (fixed pelvis, torso, head, two 7-DoF arms with JVRC1's
     arm and wrist joint names, axes, ranges and link lengths; one-actuator two-finger grippers),
     built from primitive geoms with plausible masses (inertias from the geoms). Torque motors;
     hand force/torque sensors at rh_force / lh_force; an IMU at the pelvis. -->
<mujoco model="lfd_default_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <joint damping="0.5" limited="true"/>
    <!-- robot geoms: contype 2 / conaffinity 1, so the robot touches the scene but not itself -->
    <geom contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001" rgba="0.75 0.75 0.8 1"/>
    <motor ctrllimited="true" ctrlrange="-200 200"/>
    <default class="finger">
      <geom type="box" condim="4" friction="1.2 0.02 0.001" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.2 0.2 0.25 1"/>
    </default>
  </default>

  <worldbody>
    <body name="PELVIS_S" pos="0 0 0.85">
      <site name="imu" size="0.01"/>
      <geom name="pelvis" type="box" size="0.09 0.13 0.06" mass="8.0"/>
      <body name="TORSO_S" pos="0 0 0.192">
        <geom name="torso" type="box" pos="0 0 0.17" size="0.09 0.15 0.2" mass="12.0"/>
        <body name="NECK_Y_S" pos="-0.003 0 0.453">
          <joint name="NECK_Y" axis="0 0 1" range="-1.22173 1.22173" armature="0.0567"/>
          <geom name="neck" type="capsule" fromto="0 0 -0.08 0 0 0" size="0.03" mass="0.5"/>
          <body name="NECK_P_S">
            <joint name="NECK_P" axis="0 1 0" range="-0.872665 1.0472" armature="0.0596"/>
            <geom name="head" type="sphere" pos="0.01 0 0.11" size="0.1" mass="2.0"/>
          </body>
        </body>

      <!-- right arm: JVRC1 joint names, axes, ranges and link lengths -->
      <body name="R_SHOULDER_P_S" pos="0 -0.24 0.33">
        <joint name="R_SHOULDER_P" axis="0 1 0" range="-3.14159 1.0472" armature="0.121"/>
        <geom name="R_shoulder" type="sphere" size="0.05" mass="1.0" rgba="0.3 0.3 0.35 1"/>
        <body name="R_SHOULDER_R_S">
          <joint name="R_SHOULDER_R" axis="1 0 0" range="-1.74533 0.174533" armature="0.121"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="R_SHOULDER_Y_S">
            <joint name="R_SHOULDER_Y" axis="0 0 1" range="-1.5708 1.5708" armature="0.1231"/>
            <geom name="R_upper_arm" type="capsule" fromto="0 0 -0.04 0 0 -0.265" size="0.04" mass="2.0"/>
            <body name="R_ELBOW_P_S" pos="0.004 0 -0.305">
              <joint name="R_ELBOW_P" axis="0 1 0" range="-2.53073 0" armature="0.1054"/>
              <geom name="R_elbow" type="sphere" size="0.04" mass="0.3" rgba="0.3 0.3 0.35 1"/>
              <geom name="R_forearm" type="capsule" fromto="0 0 -0.04 0 0 -0.19" size="0.033" mass="1.0"/>
              <body name="R_ELBOW_Y_S" pos="-0.004 0 -0.239">
                <joint name="R_ELBOW_Y" axis="0 0 1" range="-1.91986 1.91986" armature="0.124"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
                <body name="R_WRIST_R_S">
                  <joint name="R_WRIST_R" axis="1 0 0" range="-1.91986 1.91986" armature="0.0876"/>
                  <geom name="R_wrist" type="sphere" size="0.03" mass="0.2" rgba="0.3 0.3 0.35 1"/>
                  <body name="R_WRIST_Y_S">
                    <joint name="R_WRIST_Y" axis="0 0 1" range="-2.61799 2.61799" armature="0.124"/>
                    <site name="rh_force" size="0.01"/>
                    <geom name="R_palm" type="box" pos="0 0 -0.045" size="0.03 0.055 0.025" mass="0.4" rgba="0.6 0.6 0.65 1"/>
                    <site name="rh_grasp" pos="0 0 -0.11" size="0.008" rgba="1 0 0 0.5" group="3"/>
                    <!-- two fingers closing along the hand's y axis; the second follows the first (equality) -->
                    <body name="R_FINGER_A_S" pos="0 0.05 0">
                      <joint name="R_GRIPPER" type="slide" axis="0 -1 0" range="0 0.044" armature="0.05" damping="2"/>
                      <geom name="R_finger_a" class="finger" pos="0 0 -0.105" size="0.02 0.006 0.035" mass="0.05"/>
                    </body>
                    <body name="R_FINGER_B_S" pos="0 -0.05 0">
                      <joint name="R_GRIPPER_MIMIC" type="slide" axis="0 1 0" range="0 0.044" armature="0.05" damping="2"/>
                      <geom name="R_finger_b" class="finger" pos="0 0 -0.105" size="0.02 0.006 0.035" mass="0.05"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- left arm: JVRC1 joint names, axes, ranges and link lengths -->
      <body name="L_SHOULDER_P_S" pos="0 0.24 0.33">
        <joint name="L_SHOULDER_P" axis="0 1 0" range="-3.14159 1.0472" armature="0.121"/>
        <geom name="L_shoulder" type="sphere" size="0.05" mass="1.0" rgba="0.3 0.3 0.35 1"/>
        <body name="L_SHOULDER_R_S">
          <joint name="L_SHOULDER_R" axis="1 0 0" range="-0.174533 1.74533" armature="0.121"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="L_SHOULDER_Y_S">
            <joint name="L_SHOULDER_Y" axis="0 0 1" range="-1.5708 1.5708" armature="0.1231"/>
            <geom name="L_upper_arm" type="capsule" fromto="0 0 -0.04 0 0 -0.265" size="0.04" mass="2.0"/>
            <body name="L_ELBOW_P_S" pos="0.004 0 -0.305">
              <joint name="L_ELBOW_P" axis="0 1 0" range="-2.53073 0" armature="0.1054"/>
              <geom name="L_elbow" type="sphere" size="0.04" mass="0.3" rgba="0.3 0.3 0.35 1"/>
              <geom name="L_forearm" type="capsule" fromto="0 0 -0.04 0 0 -0.19" size="0.033" mass="1.0"/>
              <body name="L_ELBOW_Y_S" pos="-0.004 0 -0.239">
                <joint name="L_ELBOW_Y" axis="0 0 1" range="-1.91986 1.91986" armature="0.124"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
                <body name="L_WRIST_R_S">
                  <joint name="L_WRIST_R" axis="1 0 0" range="-1.91986 1.91986" armature="0.0876"/>
                  <geom name="L_wrist" type="sphere" size="0.03" mass="0.2" rgba="0.3 0.3 0.35 1"/>
                  <body name="L_WRIST_Y_S">
                    <joint name="L_WRIST_Y" axis="0 0 1" range="-2.61799 2.61799" armature="0.124"/>
                    <site name="lh_force" size="0.01"/>
                    <geom name="L_palm" type="box" pos="0 0 -0.045" size="0.03 0.055 0.025" mass="0.4" rgba="0.6 0.6 0.65 1"/>
                    <site name="lh_grasp" pos="0 0 -0.11" size="0.008" rgba="1 0 0 0.5" group="3"/>
                    <!-- two fingers closing along the hand's y axis; the second follows the first (equality) -->
                    <body name="L_FINGER_A_S" pos="0 0.05 0">
                      <joint name="L_GRIPPER" type="slide" axis="0 -1 0" range="0 0.044" armature="0.05" damping="2"/>
                      <geom name="L_finger_a" class="finger" pos="0 0 -0.105" size="0.02 0.006 0.035" mass="0.05"/>
                    </body>
                    <body name="L_FINGER_B_S" pos="0 -0.05 0">
                      <joint name="L_GRIPPER_MIMIC" type="slide" axis="0 1 0" range="0 0.044" armature="0.05" damping="2"/>
                      <geom name="L_finger_b" class="finger" pos="0 0 -0.105" size="0.02 0.006 0.035" mass="0.05"/>
                    </body>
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

  <equality>
    <joint joint1="R_GRIPPER_MIMIC" joint2="R_GRIPPER" polycoef="0 1 0 0 0" solref="0.004 1"/>
    <joint joint1="L_GRIPPER_MIMIC" joint2="L_GRIPPER" polycoef="0 1 0 0 0" solref="0.004 1"/>
  </equality>

  <actuator>
    <motor name="NECK_Y_motor" joint="NECK_Y"/>
    <motor name="NECK_P_motor" joint="NECK_P"/>
    <motor name="R_SHOULDER_P_motor" joint="R_SHOULDER_P"/>
    <motor name="R_SHOULDER_R_motor" joint="R_SHOULDER_R"/>
    <motor name="R_SHOULDER_Y_motor" joint="R_SHOULDER_Y"/>
    <motor name="R_ELBOW_P_motor" joint="R_ELBOW_P"/>
    <motor name="R_ELBOW_Y_motor" joint="R_ELBOW_Y"/>
    <motor name="R_WRIST_R_motor" joint="R_WRIST_R"/>
    <motor name="R_WRIST_Y_motor" joint="R_WRIST_Y"/>
    <motor name="L_SHOULDER_P_motor" joint="L_SHOULDER_P"/>
    <motor name="L_SHOULDER_R_motor" joint="L_SHOULDER_R"/>
    <motor name="L_SHOULDER_Y_motor" joint="L_SHOULDER_Y"/>
    <motor name="L_ELBOW_P_motor" joint="L_ELBOW_P"/>
    <motor name="L_ELBOW_Y_motor" joint="L_ELBOW_Y"/>
    <motor name="L_WRIST_R_motor" joint="L_WRIST_R"/>
    <motor name="L_WRIST_Y_motor" joint="L_WRIST_Y"/>
    <motor name="R_GRIPPER_motor" joint="R_GRIPPER" ctrlrange="-25 25"/>
    <motor name="L_GRIPPER_motor" joint="L_GRIPPER" ctrlrange="-25 25"/>
  </actuator>

  <sensor>
    <force name="RightHandForceSensor_fsensor" site="rh_force"/>
    <torque name="RightHandForceSensor_tsensor" site="rh_force"/>
    <force name="LeftHandForceSensor_fsensor" site="lh_force"/>
    <torque name="LeftHandForceSensor_tsensor" site="lh_force"/>
    <gyro name="Accelerometer_gyro" site="imu"/>
    <accelerometer name="Accelerometer_accelerometer" site="imu"/>
  </sensor>
</mujoco>
