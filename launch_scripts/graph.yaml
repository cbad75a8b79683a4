# The whole lfd_ros graph on the simulated default humanoid, without the scripted teleoperator:
#   lfd launch launch_scripts/graph.yaml [--set sim_bridge.robot=jvrc1 --set sim_bridge.jvrc1_dir=...]
# Drive it with a teleoperation device (/lfd/teleop/*), record with /lfd/recorder/start|stop.
# For a real robot, remove sim_bridge and remap the driver's topics (see the README).
name: graph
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
