"""Topic and service names of the lfd_ros graph (ROS-free constants, shared by nodes and core).

Per-hand and per-sensor names are built with the helpers below from names that come from the
robot config (``lfd_ros/sim/robots/*.yaml``): hands are ``right`` and ``left``; wrench sensors are
named by the config (``right_hand``, ``left_hand``, ``right_foot``, ``left_foot`` on JVRC1).

| topic | type | publisher |
|---|---|---|
| ``/clock`` | rosgraph_msgs/Clock | sim_bridge |
| ``/joint_states`` | sensor_msgs/JointState (every joint: position, velocity, effort) | sim_bridge |
| ``/lfd/wrench/<sensor>`` | geometry_msgs/WrenchStamped | sim_bridge |
| ``/lfd/imu`` | sensor_msgs/Imu | sim_bridge |
| ``/lfd/<hand>_hand/pose`` | geometry_msgs/PoseStamped (world frame) | sim_bridge |
| ``/lfd/<hand>_hand/twist`` | geometry_msgs/TwistStamped (world frame) | sim_bridge |
| ``/lfd/<hand>_hand/gripper`` | lfd_msgs/GripperState | sim_bridge |
| ``/lfd/object/pose`` | geometry_msgs/PoseStamped (the stick) | sim_bridge |
| ``/lfd/goal/pose`` | geometry_msgs/PoseStamped (the place target) | sim_bridge |
| ``/lfd/teleop/<hand>_hand/target`` | geometry_msgs/PoseStamped | teleop device / demonstrator |
| ``/lfd/teleop/<hand>_hand/gripper`` | std_msgs/Float64 (0 open .. 1 closed) | teleop device / demonstrator |
| ``/lfd/joint_trajectory`` | trajectory_msgs/JointTrajectory | skill_server (sub: sim_bridge) |
| ``/lfd/demo_phase`` | lfd_msgs/DemoPhase | teleop_demonstrator |
| ``/lfd/demo_outcome`` | lfd_msgs/DemoOutcome | teleop_demonstrator |
| ``/lfd/recorder/status`` | lfd_msgs/RecorderStatus | recorder |
| ``/lfd/feature_selection`` | lfd_msgs/FeatureSelection (transient local) | feature_scorer |
| ``/lfd/changepoints`` | lfd_msgs/ChangepointEvent | segmenter |
| ``/lfd/segments`` | lfd_msgs/Segment | segmenter |
| ``/lfd/graph_status`` | lfd_msgs/GraphStatus | lfd_monitor |
| ``/diagnostics`` | diagnostic_msgs/DiagnosticArray (nodes, sensor rates, recorder) | lfd_monitor |
| ``/lfd/heartbeat/<node>`` | std_msgs/Empty, never published: DDS liveliness of each node | every node |
"""

from __future__ import annotations

CLOCK = '/clock'
JOINT_STATES = '/joint_states'
IMU = '/lfd/imu'
OBJECT_POSE = '/lfd/object/pose'
GOAL_POSE = '/lfd/goal/pose'
JOINT_TRAJECTORY = '/lfd/joint_trajectory'
DEMO_PHASE = '/lfd/demo_phase'
DEMO_OUTCOME = '/lfd/demo_outcome'
RECORDER_STATUS = '/lfd/recorder/status'
FEATURE_SELECTION = '/lfd/feature_selection'
CHANGEPOINTS = '/lfd/changepoints'
SEGMENTS = '/lfd/segments'
GRAPH_STATUS = '/lfd/graph_status'
DIAGNOSTICS = '/diagnostics'

# services and actions
HEALTH = '/lfd/health'
REPORT_STATUS = '/lfd/report_status'
SIM_RESET = '/lfd/sim/reset'
SIM_PAUSE = '/lfd/sim/pause'
RECORDER_START = '/lfd/recorder/start'
RECORDER_STOP = '/lfd/recorder/stop'
SCORE_FEATURES = '/lfd/score_features'
SEGMENT_BAG = '/lfd/segment_bag'
SEGMENTER_RESET = '/lfd/segmenter/reset'
LEARN_TASK = '/lfd/learn_task'
LIST_SKILLS = '/lfd/list_skills'
PLAN_SKILL = '/lfd/plan_skill'
RECOGNIZE_TASK = '/lfd/recognize_task'
EXECUTE_TASK = '/lfd/execute_task'
#: emergency stop (std_msgs/Bool, reliable, transient local): true halts every execution
ESTOP = '/lfd/estop'

HANDS = ('right', 'left')


#: suffix of a state topic's throttled copy (the default output name of topic_tools' ``throttle``)
THROTTLE_SUFFIX = '_throttle'


def throttled(topic: str) -> str:
    """The throttled copy of a state topic, e.g. ``/joint_states_throttle``: the same messages
    at a lower rate, for consumers that need no more (``sim_bridge``'s ``throttle_rate``;
    ``ros2 run topic_tools throttle messages TOPIC RATE`` on a real robot)."""
    return topic + THROTTLE_SUFFIX


def wrench(sensor: str) -> str:
    """Topic of one force/torque sensor, e.g. ``wrench('right_hand')``."""
    return f'/lfd/wrench/{sensor}'


def hand_pose(hand: str) -> str:
    return f'/lfd/{hand}_hand/pose'


def hand_twist(hand: str) -> str:
    return f'/lfd/{hand}_hand/twist'


def gripper_state(hand: str) -> str:
    return f'/lfd/{hand}_hand/gripper'


def teleop_target(hand: str) -> str:
    return f'/lfd/teleop/{hand}_hand/target'


def teleop_gripper(hand: str) -> str:
    return f'/lfd/teleop/{hand}_hand/gripper'


def heartbeat(node: str) -> str:
    """Liveliness topic of one node (nothing is published on it; see nodes/heartbeat.py)."""
    return f'/lfd/heartbeat/{node}'
