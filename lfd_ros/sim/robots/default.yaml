# The default humanoid shipped with lfd_ros: an upper body with JVRC1's arm and wrist joint names.
name: default
mjcf: models/default_humanoid.xml      # relative to lfd_ros/sim/
base:
  body: PELVIS_S
  pose: [0.0, 0.0, 0.85, 1.0, 0.0, 0.0, 0.0]   # world pose [x, y, z, qw, qx, qy, qz]
  floating: false                               # true: a free joint instead of the weld
arms:
  right: [R_SHOULDER_P, R_SHOULDER_R, R_SHOULDER_Y, R_ELBOW_P, R_ELBOW_Y, R_WRIST_R, R_WRIST_Y]
  left: [L_SHOULDER_P, L_SHOULDER_R, L_SHOULDER_Y, L_ELBOW_P, L_ELBOW_Y, L_WRIST_R, L_WRIST_Y]
grippers:
  right:
    joint: R_GRIPPER
    open: 0.0            # joint position when open / closed (command 0 / 1)
    closed: 0.044
    fingers: [R_FINGER_A_S, R_FINGER_B_S]   # bodies whose contacts make the grip
    opening_bodies: [R_FINGER_A_S, R_FINGER_B_S]
    opening_offset: 0.012                   # body distance minus this = finger gap (m)
  left:
    joint: L_GRIPPER
    open: 0.0
    closed: 0.044
    fingers: [L_FINGER_A_S, L_FINGER_B_S]
    opening_bodies: [L_FINGER_A_S, L_FINGER_B_S]
    opening_offset: 0.012
ee_site: {right: rh_grasp, left: lh_grasp}
grasp_hand: right
wrench_sensors:
  right_hand: {force: RightHandForceSensor_fsensor, torque: RightHandForceSensor_tsensor, site: rh_force}
  left_hand: {force: LeftHandForceSensor_fsensor, torque: LeftHandForceSensor_tsensor, site: lh_force}
imu: {site: imu, gyro: Accelerometer_gyro, accelerometer: Accelerometer_accelerometer}
gains:                   # [kp, kd] per joint (N m / rad, N m s / rad; N / m for slides)
  default: [500.0, 24.0]
  joints:
    NECK_Y: [1000.0, 21.0]
    NECK_P: [1000.0, 21.0]
    R_SHOULDER_P: [1100.0, 70.0]
    R_SHOULDER_R: [1100.0, 70.0]
    R_SHOULDER_Y: [1100.0, 70.0]
    R_ELBOW_P: [1200.0, 80.0]
    R_ELBOW_Y: [1200.0, 80.0]
    R_WRIST_R: [500.0, 24.0]
    R_WRIST_Y: [500.0, 24.0]
    R_GRIPPER: [2000.0, 30.0]
    L_SHOULDER_P: [1100.0, 70.0]
    L_SHOULDER_R: [1100.0, 70.0]
    L_SHOULDER_Y: [1100.0, 70.0]
    L_ELBOW_P: [1200.0, 80.0]
    L_ELBOW_Y: [1200.0, 80.0]
    L_WRIST_R: [500.0, 24.0]
    L_WRIST_Y: [500.0, 24.0]
    L_GRIPPER: [2000.0, 30.0]
home:                    # initial joint positions (others 0)
  R_SHOULDER_P: 0.2
  R_SHOULDER_R: -0.25
  R_ELBOW_P: -0.6
  L_SHOULDER_P: 0.2
  L_SHOULDER_R: 0.25
  L_ELBOW_P: -0.6
scene:                   # table, stick and place target (lfd_ros.sim.scene.SceneConfig fields)
  table_height: 1.0
safety:                  # enforced on every plan before it is sent (lfd_ros.core.safety)
  workspace: {min: [-0.4, -1.0, 0.5], max: [1.0, 1.0, 1.8]}   # m, world frame: the hand stays inside
  max_hand_speed: 1.5    # m/s, the hand's Cartesian speed
  # no self_collision_margin: not checked. This toy humanoid does not collide with itself
  # (its geoms: contype 2 / conaffinity 1), and the sample task's retreat puts the right wrist
  # 0.4 mm into its torso box (lfd plan on bags/samples, measured).
