rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    lfd: '{"demo_id": "demo_000", "notes": "", "outcome": {"max_lift": 0.1491016374448848,
      "message": "lifted 14.9 cm, placed 0.1 cm from the goal (yaw -23 deg)", "place_error":
      0.0012190274241527148, "success": true}, "parameters": {"goal_pose": [0.27,
      -0.175, 1.1, 0.9800665778412416, 0.0, 0.0, -0.19866933079506122], "object_pose":
      [0.31, -0.32, 1.1, 0.9689124217106447, 0.0, 0.0, -0.24740395925452294]}, "recording":
      {"counts": {"/clock": 1189, "/joint_states": 1189, "/lfd/demo_outcome": 1, "/lfd/demo_phase":
      8, "/lfd/goal/pose": 1188, "/lfd/imu": 1189, "/lfd/left_hand/gripper": 1188,
      "/lfd/left_hand/pose": 1188, "/lfd/left_hand/twist": 1188, "/lfd/object/pose":
      1188, "/lfd/right_hand/gripper": 1188, "/lfd/right_hand/pose": 1188, "/lfd/right_hand/twist":
      1188, "/lfd/wrench/left_hand": 1189, "/lfd/wrench/right_hand": 1189}, "dropped":
      0, "error": "", "skipped_topics": []}, "robot": "default", "task": "stick_grasp",
      "topics": ["/clock", "/joint_states", "/lfd/demo_outcome", "/lfd/demo_phase",
      "/lfd/goal/pose", "/lfd/imu", "/lfd/left_hand/gripper", "/lfd/left_hand/pose",
      "/lfd/left_hand/twist", "/lfd/object/pose", "/lfd/right_hand/gripper", "/lfd/right_hand/pose",
      "/lfd/right_hand/twist", "/lfd/wrench/left_hand", "/lfd/wrench/right_hand"]}'
  duration:
    nanoseconds: 11860000000
  files:
  - duration:
      nanoseconds: 11860000000
    message_count: 15458
    path: stick_grasp_demo_000_20261214-201119.mcap
    starting_time:
      nanoseconds_since_epoch: 2670000000
  message_count: 15458
  relative_file_paths:
  - stick_grasp_demo_000_20261214-201119.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 2670000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1189
    topic_metadata:
      name: /clock
      offered_qos_profiles: []
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 1189
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 1188
    topic_metadata:
      name: /lfd/goal/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1189
    topic_metadata:
      name: /lfd/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 1188
    topic_metadata:
      name: /lfd/left_hand/gripper
      offered_qos_profiles: []
      serialization_format: cdr
      type: lfd_msgs/msg/GripperState
      type_description_hash: 
        RIHS01_6beba3fa9bb4137a1ea80a76fe6d7637d58c9f0a1be32bb17038d6c2979b28d1
  - message_count: 1188
    topic_metadata:
      name: /lfd/left_hand/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1188
    topic_metadata:
      name: /lfd/left_hand/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  - message_count: 1188
    topic_metadata:
      name: /lfd/object/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1188
    topic_metadata:
      name: /lfd/right_hand/gripper
      offered_qos_profiles: []
      serialization_format: cdr
      type: lfd_msgs/msg/GripperState
      type_description_hash: 
        RIHS01_6beba3fa9bb4137a1ea80a76fe6d7637d58c9f0a1be32bb17038d6c2979b28d1
  - message_count: 1188
    topic_metadata:
      name: /lfd/right_hand/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1188
    topic_metadata:
      name: /lfd/right_hand/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  - message_count: 1189
    topic_metadata:
      name: /lfd/wrench/left_hand
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 1189
    topic_metadata:
      name: /lfd/wrench/right_hand
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 8
    topic_metadata:
      name: /lfd/demo_phase
      offered_qos_profiles: []
      serialization_format: cdr
      type: lfd_msgs/msg/DemoPhase
      type_description_hash: 
        RIHS01_f8137e7b2baccefce196b9ba9596461ca65f8e5afe916ee1c6ad44044809e59e
  - message_count: 1
    topic_metadata:
      name: /lfd/demo_outcome
      offered_qos_profiles: []
      serialization_format: cdr
      type: lfd_msgs/msg/DemoOutcome
      type_description_hash: 
        RIHS01_921e3f55f1e45173935cc640f8cf9f0cebc9f37fcc306c13b4a7c44f8ae0c038
  version: 9
