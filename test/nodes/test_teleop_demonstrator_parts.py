"""The parts of teleop_demonstrator beside its node (no graph): the plan of the demonstrations,
the teleoperator of each, the recorder decision, which observations are judged, the outcome
records, the observations from messages and the messages it sends."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped

from lfd_msgs.msg import DemoOutcome, DemoPhase, GripperState
from lfd_msgs.srv import ResetSim, StartRecording, StopRecording

from lfd_ros import LfdError, topics
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import runtime
from lfd_ros.nodes import teleop_demonstrator_plan as plan
from lfd_ros.nodes import teleop_demonstrator_streams as streams
from lfd_ros.nodes.specs.teleop_demonstrator import TeleopDemonstratorParams
from lfd_ros.sim.demonstrator import Command, Variation
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.scene import scene_config
from lfd_ros.sim.task import default_configs, random_configs
from lfd_ros.sim.tasks import TASKS


@pytest.fixture(scope='module')
def robot() -> Any:
    return load_robot('default')


def test_demo_plan_stick_grasp_and_registry_tasks(robot: Any) -> None:
    grid = plan.demo_plan(TeleopDemonstratorParams(count=4, seed=2), robot)
    assert grid.spec is None
    assert grid.scene == scene_config(robot)
    assert grid.configs == default_configs(grid.scene, 4, seed=2)
    rnd = plan.demo_plan(TeleopDemonstratorParams(count=3, seed=5, random=True), robot)
    assert rnd.configs == random_configs(rnd.scene, 3, seed=5)
    # any other name than a task of the registry: a recording name for the stick grasp
    named = plan.demo_plan(TeleopDemonstratorParams(count=2, task='my_grasps'), robot)
    assert named.spec is None and named.configs == default_configs(named.scene, 2)
    push = plan.demo_plan(TeleopDemonstratorParams(count=2, task='box_push'), robot)
    spec = TASKS['box_push']
    assert push.spec is spec
    assert push.configs == spec.default_configs(push.scene, 2, seed=0)


def test_make_teleoperator_is_seeded_by_the_configuration(robot: Any) -> None:
    demo = plan.demo_plan(TeleopDemonstratorParams(count=1), robot)
    ops = [plan.make_teleoperator(demo, demo.configs[0], hand=robot.grasp_hand,
                                  style='scripted', variation=Variation())
           for _ in range(2)]
    hand = np.array([0.3, -0.2, 0.9]), np.array([1.0, 0.0, 0.0, 0.0])
    starts = [op.start(0.0, *hand, None) for op in ops]     # type: ignore[arg-type]
    np.testing.assert_array_equal(starts[0].position, starts[1].position)
    push = plan.demo_plan(TeleopDemonstratorParams(count=1, task='box_push'), robot)
    op = plan.make_teleoperator(push, push.configs[0], hand=robot.grasp_hand,
                                style='scripted', variation=Variation.none())
    assert type(op) is not type(ops[0])


@pytest.mark.parametrize(('mode', 'serving', 'waited', 'first', 'expected'), [
    ('never', True, 0.0, True, False),
    ('auto', True, 0.0, True, True),
    ('always', True, 9.0, False, True),
    ('auto', False, 1.0, True, None),          # still waiting for the recorder
    ('always', False, 1.0, True, None),
    ('auto', False, 1.0, False, False),        # waits only before the first demonstration
    ('auto', False, 5.0, True, False),
])
def test_use_recorder(mode: str, serving: bool, waited: float, first: bool,
                      expected: bool | None) -> None:
    asked: list[int] = []

    def ready() -> bool:
        asked.append(1)
        return serving
    assert plan.use_recorder(mode, ready, waited=waited, wait=3.0, first=first) is expected
    assert asked == ([] if mode == 'never' else [1])


def test_use_recorder_always_without_one_raises() -> None:
    with pytest.raises(LfdError, match=topics.RECORDER_START):
        plan.use_recorder('always', lambda: False, waited=3.0, wait=3.0, first=True)


def test_sync_check_judges_only_synchronized_observations() -> None:
    sync = plan.SyncCheck()
    assert sync.synchronized()              # nothing yet: -1 and -1
    sync.object_t, sync.grip_t = 1.0, 1.0 + 0.9 * plan.SYNC_S
    assert sync.synchronized()
    sync.grip_t = 1.2
    assert not sync.synchronized()
    sync.grip_t = 1.5
    assert not sync.synchronized()
    sync.object_t = 2.0                     # a newer object pose than the gripper state
    assert sync.synchronized()
    assert sync.take_warning('demo_003') == (
        'demo_003: 2 observation(s) not judged, their object pose older than the gripper '
        'state by up to 0.500 s')
    assert sync.stale == []
    assert sync.take_warning('demo_003') is None


def test_outcome_records_and_lines() -> None:
    config = SimpleNamespace(demo_id='demo_001', parameters=lambda: {'object_pose': [1.0],
                                                                     'goal_pose': [2.0]})
    failed = plan.failure_outcome(LfdError('reset failed: no response'))
    assert failed['success'] is False and failed['message'] == 'reset failed: no response'
    assert failed['max_lift'] == 0.0 and math.isnan(failed['place_error'])
    record = plan.outcome_record(config, failed, None)   # type: ignore[arg-type]
    assert record['demo_id'] == 'demo_001' and 'phases' not in record
    assert record['object_pose'] == [1.0] and record['goal_pose'] == [2.0]
    record = plan.outcome_record(config, {'success': True}, [('approach', 0.0),  # type: ignore[arg-type]
                                                             ('grasp', 1.5)])
    assert record['phases'] == [['approach', 0.0], ['grasp', 1.5]]
    line = plan.outcome_line({'success': True, 'lift': np.float64(0.25)})
    assert line.startswith('lfd-outcome: ')
    assert json.loads(line.split(': ', 1)[1]) == {'success': True, 'lift': 0.25}


def test_exit_code() -> None:
    ok, bad = {'success': True}, {'success': False}
    assert plan.exit_code([ok, ok], stopped=False) == runtime.EXIT_OK
    assert plan.exit_code([ok, bad], stopped=False) == runtime.EXIT_FAILED
    assert plan.exit_code([ok, bad], stopped=True) == runtime.EXIT_OK
    assert plan.exit_code([], stopped=False) == runtime.EXIT_OK


def test_observations_from_messages() -> None:
    obs = streams.Observations('right')
    assert [topic for _cls, topic, _cb in obs.streams()] == [
        topics.OBJECT_POSE, topics.hand_pose('right'), topics.gripper_state('right')]
    pose = [0.4, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]
    obs.object_callback(conv.array_to_pose_stamped(pose, Time(sec=2, nanosec=500_000_000),
                                                   PoseStamped))
    assert obs.sync.object_t == 2.5
    np.testing.assert_allclose(obs.world.object_pose(), pose)
    obs.hand_callback(conv.array_to_pose_stamped(pose, Time(), PoseStamped))
    np.testing.assert_allclose(obs.hand_pose, pose)
    msg = GripperState(opening=0.02, in_contact=True, grip_force=3.0, command=1.0)
    msg.header.stamp = Time(sec=3)
    obs.gripper_callback(msg)
    assert obs.sync.grip_t == 3.0
    grip = obs.world.gripper('right')
    assert (grip.opening, grip.in_contact, grip.grip_force) == (0.02, True, 3.0)


class _Publisher:
    def __init__(self) -> None:
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


class _Node:
    def __init__(self) -> None:
        self.pubs: dict[str, _Publisher] = {}
        self.calls: list[tuple[str, Any]] = []

    def create_publisher(self, _cls: Any, topic: str, _qos: Any) -> _Publisher:
        return self.pubs.setdefault(topic, _Publisher())

    def create_client(self, _cls: Any, topic: str) -> Any:
        return SimpleNamespace(service_is_ready=lambda: topic.endswith('start'),
                               call_async=lambda req: self.calls.append((topic, req)))


def _command(changed: bool) -> Command:
    return Command(phase='grasp', phase_index=2, position=np.array([0.1, 0.2, 0.3]),
                   quat_wxyz=np.array([1.0, 0.0, 0.0, 0.0]), gripper=0.7,
                   phase_changed=changed, done=False)


def test_teleoperation_sends_command_phase_and_outcome() -> None:
    node = _Node()
    out = streams.Teleoperation(node, 'left')  # type: ignore[arg-type]
    assert out.send(_command(False), 1.25, lambda: 'demo_000') is None
    target = node.pubs[topics.teleop_target('left')].sent[0]
    assert (target.header.stamp.sec, target.header.stamp.nanosec) == (1, 250_000_000)
    assert target.pose.position.z == 0.3
    assert node.pubs[topics.teleop_gripper('left')].sent[0].data == 0.7
    ph = out.send(_command(True), 2.0, lambda: 'demo_007')
    assert isinstance(ph, DemoPhase)
    assert (ph.demo_id, ph.index, ph.phase) == ('demo_007', 2, 'grasp')
    assert node.pubs[topics.DEMO_PHASE].sent == [ph]
    assert out.send(_command(True), 2.0, None) is None         # as a person: no phases
    assert len(node.pubs[topics.DEMO_PHASE].sent) == 1
    msg = out.outcome('demo_007', {'success': True, 'message': 'placed', 'max_lift': 0.1,
                                   'place_error': 0.01}, None, Time(sec=4))
    assert isinstance(msg, DemoOutcome) and msg.success and msg.message == 'placed'
    assert node.pubs[topics.DEMO_OUTCOME].sent == [msg]


@pytest.mark.parametrize('as_person', [False, True])
def test_recorder_calls(as_person: bool) -> None:
    node = _Node()
    rec = streams.RecorderCalls(node, task='stick_grasp', robot='default',  # type: ignore[arg-type]
                                notes='n', as_person=as_person)
    assert rec.serving() is False           # the stop service does not serve in _Node
    config = default_configs(scene_config(load_robot('default')), 1)[0]
    params = streams.params_msg(config)
    rec.start('demo_000', params)
    outcome = DemoOutcome(demo_id='demo_000', success=True)
    rec.stop(outcome)
    (start_topic, start), (stop_topic, stop) = node.calls
    assert (start_topic, stop_topic) == (topics.RECORDER_START, topics.RECORDER_STOP)
    assert isinstance(start, StartRecording.Request) and isinstance(stop, StopRecording.Request)
    assert (start.task, start.demo_id, start.notes, start.robot) == (
        'stick_grasp', 'demo_000', 'n', 'default')
    if as_person:
        assert start.parameters == type(params)() and stop.outcome == DemoOutcome()
    else:
        assert start.parameters == params and stop.outcome == outcome


def test_reset_request() -> None:
    params = conv.task_parameters([0.3, 0, 0.8, 1, 0, 0, 0], [0.35, 0, 0.8, 1, 0, 0, 0],
                                  type(ResetSim.Request().parameters))
    req = conv.reset_request(params, ResetSim.Request)
    assert req.ready is True and req.parameters == params
