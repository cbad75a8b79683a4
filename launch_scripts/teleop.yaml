# The whole lfd_ros graph (as graph.yaml) with a teleoperation device node: a gamepad on /joy
# (the ROS joy driver; mapping: config/teleop_gamepad.yaml, deadman LB) or a SpaceMouse
# on /spacenav/twist drives the right hand; the record button (Start) calls the recorder.
#   lfd launch launch_scripts/teleop.yaml [--set teleop_device.mapping=config/teleop_spacenav_joy.yaml]
name: teleop
nodes:
  - name: lfd_monitor
    module: lfd_ros.nodes.monitor
    parameters:
      expected_nodes: [sim_bridge, recorder, segmenter, feature_scorer, skill_server]
  - name: sim_bridge
    module: lfd_ros.nodes.sim_bridge
    parameters: {robot: default, real_time_factor: 1.0, ready: true}
  - name: recorder
    module: lfd_ros.nodes.recorder
    parameters: {bag_root: bags, robot: default, use_sim_time: true}
  - name: segmenter
    module: lfd_ros.nodes.segmenter
    parameters: {bag_roots: [bags], use_sim_time: true}
  - name: feature_scorer
    module: lfd_ros.nodes.feature_scorer
    parameters: {bag_roots: [bags]}
  - name: skill_server
    module: lfd_ros.nodes.skill_server
    parameters: {robot: default, library: out/library.sqlite, bag_roots: [bags],
                 use_sim_time: true}
  - name: teleop_device
    module: lfd_ros.nodes.teleop_device
    parameters: {hand: right, robot: default, joy_topic: /joy, twist_topic: /spacenav/twist,
                 task: teleop}
