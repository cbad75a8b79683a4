"""The parts of the skill server beside its node (no graph): request helpers, the robot model,
the heartbeat watch, the stoppable worker and the execution permission."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Pose
from sensor_msgs.msg import JointState

from lfd_msgs.msg import TaskParameters
from lfd_msgs.srv import RecognizeTask

from lfd_ros.core.skills import SkillError
from lfd_ros.core.skills.joint_plan import JointPlan
from lfd_ros.core.skills.planner import SkillPlan
from lfd_ros.core.validation import RequestError
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import skill_server_execution as execution
from lfd_ros.nodes import skill_server_services as services
from lfd_ros.nodes.errors import ParameterError
from lfd_ros.nodes.skill_server_model import RobotModel
from lfd_ros.nodes.skill_server_robot import (
    ROBOT_SILENT_S,
    RobotWatch,
    StoppablePlanner,
    run_stoppable,
)

NAMES = ['a', 'b', 'c']


def plan(name: str, n: int, duration: float) -> SkillPlan:
    """A plan of ``n`` samples over ``duration`` s of joints j1, j2; the gripper closes."""
    t = np.linspace(0.0, duration, n)
    q = np.column_stack([t, 2 * t])
    joints = JointPlan(t=t, q=q, qd=np.ones_like(q), joint_names=('j1', 'j2'),
                       retime_factor=1.0)
    return SkillPlan(skill=SimpleNamespace(name=name, hand='right'),  # type: ignore[arg-type]
                     t=t, poses=np.zeros((n, 7)), joints=joints, q_end=q[-1],
                     gripper=np.linspace(0.0, 1.0, n), duration=duration, goal=np.zeros(7))


def test_start_configuration() -> None:
    calls: list[int] = []

    def current() -> np.ndarray:
        calls.append(1)
        return np.array([1.0, 2.0, 3.0])
    q = services.start_configuration(JointState(), NAMES, current)
    np.testing.assert_allclose(q, [1, 2, 3])
    q = services.start_configuration(JointState(name=['c', 'a'], position=[9.0, 7.0]), NAMES,
                                     current)
    np.testing.assert_allclose(q, [7, 2, 9])
    calls.clear()
    for bad, match in ((JointState(name=['a'], position=[1.0, 2.0]), '1 names but 2'),
                       (JointState(name=['z'], position=[1.0]), 'lacks'),
                       (JointState(name=['a'], position=[float('nan')]), 'not finite')):
        with pytest.raises(RequestError, match=match):
            services.start_configuration(bad, NAMES, current)
    assert len(calls) == 1          # read once valid (the non-finite position is seen after)


def test_request_parameters() -> None:
    perceived = {'object_pose': np.array([0.3, 0, 0.8, 1, 0, 0, 0.0]), 'goal_pose': None}
    msg = TaskParameters()
    assert services.request_parameters(msg, lambda: perceived) == \
        {'object_pose': [0.3, 0, 0.8, 1, 0, 0, 0]}
    msg.goal_pose = conv.array_to_pose([0.4, 0.1, 0.8, 0, 0, 0, 0], Pose)   # planar: no quat
    given = services.request_parameters(msg, lambda: perceived)
    assert given == {'goal_pose': [0.4, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]}     # identity added
    both = services.request_parameters(msg, lambda: perceived, use_current=True)
    assert set(both) == {'object_pose', 'goal_pose'}
    msg.object_pose.position.x = float('inf')
    with pytest.raises(RequestError, match='object_pose has non-finite'):
        services.request_parameters(msg, lambda: perceived)


def _task(hand: str = 'right', warnings: tuple[str, ...] = ()) -> Any:
    skills = [SimpleNamespace(name='t/segment_0', frame='object', segmentation='bocpd'),
              SimpleNamespace(name='t/segment_1', frame='goal', segmentation='bocpd')]
    return SimpleNamespace(name='t', skills=skills, n_demonstrations=5, hand=hand,
                           warnings=list(warnings))


def test_learned_message() -> None:
    msg = services.learned_message(_task(), 'the request', 'right')
    assert msg == ("learned task 't': 2 skills from 5 demonstrations, cut by the segmenter; "
                   'right hand; features from the request; frames segment_0[object], '
                   'segment_1[goal]')
    other = services.learned_message(_task('left', ('w1', 'w2')), 'x', 'right')
    assert 'the skills drive the left hand' in other and other.endswith('2 warning(s): w1; w2')


def test_recognition_window_of_a_request() -> None:
    own = {'t': ('f1', 'f2')}
    req = RecognizeTask.Request(feature_names=['f2', 'f1'], window=[1.0, 2.0, 3.0, 4.0])
    window, names = services.recognition_window(req, own, [], 100.0)
    np.testing.assert_allclose(window, [[1, 2], [3, 4]])
    assert names == ['f2', 'f1']
    with pytest.raises(RequestError, match='not a multiple'):
        services.recognition_window(RecognizeTask.Request(feature_names=['f1', 'f2'],
                                                          window=[1.0, 2.0, 3.0]), own, [], 100.0)
    with pytest.raises(RequestError, match='must hold the features of a task'):
        services.recognition_window(RecognizeTask.Request(feature_names=['f1'], window=[1.0]),
                                    own, [], 100.0)


def test_robot_model() -> None:
    model = RobotModel('default', hand='', urdf='', dt=0.01)
    assert model.hand == 'right'
    assert model.planner_for('') is model.planner
    left = model.planner_for('left')
    assert left.hand == 'left' and model.planner_for('left') is left
    with pytest.raises(RequestError, match='has'):
        model.planner_for('tail')
    with pytest.raises(ParameterError, match="parameter 'hand'"):
        RobotModel('default', hand='tail', urdf='', dt=0.01)
    q = model.configuration({model.kin.joint_names[0]: 0.25})
    assert q[0] == 0.25 and len(q) == len(model.kin.joint_names)
    names, held = model.hold_point(np.arange(len(q), dtype=float))
    assert names == list(model.planner.joints)
    np.testing.assert_allclose(held, model.kin.joint_indices(names))
    pl = plan('t/segment_0', 5, 1.0)
    names, q2, qd2 = model.trajectory(pl, include_gripper=True)
    assert names == ['j1', 'j2', 'R_GRIPPER']
    np.testing.assert_allclose(q2[:, 2], 0.044 * pl.gripper)
    assert model.trajectory(pl, include_gripper=False)[0] == ['j1', 'j2']
    model.check_plan_size([1.0, 2.0], 0.01, 'task t')
    with pytest.raises(RequestError):
        model.check_plan_size([1e9], 0.01, 'task t')


def _event(alive: int, change: int, not_alive_change: int = 0) -> Any:
    return SimpleNamespace(alive_count=alive, alive_count_change=change,
                           not_alive_count_change=not_alive_change)


def test_robot_watch() -> None:
    last = [time.monotonic()]
    node = SimpleNamespace(get_logger=lambda: SimpleNamespace(warning=print, info=print))
    watch = RobotWatch(node, '', lambda: last[0], None)    # '': no subscription
    watch.robot_node = 'sim_bridge'
    assert watch.lost() is None                     # its heartbeat never seen
    watch.changed(_event(1, 1))
    started, restarts = time.monotonic(), watch.restarts
    watch.changed(_event(0, -1))                    # heartbeat lost ...
    assert watch.lost() is None                     # ... joint states until just now
    last[0] = time.monotonic() - 2 * ROBOT_SILENT_S - 0.1
    watch.lost_at = last[0] + 0.01
    assert 'sim_bridge is not running' in (watch.lost() or '')
    # killed while its heartbeat was already late (lost long before, joint states after it,
    # then none: no new liveliness event comes): gone all the same
    watch.lost_at = last[0] - 10.0
    assert 'sim_bridge is not running' in (watch.lost() or '')
    assert watch.explain('missed', restarts=restarts, started=started).startswith(
        'the robot node sim_bridge sent no joint state for')
    watch.changed(_event(1, 1, 0))                  # a new writer: restarted
    assert watch.restarts == restarts + 1
    assert watch.restarted_since(restarts, started)  # (its heartbeat lost before the start too)
    assert 'died and started again' in watch.explain('missed', restarts=restarts,
                                                      started=started)
    assert RobotWatch(node, '', lambda: 0.0, None).explain('m', restarts=0, started=0) == 'm'


def test_run_stoppable() -> None:
    assert run_stoppable(lambda: 3, lambda: None, 'w') == (3, None)
    gate = threading.Event()
    assert run_stoppable(gate.wait, lambda: 'cancel', 'w') == (None, 'cancel')
    gate.set()

    def boom() -> None:
        raise ValueError('bad plan')
    with pytest.raises(ValueError, match='bad plan'):
        run_stoppable(boom, lambda: None, 'w')
    # poll_last: a reason seen after the worker ended wins over its result
    assert run_stoppable(lambda: time.sleep(0.01), lambda: 'cancel', 'w',
                         poll_last=True) == (None, 'cancel')
    slow = SimpleNamespace(plan_skill=lambda: time.sleep(1.0), hand='right')
    stoppable = StoppablePlanner(slow, lambda: 'cancel')  # type: ignore[arg-type]
    assert stoppable.hand == 'right'
    with pytest.raises(SkillError, match='stopped while re-planning'):
        stoppable.plan_skill()


class _Server:
    def __init__(self, enabled: Any, *, estop: bool = False, sim: bool = False) -> None:
        self.params = SimpleNamespace(execution_enabled=enabled)
        self._estop, self._sim = estop, sim

    def estopped(self) -> bool:
        return self._estop

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        return [('sim_bridge', '/')] if self._sim else [('other', '/')]

    def count_publishers(self, topic: str) -> int:
        return 0


def test_execution_allowed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(execution, 'SIM_DISCOVERY_S', 0.0)
    monkeypatch.setattr(execution.simulation_present, '__defaults__', (0.0,))
    allowed = execution.execution_allowed
    assert allowed(_Server('auto', sim=True)) is None       # type: ignore[arg-type]
    assert 'no sim_bridge' in (allowed(_Server('auto')) or '')      # type: ignore[arg-type]
    assert allowed(_Server(True)) is None                   # type: ignore[arg-type]
    assert allowed(_Server('TRUE')) is None                 # type: ignore[arg-type]
    assert 'is false' in (allowed(_Server('false')) or '')          # type: ignore[arg-type]
    assert 'emergency stop' in (allowed(_Server(True, estop=True)) or '')  # type: ignore[arg-type]
    assert 'must be true, false or auto' in (allowed(_Server('maybe')) or '')  # type: ignore


def test_robot_model_takes_the_jvrc1_checkout_it_is_given() -> None:
    """``jvrc1_dir`` (the node's parameter, as sim_bridge's): the skill server plans on the
    same JVRC1 model as the simulation. Without it, a tree with no ``../shared`` used the
    converted model's config while sim_bridge ran the checkout: the gripper joints differed and
    every execution failed at the grasp (``lfd demo --jvrc1-dir``, 0/15)."""
    from lfd_ros.sim.robots import jvrc1_dir, load_robot
    checkout = jvrc1_dir()
    if checkout is None:
        pytest.skip('no jvrc_mj_description checkout (JVRC1_DIR or ../shared)')
    model = RobotModel('jvrc1', hand='', urdf='', dt=0.01, jvrc1_dir=str(checkout))
    robot = load_robot('jvrc1', jvrc1_dir=checkout)
    assert model.robot.source_mjcf_path == robot.source_mjcf_path
    assert Path(model.robot.source_mjcf_path).is_relative_to(checkout)
    assert model.robot.grippers == robot.grippers


def test_an_execution_is_not_planned_from_a_stale_joint_state() -> None:
    """A joint state older than STALE_START_S (a respawned sim_bridge whose heartbeat came back
    before its joint states reached the server: the fault test planned from the dead one's
    state, 3.7 s old) is refused as 'not running'; never measured (no robot) and fresh pass."""
    from lfd_ros.nodes.skill_server_robot import STALE_START_S, stale_state
    now = 100.0
    msg = stale_state('sim_bridge', now - 3.7, now)
    assert msg is not None and 'sim_bridge is not running (no joint state for 3.7 s)' in msg
    assert stale_state('sim_bridge', now - STALE_START_S / 2, now) is None
    assert stale_state('sim_bridge', -math.inf, now) is None
    assert stale_state('', now - 3.7, now) is None          # no robot node watched
