# The whole lfd_ros graph (as graph.launch.yaml) with a teleoperation device node: a gamepad on
# /joy (the ROS joy driver; mapping: config/teleop_gamepad.yaml, deadman LB) or a SpaceMouse on
# /spacenav/twist drives the right hand; the record button (Start) calls the recorder.
#   lfd launch launch/teleop.launch.yaml [--set teleop_device.mapping=config/teleop_spacenav_joy.yaml]
#   ros2 launch lfd_ros teleop.launch.yaml
launch:
  - arg: {name: robot, default: default}
  - arg: {name: bag_root, default: bags}
  - arg: {name: library, default: out/library.sqlite}
  - node:
      pkg: lfd_ros
      exec: lfd_monitor
      name: lfd_monitor
      respawn: 'true'
      param:
        - {name: expected_nodes, value: [sim_bridge, recorder, segmenter, feature_scorer,
                                         skill_server]}
  - node:
      pkg: lfd_ros
      exec: sim_bridge
      name: sim_bridge
      respawn: 'true'
      param:
        - {name: robot, value: $(var robot)}
        - {name: real_time_factor, value: 1.0}
        - {name: ready, value: true}
  - node:
      pkg: lfd_ros
      exec: recorder
      name: recorder
      respawn: 'true'
      param:
        - {name: bag_root, value: $(var bag_root)}
        - {name: robot, value: $(var robot)}
        - {name: use_sim_time, value: true}
  - node:
      pkg: lfd_ros
      exec: segmenter
      name: segmenter
      respawn: 'true'
      param:
        - {name: bag_roots, value: ['$(var bag_root)']}
        - {name: use_sim_time, value: true}
  - node:
      pkg: lfd_ros
      exec: feature_scorer
      name: feature_scorer
      respawn: 'true'
      param:
        - {name: bag_roots, value: ['$(var bag_root)']}
  - node:
      pkg: lfd_ros
      exec: skill_server
      name: skill_server
      respawn: 'true'
      param:
        - {name: robot, value: $(var robot)}
        - {name: library, value: $(var library)}
        - {name: bag_roots, value: ['$(var bag_root)']}
        - {name: use_sim_time, value: true}
  - node:
      pkg: lfd_ros
      exec: lfd_teleop_device
      name: teleop_device
      respawn: 'true'
      param:
        - {name: hand, value: right}
        - {name: robot, value: $(var robot)}
        - {name: joy_topic, value: /joy}
        - {name: twist_topic, value: /spacenav/twist}
        - {name: task, value: teleop}
