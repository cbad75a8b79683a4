"""Property-based fuzzing of the running lfd_ros graph over DDS (issue 14, item 2).

:class:`FuzzGraph` starts the real nodes (sim_bridge, recorder, feature_scorer, segmenter,
skill_server, lfd_monitor) as processes on this session's DDS domain, and :func:`run_fuzz` sends
them hypothesis-generated bad requests: every field of every service request, the ExecuteTask
goal and the command topics (JointTrajectory, teleop targets and gripper commands), each request
a valid one with one to three fields replaced by hostile values (NaN, infinities, huge numbers,
bad and huge names, 5000 copies of a path, traversal paths, garbage bags, oversized arrays).

Each answer is classified: **clean** (answered within ``HANG_S`` with a message that names the
problem: non-empty, short, no traceback, not an unexpected "internal error"), **accepted**
(success: a request that was valid after all), **unclean**, **hang** (no answer within
``HANG_S``) or **crash** (a node process died). A command topic message is clean when the
simulation's /clock goes on within ``HANG_S``. Used by ``test/test_fuzz.py`` (a few hundred
requests) and ``benchmarks/bench_fuzz.py`` (>= 1000).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT / 'test' / 'nodes'))
sys.path.insert(0, str(ROOT / 'test' / 'core' / 'skills'))

from conftest import NodeProcess, wait_for  # noqa: E402

HANG_S = 2.0

# ---------------------------------------------------------------------------- bad values
BAD_FLOATS = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e9,
                                        1e-9, -1.0, -1e-300, 5e-324]),
                       st.floats(allow_nan=True, allow_infinity=True))
BAD_NAMES = st.one_of(st.sampled_from(['', '../x', 'x;rm -rf /', 'x' * 10000, 'a/b/c',
                                       '\x00', 'é', ' ', 'stick grasp', '../../etc/passwd']),
                      st.text(max_size=300))
BAD_PATHS = st.one_of(st.sampled_from(['/etc', '../..', 'absent', 'garbage', 'garbage/',
                                       '/', '\x00', 'x' * 5000, 'empty']),
                      st.text(max_size=100))
BAD_PATH_LISTS = st.one_of(st.just(['absent'] * 5000), st.just(['garbage'] * 5000),
                           st.lists(BAD_PATHS, max_size=20),
                           st.just([f'p{i}' for i in range(300)]))
BAD_UINTS = st.one_of(st.sampled_from([0, 1, 10**9, 2**32 - 1]), st.integers(0, 2**32 - 1))
BAD_FLOAT_LISTS = st.one_of(st.lists(BAD_FLOATS, max_size=20),
                            st.just([0.0] * 1_100_000), st.just([math.nan] * 7))


def _pose_values(bad: bool) -> Any:
    good = st.floats(-1.0, 1.0)
    return st.lists(BAD_FLOATS if bad else good, min_size=7, max_size=7)


def set_pose(pose: Any, v: list[float]) -> None:
    pose.position.x, pose.position.y, pose.position.z = v[0], v[1], v[2]
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = v[3:7]


@dataclass
class Stats:
    counts: Counter = field(default_factory=Counter)
    per_target: dict[str, Counter] = field(default_factory=dict)
    unclean: list[str] = field(default_factory=list)

    def add(self, target: str, kind: str, detail: str = '') -> None:
        self.counts[kind] += 1
        self.per_target.setdefault(target, Counter())[kind] += 1
        if kind in ('unclean', 'hang', 'crash', 'accepted') and len(self.unclean) < 30:
            self.unclean.append(f'{target}: {kind}: {detail[:500]}')

    @property
    def requests(self) -> int:
        return sum(self.counts.values())


def clean_message(msg: str) -> bool:
    return (bool(msg) and len(msg) <= 2100 and 'Traceback' not in msg
            and not msg.startswith('internal error'))


class FuzzGraph:
    """The six nodes as processes and a client node in this process."""

    def __init__(self, tmp: Path) -> None:
        import rclpy
        from rclpy.node import Node
        from test_skill_server import robot_task

        from lfd_ros.io.skill_store import SkillStore
        self.tmp = tmp
        bags = tmp / 'bags'
        (bags / 'garbage').mkdir(parents=True, exist_ok=True)
        (bags / 'garbage' / 'metadata.yaml').write_bytes(bytes(range(128, 256)) * 4)
        (bags / 'empty').mkdir(exist_ok=True)
        library = tmp / 'library.db'
        task, self.kw, self.p = robot_task()
        SkillStore(library).save_task(task)
        self.task = task
        py = sys.executable
        roots = f'bag_roots:=["{bags}"]'
        specs = {
            'sim_bridge': ['-p', 'real_time_factor:=1.0', '-p', 'rate:=250.0'],
            'recorder': ['-p', f'bag_root:={bags}', '-p', 'match_timeout:=1.0'],
            'feature_scorer': ['-p', roots],
            'segmenter': ['-p', roots],
            'skill_server': ['-p', f'library:={library}', '-p', roots, '-p',
                             'use_sim_time:=true'],
            'monitor': [],
        }
        self.procs: dict[str, NodeProcess] = {}
        for name, args in specs.items():
            self.procs[name] = NodeProcess([py, '-m', f'lfd_ros.nodes.{name}', '--ros-args',
                                            *args], tmp / f'{name}.log')
        rclpy.init()
        self.rclpy = rclpy
        self.node = Node(f'fuzz_client_{os.getpid()}')
        self._make_clients()

    def spin(self) -> None:
        self.rclpy.spin_once(self.node, timeout_sec=0.02)

    def _make_clients(self) -> None:
        from geometry_msgs.msg import PoseStamped
        from rclpy.action import ActionClient
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool, Float64
        from trajectory_msgs.msg import JointTrajectory

        from lfd_msgs.action import ExecuteTask
        from lfd_msgs.srv import (
            GetHealth,
            LearnTask,
            ListSkills,
            PlanSkill,
            RecognizeTask,
            ReportStatus,
            ResetSim,
            ScoreFeatures,
            SegmentBag,
            StartRecording,
            StopRecording,
        )

        from lfd_ros import topics
        n = self.node
        self.srv = {
            'learn': n.create_client(LearnTask, topics.LEARN_TASK),
            'list': n.create_client(ListSkills, topics.LIST_SKILLS),
            'plan': n.create_client(PlanSkill, topics.PLAN_SKILL),
            'recognize': n.create_client(RecognizeTask, topics.RECOGNIZE_TASK),
            'score': n.create_client(ScoreFeatures, topics.SCORE_FEATURES),
            'segment': n.create_client(SegmentBag, topics.SEGMENT_BAG),
            'start': n.create_client(StartRecording, topics.RECORDER_START),
            'stop': n.create_client(StopRecording, topics.RECORDER_STOP),
            'reset': n.create_client(ResetSim, topics.SIM_RESET),
            'report': n.create_client(ReportStatus, topics.REPORT_STATUS),
            'health': n.create_client(GetHealth, topics.HEALTH),
        }
        self.action = ActionClient(n, ExecuteTask, topics.EXECUTE_TASK)
        self.pubs = {
            'trajectory': n.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10),
            'target': n.create_publisher(PoseStamped, topics.teleop_target('right'), 10),
            'gripper': n.create_publisher(Float64, topics.teleop_gripper('right'), 10),
        }
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.estop_pub = n.create_publisher(Bool, topics.ESTOP, latched)
        self.clock = [0.0, 0.0]       # latest sim time, wall time received

        def on_clock(m: Any) -> None:
            self.clock = [m.clock.sec + m.clock.nanosec * 1e-9, time.monotonic()]
        n.create_subscription(Clock, topics.CLOCK, on_clock, 10)

    def wait_ready(self, timeout: float = 120.0) -> None:
        for name, c in self.srv.items():
            wait_for(lambda c=c: c.service_is_ready() or self.dead(), timeout, step=self.spin,
                     what=f'the {name} service')
            assert not self.dead(), self.dead()
        wait_for(lambda: self.action.server_is_ready() or self.dead(), timeout, step=self.spin,
                 what='the execute action')
        wait_for(lambda: self.clock[0] > 0, timeout, step=self.spin, what='/clock')
        for sub in self.pubs.values():     # the sim's command subscriptions matched
            wait_for(lambda s=sub: s.get_subscription_count() > 0, timeout, step=self.spin,
                     what=f'a subscriber of {sub.topic_name}')

    def dead(self) -> str:
        return ', '.join(f'{n} (exit {p.proc.returncode})' for n, p in self.procs.items()
                         if not p.alive())

    def call(self, name: str, request: Any) -> tuple[str, str]:
        """(kind, detail) of one service request."""
        fut = self.srv[name].call_async(request)
        end = time.monotonic() + HANG_S
        while not fut.done() and time.monotonic() < end:
            self.spin()
        if not fut.done():
            self.srv[name].remove_pending_request(fut)
            return ('crash' if self.dead() else 'hang'), (f'no answer in {HANG_S} s to '
                                                          f'{str(request)[:400]}')
        reply = fut.result()
        if reply.success:
            return 'accepted', reply.message
        return ('clean' if clean_message(reply.message) else 'unclean'), reply.message

    def execute(self, goal: Any) -> tuple[str, str]:
        fut = self.action.send_goal_async(goal)
        end = time.monotonic() + HANG_S
        while not fut.done() and time.monotonic() < end:
            self.spin()
        if not fut.done():
            return ('crash' if self.dead() else 'hang'), 'goal not answered'
        handle = fut.result()
        if not handle.accepted:
            return 'clean', 'goal rejected'
        res = handle.get_result_async()
        while not res.done() and time.monotonic() < end:
            self.spin()
        if not res.done():
            handle.cancel_goal_async()
            return ('crash' if self.dead() else 'hang'), 'no result in time'
        r = res.result().result
        if r.success:
            return 'accepted', r.message
        return ('clean' if clean_message(r.message) else 'unclean'), r.message

    def publish(self, name: str, msg: Any) -> tuple[str, str]:
        """Publish a command; clean when /clock moves on within HANG_S afterwards."""
        t_sim = self.clock[0]
        self.pubs[name].publish(msg)
        end = time.monotonic() + HANG_S
        while self.clock[0] <= t_sim + 0.005 and time.monotonic() < end:
            self.spin()
        if self.clock[0] <= t_sim + 0.005:
            return ('crash' if self.dead() else 'hang'), '/clock stopped'
        return 'clean', ''

    def healthy(self) -> list[str]:
        """Problems of the graph after the fuzzing (empty: healthy)."""
        from lfd_msgs.srv import GetHealth, ListSkills, ResetSim
        problems = []
        if self.dead():
            problems.append(f'dead: {self.dead()}')
            return problems
        fut = self.srv['list'].call_async(ListSkills.Request())
        wait_for(fut.done, 10, step=self.spin, what='ListSkills after fuzzing')
        if not fut.result().success or [t.name for t in fut.result().tasks] != [self.task.name]:
            problems.append(f'library changed: {fut.result().message}')
        fut = self.srv['reset'].call_async(ResetSim.Request())
        wait_for(fut.done, 10, step=self.spin, what='ResetSim after fuzzing')
        if not fut.result().success:
            problems.append(f'reset: {fut.result().message}')
        fut = self.srv['health'].call_async(GetHealth.Request())
        wait_for(fut.done, 10, step=self.spin, what='GetHealth after fuzzing')
        # the simulation paces in real time: sim time keeps up with the wall clock
        t0, w0 = self.clock[0], time.monotonic()
        wait_for(lambda: time.monotonic() - w0 > 1.0, 5, step=self.spin, what='1 s')
        rate = (self.clock[0] - t0) / (time.monotonic() - w0)
        if not 0.3 < rate < 1.5:
            problems.append(f'sim time runs at {rate:.2f} x wall time')
        for name, proc in self.procs.items():
            if 'Traceback' in proc.output():
                problems.append(f'{name} logged a traceback')
        return problems

    def close(self) -> dict[str, int]:
        self.node.destroy_node()
        self.rclpy.try_shutdown()
        return {name: p.stop() for name, p in self.procs.items()}


# ------------------------------------------------------------------------ the requests
def _learn(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import LearnTask
    r = LearnTask.Request(task='fuzz', folder='empty')
    for f in data.draw(st.sets(st.sampled_from(['task', 'bag_paths', 'folder', 'n_basis',
                                                'features', 'segmentation']),
                               min_size=1, max_size=3)):
        if f == 'task':
            r.task = data.draw(BAD_NAMES)
        elif f == 'bag_paths':
            r.bag_paths = data.draw(BAD_PATH_LISTS)
        elif f == 'folder':
            r.folder = data.draw(BAD_PATHS)
        elif f == 'n_basis':
            r.n_basis = data.draw(BAD_UINTS)
        elif f == 'features':
            r.features = data.draw(st.one_of(st.lists(BAD_NAMES, max_size=10),
                                             st.just(['x'] * 1000)))
        else:
            r.segmentation = data.draw(BAD_NAMES)
    return g.call('learn', r)


def _list(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import ListSkills
    return g.call('list', ListSkills.Request(task=data.draw(BAD_NAMES.filter(bool))))


def _plan(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import PlanSkill
    r = PlanSkill.Request()
    if data.draw(st.booleans()):
        r.task = g.task.name
    else:
        r.skill = g.task.skills[0].name
    for f in data.draw(st.sets(st.sampled_from(['skill', 'task', 'start_state', 'goal',
                                                'parameters', 'duration', 'dt', 'seg_length']),
                               min_size=1, max_size=3)):
        if f == 'skill':
            r.skill = data.draw(BAD_NAMES)
        elif f == 'task':
            r.task = data.draw(BAD_NAMES)
        elif f == 'start_state':
            n = data.draw(st.integers(0, 5))
            r.start_state.name = data.draw(st.lists(st.sampled_from(
                ['R_ELBOW_P', 'NOPE', '', 'R_WRIST_Y']), min_size=n, max_size=n + 1))
            r.start_state.position = data.draw(st.lists(BAD_FLOATS, min_size=n, max_size=n))
        elif f == 'goal':
            r.goal = data.draw(BAD_FLOAT_LISTS.filter(bool))
        elif f == 'parameters':
            set_pose(r.parameters.object_pose, data.draw(_pose_values(True)))
            r.use_parameters = True
        elif f == 'duration':
            r.duration = data.draw(BAD_FLOATS)
        elif f == 'dt':
            r.dt = data.draw(BAD_FLOATS)
        else:
            r.seg_length = data.draw(BAD_UINTS)
    return g.call('plan', r)


def _recognize(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import RecognizeTask
    r = RecognizeTask.Request()
    for f in data.draw(st.sets(st.sampled_from(['bag_path', 'feature_names', 'window',
                                                'threshold']), min_size=1, max_size=3)):
        if f == 'bag_path':
            r.bag_path = data.draw(BAD_PATHS.filter(bool))
        elif f == 'feature_names':
            r.feature_names = data.draw(st.lists(BAD_NAMES, max_size=300))
        elif f == 'window':
            r.window = data.draw(BAD_FLOAT_LISTS)
        else:
            r.threshold = data.draw(BAD_FLOATS)
    return g.call('recognize', r)


def _score(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import ScoreFeatures
    r = ScoreFeatures.Request(task_folder='empty')
    for f in data.draw(st.sets(st.sampled_from(['bag_paths', 'task_folder', 'method',
                                                'threshold']), min_size=1, max_size=3)):
        if f == 'bag_paths':
            r.bag_paths = data.draw(BAD_PATH_LISTS)
        elif f == 'task_folder':
            r.task_folder = data.draw(BAD_PATHS)
        elif f == 'method':
            r.method = data.draw(BAD_NAMES)
        else:
            r.threshold = data.draw(BAD_FLOATS)
    return g.call('score', r)


def _segment(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import SegmentBag
    r = SegmentBag.Request(bag_path='garbage', preprocess=data.draw(st.booleans()))
    for f in data.draw(st.sets(st.sampled_from(['bag_path', 'features', 'model']),
                               min_size=1, max_size=3)):
        if f == 'bag_path':
            r.bag_path = data.draw(BAD_PATHS)
        elif f == 'features':
            r.features = data.draw(st.lists(BAD_NAMES, max_size=300))
        else:
            r.model = data.draw(BAD_NAMES)
    return g.call('segment', r)


def _after_nul(s: str) -> str:
    """What a ROS string field carries: the text before the first NUL (C strings)."""
    return s.split('\x00', 1)[0]


def _start(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import StartRecording
    r = StartRecording.Request(task='fuzz')
    # at least one field surely bad (a valid request would start a recording)
    f = data.draw(st.sampled_from(['task', 'demo_id', 'notes', 'robot', 'object_pose',
                                   'goal_pose']))
    if f == 'task':
        r.task = data.draw(BAD_NAMES.filter(lambda s: not _valid_name(_after_nul(s))))
    elif f == 'demo_id':
        r.demo_id = data.draw(BAD_NAMES.filter(
            lambda s: bool(_after_nul(s)) and not _valid_name(_after_nul(s))))
    elif f == 'notes':
        r.notes = 'n' * data.draw(st.integers(4097, 100_000))
    elif f == 'robot':
        r.robot = data.draw(BAD_NAMES.filter(lambda s: _after_nul(s) not in (
            '', 'default', 'jvrc1', 'jvrc1_urdf')))
    else:
        v = data.draw(_pose_values(False))
        v[data.draw(st.integers(0, 6))] = data.draw(st.sampled_from([math.nan, math.inf,
                                                                    -math.inf]))
        set_pose(getattr(r.parameters, f), v)
    return g.call('start', r)


def _valid_name(s: str) -> bool:
    from lfd_ros.core.validation import NAME_MAX, NAME_PATTERN
    return bool(NAME_PATTERN.fullmatch(s)) and len(s) <= NAME_MAX


def _stop(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import StopRecording
    r = StopRecording.Request()
    r.outcome.message = data.draw(BAD_NAMES)
    r.outcome.max_lift = data.draw(BAD_FLOATS)
    set_pose(r.outcome.parameters.goal_pose, data.draw(_pose_values(True)))
    return g.call('stop', r)


def _reset(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.srv import ResetSim
    r = ResetSim.Request(ready=data.draw(st.booleans()))
    v = data.draw(_pose_values(True).filter(lambda v: any(x != 0 for x in v[:3])))
    set_pose(getattr(r.parameters, data.draw(st.sampled_from(['object_pose', 'goal_pose']))),
             v)
    return g.call('reset', r)


def _report(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.msg import NodeStatus
    from lfd_msgs.srv import ReportStatus
    s = NodeStatus(node='fuzz_node', state='ok')
    f = data.draw(st.sampled_from(['node', 'state', 'message', 'version']))
    if f == 'node':
        s.node = data.draw(BAD_NAMES.filter(lambda x: not x.isidentifier() or len(x) > 255))
    elif f == 'state':
        s.state = data.draw(BAD_NAMES.filter(lambda x: x not in ('ok', 'warn', 'error')))
    elif f == 'message':
        s.message = 'm' * data.draw(st.integers(1025, 1_000_000))
    else:
        s.version = 'v' * data.draw(st.integers(65, 100_000))
    return g.call('report', ReportStatus.Request(status=s))


def _execute(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from lfd_msgs.action import ExecuteTask
    goal = ExecuteTask.Goal(task=g.task.name)
    f = data.draw(st.sampled_from(['task', 'parameters', 'duration_scale',
                                   'position_tolerance', 'orientation_tolerance']))
    if f == 'task':
        goal.task = data.draw(BAD_NAMES.filter(lambda s: s != g.task.name))
    elif f == 'parameters':
        v = data.draw(_pose_values(False))
        v[data.draw(st.integers(0, 6))] = data.draw(st.sampled_from([math.nan, math.inf]))
        set_pose(goal.parameters.object_pose, v)
    else:
        setattr(goal, f, data.draw(st.one_of(
            st.sampled_from([math.nan, math.inf, -1.0, 1e6, 1e308]),
            st.floats(allow_nan=True).filter(lambda x: not (0 <= x <= 1.0)))))
    return g.execute(goal)


def _trajectory(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    m = JointTrajectory()
    kind = data.draw(st.sampled_from(['huge', 'nan', 'names', 'times', 'past', 'limits',
                                      'ragged']))
    m.joint_names = ['R_ELBOW_P'] if kind != 'names' else data.draw(
        st.lists(BAD_NAMES, min_size=1, max_size=5))
    n = 20_000 if kind == 'huge' else data.draw(st.integers(1, 5))
    for k in range(n):
        p = JointTrajectoryPoint()
        p.positions = [-0.6]
        if kind == 'nan' and k == n - 1:
            p.positions = [data.draw(st.sampled_from([math.nan, math.inf]))]
        if kind == 'limits':
            p.positions = [data.draw(st.sampled_from([50.0, -50.0, 1e300]))]
        if kind == 'ragged':
            p.positions = data.draw(st.lists(st.floats(-1, 1), min_size=2, max_size=4))
        t = (k + 1) * 0.01 if kind != 'times' else data.draw(st.floats(-10, 10))
        p.time_from_start = Duration(sec=int(math.floor(t)), nanosec=int((t % 1) * 1e9) %
                                     1_000_000_000)
        m.points.append(p)
    if kind == 'past':
        m.header.stamp.sec = 1       # started at 1 s (sim), ends long ago
    return g.publish('trajectory', m)


def _target(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from geometry_msgs.msg import PoseStamped
    m = PoseStamped()
    set_pose(m.pose, data.draw(_pose_values(True)))
    return g.publish('target', m)


def _gripper(data: Any, g: FuzzGraph) -> tuple[str, str]:
    from std_msgs.msg import Float64
    return g.publish('gripper', Float64(data=data.draw(BAD_FLOATS)))


TARGETS = {'learn': _learn, 'list': _list, 'plan': _plan, 'recognize': _recognize,
           'score': _score, 'segment': _segment, 'start': _start, 'stop': _stop,
           'reset': _reset, 'report': _report, 'execute': _execute,
           'trajectory': _trajectory, 'target': _target, 'gripper': _gripper}


def run_fuzz(g: FuzzGraph, n: int, seed: int = 0) -> Stats:
    """Send ``n`` generated bad requests (spread over every target) to the graph."""
    stats = Stats()

    @settings(max_examples=n, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck), phases=[__import__(
                  'hypothesis').Phase.generate])
    @given(st.data())
    def one(data: Any) -> None:
        name = data.draw(st.sampled_from(sorted(TARGETS)))
        if g.dead():
            stats.add(name, 'crash', g.dead())
            return
        kind, detail = TARGETS[name](data, g)
        stats.add(name, kind, detail)

    from hypothesis import seed as hseed
    hseed(seed)(one)()
    return stats
