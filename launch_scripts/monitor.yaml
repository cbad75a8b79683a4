# The health monitor alone: `lfd launch launch_scripts/monitor.yaml`
name: monitor
nodes:
  - name: lfd_monitor
    module: lfd_ros.nodes.monitor
    parameters:
      period: 1.0
      expected_nodes: [lfd_monitor]
