# The whole lfd_ros graph on the simulated default humanoid, without the scripted teleoperator,
# in the ROS 2 YAML launch format:
#   lfd launch launch/graph.launch.yaml [robot:=jvrc1]        (this project's launcher)
#   ros2 launch lfd_ros graph.launch.yaml [robot:=jvrc1]      (a native Jazzy install)
# Drive it with a teleoperation device (/lfd/teleop/*), record with /lfd/recorder/start|stop.
# A node that dies is restarted (respawn); the monitor shows it on /lfd/health and /diagnostics.
# For a real robot, remove sim_bridge and remap the driver's topics (see the README).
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
