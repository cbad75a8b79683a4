# The health monitor alone:
#   lfd launch launch/monitor.launch.yaml      or      ros2 launch lfd_ros monitor.launch.yaml
launch:
  - node:
      pkg: lfd_ros
      exec: lfd_monitor
      name: lfd_monitor
      param:
        - {name: period, value: 1.0}
        - {name: expected_nodes, value: [lfd_monitor]}
