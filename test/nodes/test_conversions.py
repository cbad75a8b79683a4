"""The message builders of lfd_ros.nodes.conversions, on the real message classes (no graph)."""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose, PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, TimeReference
from synthetic_demos import known_answer_demos

from lfd_msgs.action import ExecuteTask
from lfd_msgs.msg import (
    ChangepointEvent,
    DemoOutcome,
    DemoPhase,
    FeatureScore,
    FeatureSelection,
    RecorderStatus,
    Segment,
    SkillDescription,
    TaskDescription,
    TaskParameters,
    TrajectoryOutcome,
)

from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.selection import score_and_select
from lfd_ros.core.skills.execution import ExecutionResult, Feedback, SkillOutcome
from lfd_ros.nodes import conversions as conv

POSE = [0.3, -0.2, 0.81, 0.5, 0.5, -0.5, 0.5]
GOAL = [0.35, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]


def test_pose_stamped_round_trip() -> None:
    stamp = conv.sec_to_stamp(12.25, Time)
    msg = conv.array_to_pose_stamped(np.array(POSE), stamp, PoseStamped)
    assert isinstance(msg, PoseStamped)
    assert msg.header.frame_id == 'world'
    assert conv.stamp_to_ns(msg.header.stamp) == 12_250_000_000
    np.testing.assert_allclose(conv.pose_to_array(msg.pose), POSE)
    other = conv.array_to_pose_stamped(POSE, stamp, PoseStamped, frame_id='base_link')
    assert other.header.frame_id == 'base_link'


def test_task_parameters_hold_both_poses() -> None:
    msg = conv.task_parameters(POSE, GOAL, TaskParameters)
    np.testing.assert_allclose(conv.pose_to_array(msg.object_pose), POSE)
    np.testing.assert_allclose(conv.pose_to_array(msg.goal_pose), GOAL)


def test_demo_phase() -> None:
    stamp = conv.ns_to_stamp(3_000_000_001, Time)
    msg = conv.demo_phase('demo_007', np.int64(2), 'grasp', stamp, DemoPhase)
    assert (msg.demo_id, msg.index, msg.phase) == ('demo_007', 2, 'grasp')
    assert conv.stamp_to_ns(msg.header.stamp) == 3_000_000_001


def test_demo_outcome() -> None:
    params = conv.task_parameters(POSE, GOAL, TaskParameters)
    outcome = {'success': 1, 'message': 'placed', 'max_lift': np.float64(0.07),
               'place_error': 0.012, 'ignored': 'not a field'}
    msg = conv.demo_outcome('demo_001', outcome, params, conv.sec_to_stamp(1.5, Time),
                            DemoOutcome)
    assert msg.success is True
    assert (msg.demo_id, msg.message) == ('demo_001', 'placed')
    assert msg.max_lift == pytest.approx(0.07)
    assert msg.place_error == pytest.approx(0.012)
    np.testing.assert_allclose(conv.pose_to_array(msg.parameters.goal_pose), GOAL)
    assert conv.stamp_to_sec(msg.header.stamp) == 1.5


def test_time_reference() -> None:
    msg = conv.time_reference(5 * conv.NS + 7, 4 * conv.NS, 'engaged', TimeReference)
    assert conv.stamp_to_ns(msg.header.stamp) == 5 * conv.NS + 7
    assert conv.stamp_to_ns(msg.time_ref) == 4 * conv.NS
    assert msg.source == 'engaged'


def test_feature_selection_ranks_every_feature() -> None:
    result = score_and_select(known_answer_demos(3, seed=1))
    stamp = conv.sec_to_stamp(2.0, Time)
    msg = conv.feature_selection(result, 'stick_grasp', stamp, FeatureSelection, FeatureScore)
    s = result.scores
    assert msg.task == 'stick_grasp'
    assert msg.method == result.selection.method
    assert msg.threshold == pytest.approx(result.selection.threshold)
    assert list(msg.features) == list(result.selection.features)
    assert [m.name for m in msg.scores] == [s.feature_names[k] for k in s.ranking()]
    assert {m.name for m in msg.scores if m.selected} == set(result.selection.features)
    best = s.ranking()[0]
    assert msg.scores[0].weighted_score == pytest.approx(float(s.weighted[best]))
    assert msg.scores[0].dtw_distance == pytest.approx(float(s.distance_normalized[best]))
    assert [m.name for m in conv.feature_scores(result, FeatureScore)] == \
        [m.name for m in msg.scores]


def test_images() -> None:
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    stamp = conv.sec_to_stamp(0.5, Time)
    img = conv.rgb_image(rgb, stamp, 'head_camera', Image)
    assert (img.height, img.width, img.step, img.encoding) == (2, 3, 9, 'rgb8')
    assert img.header.frame_id == 'head_camera'
    assert bytes(img.data) == rgb.tobytes()
    jpeg = conv.jpeg_image(b'\xff\xd8\xff', stamp, 'head_camera', CompressedImage)
    assert jpeg.format == 'jpeg'
    assert bytes(jpeg.data) == b'\xff\xd8\xff'
    assert conv.stamp_to_sec(jpeg.header.stamp) == 0.5


def test_camera_info() -> None:
    k = [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
    p = [500.0, 0.0, 320.0, 0.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    info = conv.camera_info(640, 480, k, p, 'head_camera', CameraInfo)
    assert (info.width, info.height, info.distortion_model) == (640, 480, 'plumb_bob')
    np.testing.assert_allclose(info.k, k)
    np.testing.assert_allclose(info.p, p)
    np.testing.assert_allclose(info.d, np.zeros(5))
    np.testing.assert_allclose(info.r, np.eye(3).ravel())
    assert info.header.frame_id == 'head_camera'


def test_changepoint_event() -> None:
    det = Detection(index=120, detected_at=131, delay=11, probability=0.93, model='ar1',
                    run_length=11)
    msg = conv.changepoint_event(det, 2 * conv.NS + 5, 22_000_000, ('a', 'b'), ChangepointEvent,
                                 Duration)
    assert (msg.source, msg.sample_index, msg.map_run_length, msg.delay_samples) == \
        ('detector', 120, 11, 11)
    assert msg.probability == pytest.approx(0.93)
    assert (list(msg.features), msg.model) == (['a', 'b'], 'ar1')
    assert conv.stamp_to_ns(msg.header.stamp) == 2 * conv.NS + 5
    assert conv.stamp_to_ns(msg.detection_latency) == 22_000_000
    sensory = conv.changepoint_event(det, 0, -5, (), ChangepointEvent, Duration,
                                     source='sensory')
    assert sensory.source == 'sensory'
    assert conv.stamp_to_ns(sensory.detection_latency) == 0     # negative: none


def test_offline_changepoint_and_segment() -> None:
    ev = conv.offline_changepoint(150, 100.0, ['x'], ChangepointEvent)
    assert (ev.sample_index, ev.source, ev.probability, list(ev.features)) == \
        (150, 'offline', 1.0, ['x'])
    assert conv.stamp_to_sec(ev.header.stamp) == 1.5
    seg = conv.segment(np.int64(3), 9, 30, 90, 'segment_3', 'gauss', Segment)
    assert (seg.start_index, seg.end_index, seg.label, seg.model) == (3, 9, 'segment_3', 'gauss')
    assert (conv.stamp_to_ns(seg.start), conv.stamp_to_ns(seg.end)) == (30, 90)


class _Writer:
    def __init__(self, recording: bool, error: str = '') -> None:
        self.recording = recording
        self.path = '/bags/demo_001' if recording else None
        self.message_count, self.dropped, self.duration = 42, 1, 2.5
        self.error = error
        self.lost = {'/b': 2, '/a': 1}


def test_recorder_status() -> None:
    stamp = conv.sec_to_stamp(3.0, Time)
    msg = conv.recorder_status(_Writer(True), stamp, task='stick_grasp', demo_id='demo_001',
                               error='earlier', cls=RecorderStatus)
    assert (msg.recording, msg.bag_path, msg.task, msg.demo_id) == \
        (True, '/bags/demo_001', 'stick_grasp', 'demo_001')
    assert (msg.messages, msg.dropped, msg.duration, msg.error) == (42, 1, 2.5, 'earlier')
    assert (list(msg.lost_topics), list(msg.lost_counts)) == (['/a', '/b'], [1, 2])
    assert conv.stamp_to_sec(msg.header.stamp) == 3.0
    idle = conv.recorder_status(_Writer(False, 'disk full'), stamp, task='stick_grasp',
                                demo_id='demo_001', error='earlier', cls=RecorderStatus)
    assert (idle.bag_path, idle.task, idle.demo_id, idle.error) == ('', '', '', 'disk full')


def test_task_description() -> None:
    meta = {'name': 't/segment_0', 'task': 't', 'index': 0, 'space': 'cartesian',
            'dimensions': ['x', 'y'], 'frame': 'object', 'n_basis': 12, 'duration': 1.5,
            'gripper_start': 0.0, 'gripper_end': 1.0}
    task = type('Row', (), {'name': 't', 'robot': 'default', 'features': ('f1',),
                            'n_demonstrations': 4, 'learned_at': 12.25, 'skills': [meta]})
    msg = conv.task_description(task, TaskDescription, SkillDescription)
    assert (msg.name, msg.robot, list(msg.features), msg.n_demonstrations) == \
        ('t', 'default', ['f1'], 4)
    assert (msg.learned_at.sec, msg.learned_at.nanosec) == (12, 250_000_000)
    (skill,) = msg.skills
    assert (skill.name, skill.frame, list(skill.dimensions), skill.n_basis) == \
        ('t/segment_0', 'object', ['x', 'y'], 12)
    assert (skill.duration, skill.gripper_end, skill.n_demonstrations) == (1.5, 1.0, 4)


def test_pose_is_set() -> None:
    assert not conv.pose_is_set(Pose())
    zero_quaternion = Pose()
    zero_quaternion.orientation.w = 0.0
    assert not conv.pose_is_set(zero_quaternion)
    assert conv.pose_is_set(conv.array_to_pose([0.3, 0, 0, 1, 0, 0, 0], Pose))
    assert conv.pose_is_set(conv.array_to_pose([0, 0, 0, 0, 0, 0, 1], Pose))


def _outcome() -> ExecutionResult:
    skills = (SkillOutcome('t/segment_0', 0, 0.004, 0.05, 0.01, 0.1, 'closed', 'closed'),
              SkillOutcome('t/segment_1', 1, 0.03, 0.05, 0.01, 0.1, 'open', 'closed'))
    return ExecutionResult('failed', 't/segment_1 missed', skills, skills_executed=2)


def test_execution_feedback_and_result() -> None:
    fb = conv.execution_feedback(Feedback('t/segment_1', 1, 3, 0.4, 0.5), ExecuteTask.Feedback)
    assert (fb.current_skill, fb.skill_index, fb.skill_count) == ('t/segment_1', 1, 3)
    assert (fb.phase, fb.progress) == (pytest.approx(0.4), pytest.approx(0.5))
    result = conv.execution_result(_outcome(), 'the robot died: t/segment_1 missed', 0.01, 0.1,
                                   ExecuteTask.Result)
    assert (result.success, result.skills_executed) == (False, 2)
    assert result.message == 'the robot died: t/segment_1 missed'
    assert (result.outcome.success, result.outcome.message) == (False, 't/segment_1 missed')
    assert list(result.skill_names) == ['t/segment_0', 't/segment_1']
    np.testing.assert_allclose(result.end_position_errors, [0.004, 0.03])
    assert list(result.end_reached) == [True, False]
    assert (list(result.gripper_expected), list(result.gripper_measured)) == \
        (['closed', 'open'], ['closed', 'closed'])
    assert (result.position_tolerance, result.orientation_tolerance) == \
        (pytest.approx(0.01), pytest.approx(0.1))
    # the main job's record of it: the same values, plain
    record = conv.execution_record(result)
    assert (record['success'], record['skills_executed']) == (False, 2)
    assert record['message'] == result.message
    assert [s['name'] for s in record['skills']] == ['t/segment_0', 't/segment_1']
    assert record['skills'][1]['end_error_m'] == pytest.approx(0.03)
    assert record['skills'][1]['reached'] is False
    assert record['position_tolerance_m'] == pytest.approx(0.01)


def test_records_of_outcome_and_changepoint() -> None:
    params = conv.task_parameters(POSE, GOAL, TaskParameters)
    outcome = conv.demo_outcome('demo_002', {'success': False, 'message': 'dropped',
                                             'max_lift': 0.06, 'place_error': 0.2},
                                params, conv.sec_to_stamp(1.0, Time), DemoOutcome)
    record = conv.demo_outcome_record(outcome)
    assert (record['demo_id'], record['success'], record['message']) == \
        ('demo_002', False, 'dropped')
    np.testing.assert_allclose(record['object_pose'], POSE)
    np.testing.assert_allclose(record['goal_pose'], GOAL)
    assert isinstance(record['goal_pose'], list)
    det = Detection(index=7, detected_at=9, delay=2, probability=0.8, model='m', run_length=2)
    ev = conv.changepoint_event(det, 1_500_000_000, 20_000_000, ['a'], ChangepointEvent,
                                Duration, source='')
    cp = conv.changepoint_record(ev)
    assert cp == {'t': 1.5, 'index': 7, 'delay_samples': 2, 'source': 'detector',
                  'latency': 0.02, 'model': 'm'}


def test_path_to_arrays_round_trip() -> None:
    poses = np.array([POSE, GOAL])
    path = conv.poses_to_path(poses, [0.0, 0.5], 2 * conv.NS, 'world', Path, PoseStamped, Pose,
                              Time)
    t, xyz = conv.path_to_arrays(path)
    np.testing.assert_allclose(t, [2.0, 2.5])
    np.testing.assert_allclose(xyz, poses[:, :3])


def test_double_parameter() -> None:
    msg = conv.double_parameter('real_time_factor', 3, Parameter, ParameterValue,
                                ParameterType.PARAMETER_DOUBLE)
    assert msg.name == 'real_time_factor'
    assert msg.value.type == ParameterType.PARAMETER_DOUBLE
    assert msg.value.double_value == 3.0


def test_trajectory_outcome() -> None:
    msg = conv.trajectory_outcome(arrived=False, message='held', end_time=3.5,
                                  joint_names=('j1', 'j2'), position_errors=[float('nan')] * 2,
                                  goal_tolerances=(0.0, 0.01), stamp_ns=3 * conv.NS + 1,
                                  cls=TrajectoryOutcome)
    assert (msg.arrived, msg.message, msg.end_time) == (False, 'held', 3.5)
    assert list(msg.joint_names) == ['j1', 'j2']
    assert np.isnan(msg.position_errors).all()
    np.testing.assert_allclose(msg.goal_tolerances, [0.0, 0.01])
    assert conv.stamp_to_ns(msg.header.stamp) == 3 * conv.NS + 1
    assert msg.header.frame_id == 'world'


# ------------------------------------------------------------------------ the monitor's messages
# (imports local to this block, which another block may grow beside)
def _rate_report(now: int = 4_000_000_000) -> object:
    """/joint_states measured at 500 Hz in a window that ended at 1 s, reported at ``now``."""
    from lfd_ros import health
    check = health.RateCheck('/joint_states', expected=500.0, window=1.0, period=10.0)
    check.set_publishers(1, 0)
    check.open(0)
    check.feed((10, 0), 0)
    check.feed((510, 1_000_000_000), 1_000_000_000)         # 500 Hz, checked at 1 s
    return check.report(now)


def test_topic_rate_and_its_diagnostic() -> None:
    import math

    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    from lfd_msgs.msg import TopicRate

    from lfd_ros import health
    report = _rate_report()
    msg = conv.topic_rate(report, TopicRate, Time)
    assert isinstance(msg, TopicRate)
    assert (msg.topic, msg.expected_hz, msg.state) == ('/joint_states', 500.0, 'ok')
    assert msg.achieved_hz == pytest.approx(500.0) and msg.age == pytest.approx(3.0)
    assert conv.stamp_to_ns(msg.checked) == 1_000_000_000 and msg.publishers == 1
    diag = conv.topic_diagnostic(report, DiagnosticStatus, KeyValue)
    assert diag.name == 'lfd_ros/topics/joint_states' and diag.level == bytes([health.OK])
    values = {kv.key: kv.value for kv in diag.values}
    assert values['achieved_hz'] == '500.0' and values['expected_hz'] == '500.0'
    assert values['checked_at'] == '1.000' and values['age_s'] == '3.0'
    # never measured: NaN rate and age, checked 0, empty diagnostic values
    never = health.RateCheck('/clock', expected=100.0).report(5)
    msg = conv.topic_rate(never, TopicRate, Time)
    assert math.isnan(msg.achieved_hz) and math.isnan(msg.age) and msg.state == 'stale'
    assert conv.stamp_to_ns(msg.checked) == 0
    values = {kv.key: kv.value for kv in conv.topic_diagnostic(never, DiagnosticStatus,
                                                               KeyValue).values}
    assert values['achieved_hz'] == '' and values['checked_at'] == '' and values['age_s'] == ''


def test_graph_status_and_health_reply() -> None:
    from lfd_msgs.msg import GraphStatus, NodeStatus, TopicRate
    from lfd_msgs.srv import GetHealth

    from lfd_ros import health
    stamp = conv.ns_to_stamp(7_000_000_000, Time)
    ok = conv.node_status('sim_bridge', 'ok', 'running', NodeStatus, version='1.2')
    gone = conv.node_status('recorder', 'error', 'not running', NodeStatus)
    assert (ok.node, ok.state, ok.message, ok.version) == ('sim_bridge', 'ok', 'running', '1.2')
    silent = health.RateCheck('/clock', expected=100.0)
    silent.seen = True                                      # its publisher left the graph
    rates = [conv.topic_rate(_rate_report(), TopicRate, Time),
             conv.topic_rate(silent.report(0), TopicRate, Time)]
    status = conv.graph_status(stamp, '0.1', 'rmw_fastrtps_cpp', 'jazzy', [ok], rates,
                               GraphStatus)
    assert isinstance(status, GraphStatus) and conv.stamp_to_ns(status.header.stamp) == 7 * 10**9
    assert [t.topic for t in status.topics] == ['/joint_states', '/clock']
    reply = conv.health_reply(status, GetHealth.Response())
    assert reply.success and reply.status is status
    assert reply.message.startswith('all nodes ok; topics: /clock: no publisher')
    status.nodes.append(gone)
    reply = conv.health_reply(status, GetHealth.Response())
    assert not reply.success and 'nodes in error: recorder' in reply.message


def test_node_recorder_and_array_diagnostics() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from lfd_msgs.msg import NodeStatus, RecorderStatus

    from lfd_ros import health
    node = conv.node_diagnostic(conv.node_status('segmenter', 'warn', 'no selection',
                                                 NodeStatus, version='0.3'),
                                DiagnosticStatus, KeyValue)
    assert node.name == 'lfd_ros/nodes/segmenter' and node.level == bytes([health.WARN])
    assert {kv.key: kv.value for kv in node.values} == {'state': 'warn', 'version': '0.3'}
    odd = conv.node_diagnostic(NodeStatus(node='x', state='great'), DiagnosticStatus, KeyValue)
    assert odd.level == bytes([health.ERROR])                # an unknown state is an error
    rec = conv.recorder_diagnostic(RecorderStatus(recording=True, messages=900, dropped=3,
                                                  lost_topics=['/joint_states'],
                                                  lost_counts=[3]),
                                   DiagnosticStatus, KeyValue)
    assert rec.name == 'lfd_ros/recorder' and rec.level == bytes([health.WARN])
    values = {kv.key: kv.value for kv in rec.values}
    assert values['lost /joint_states'] == '3' and values['messages'] == '900'
    assert '3 message(s) lost' in rec.message
    idle = conv.recorder_diagnostic(RecorderStatus(), DiagnosticStatus, KeyValue)
    assert idle.level == bytes([health.OK]) and idle.message == 'idle'
    stamp = conv.ns_to_stamp(5, Time)
    array = conv.diagnostic_array(stamp, [node, rec], DiagnosticArray)
    assert isinstance(array, DiagnosticArray) and [s.name for s in array.status] == [
        'lfd_ros/nodes/segmenter', 'lfd_ros/recorder']
    assert conv.stamp_to_ns(array.header.stamp) == 5
