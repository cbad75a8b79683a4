"""The main job, end to end, over the real graph: demonstrations -> skills -> generalized
execution.

Stages (each timed; progress on the terminal):

1. **graph** — start ``lfd_monitor``, ``sim_bridge``, ``recorder``, ``segmenter``,
   ``feature_scorer`` and ``skill_server`` as processes (:mod:`lfd_ros.launcher`); score the
   shipped sample demonstrations so the live segmenter has a feature selection to start with,
   made among the features the robot in use streams (:meth:`MainJob.stream_features`; only the
   task-space ones when the samples were recorded on another robot,
   :mod:`lfd_ros.core.stream_features`): a feature absent from the live stream would leave the
   live segmenter without rows.
2. **demonstrations** — the scripted teleoperator (``teleop_demonstrator``) performs the task in
   its configurations, the recorder writes one bag each, and the segmenter runs live on the
   sensor topics; a demonstration's boundaries come from the recorder (``/lfd/recorder/status``
   start and stop: the segmenter is reset there), never from the ground-truth phases. The
   outcomes come from ``/lfd/demo_outcome`` (lfd_msgs/DemoOutcome), each bag's path from the
   recorder's status; the live changepoints are collected here.
3. **features** — ``/lfd/score_features`` on the new bags, selecting among the features of
   the live stream (the selection is published to the segmenter and the skill server).
4. **segmentation** — ``/lfd/segment_bag`` on every bag (offline MAP segmentation, F1 and covering
   against the ground-truth phases, which are read for this scoring only), and the live
   detections scored the same way;
   **learning** — ``/lfd/learn_task`` on every recorded bag (the teleoperator's outcomes are
   only reported; a bag the learner refuses by name is left out), the skills cut by the
   segmentation (``segmentation='bocpd'``, the default); ``'phases'`` cuts them at the
   ground-truth phases, an evaluation option that the report labels as such.
5. **execution** — for new seeded stick and goal poses (inside the demonstrated range, and
   outside by up to 10 cm: the evaluator's poses, :mod:`lfd_ros.sim.task`), reset the simulation,
   send ``/lfd/execute_task`` (the skill server judges each skill's end) and judge the task's
   outcome by the episode (:mod:`lfd_ros.sim.episode`) from the stick pose and gripper topics,
   whatever the skills are named.
6. **report** — ``out/report/index.html`` and ``out/report/metrics.json``
   (:mod:`lfd_ros.viz.job_report`).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from rclpy.node import Node
from std_srvs.srv import Trigger

from lfd_msgs.action import ExecuteTask
from lfd_msgs.msg import (
    ChangepointEvent,
    DemoOutcome,
    DemoPhase,
    FeatureSelection,
    GripperState,
    RecorderStatus,
)
from lfd_msgs.srv import LearnTask, PlanSkill, ResetSim, ScoreFeatures, SegmentBag

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core.stream_features import absent_warning, samples_robot, selection_candidates
from lfd_ros.domain import check_domain
from lfd_ros.errors import LfdError
from lfd_ros.launcher import Graph, LaunchDescription, NodeSpec, find_description, load_description
from lfd_ros.nodes import conversions as conv
from lfd_ros.sim.episode import Episode, GripperSample, LatestState
from lfd_ros.sim.tasks import DEFAULT_TASK, get_task


class JobError(LfdError):
    """A stage of the main job failed."""


@dataclass(frozen=True)
class JobConfig:
    """What the main job does; the defaults are the issue's main job."""

    out: Path = Path('out')
    robot: str = 'default'
    jvrc1_dir: str = ''
    count: int = 9
    inside: int = 10
    outside: int = 5
    seed: int = 2026
    # real-time factor of the simulation during the executions (no person is in the loop
    # then); the demonstrations run at real time (1.0), as a person teleoperates
    rtf: float = 3.0
    samples: Path = Path('bags/samples')
    hand: str = 'right'
    # the task demonstrated, learned and executed (lfd_ros.sim.tasks: its scene, teleoperator,
    # range and success criterion -- the learning never reads it)
    task: str = DEFAULT_TASK
    # where skills are cut: 'bocpd' (the segmenter's changepoints, what a person's recording
    # has); 'phases' cuts them at the demonstrations' ground-truth phases -- an evaluation
    # option (privileged information), labelled as such in the report. The segmentation is
    # scored against the ground truth in the report either way.
    segmentation: str = 'bocpd'
    # also reset the live segmenter at the recorder's start and stop; off: the segmenter
    # follows /lfd/recorder/status itself (its follow_recorder parameter, on by default)
    reset_segmenter: bool = False
    # start even when another lfd graph runs on this ROS_DOMAIN_ID (lfd_ros.domain); off: refuse
    allow_shared_domain: bool = False


@dataclass
class StageTimes:
    seconds: dict[str, float] = field(default_factory=dict)


class Progress:
    """Stage lines with elapsed times; a live status line when the terminal is interactive."""

    def __init__(self, stream: Any = sys.stdout) -> None:
        self.stream = stream
        self.tty = bool(getattr(stream, 'isatty', lambda: False)())
        self.t0 = time.monotonic()
        self.times = StageTimes()
        self._status = ''

    def line(self, text: str) -> None:
        if self.tty and self._status:
            self.stream.write('\r\033[K')
        elapsed = time.monotonic() - self.t0
        self.stream.write(f'[{elapsed:6.1f} s] {text}\n')
        self.stream.flush()
        self._status = ''

    def status(self, text: str) -> None:
        if self.tty:
            self.stream.write('\r\033[K  ' + text[:150])
            self.stream.flush()
            self._status = text

    @contextmanager
    def stage(self, name: str, title: str) -> Iterator[None]:
        self.line(f'== {title}')
        start = time.monotonic()
        try:
            yield
        finally:
            self.times.seconds[name] = time.monotonic() - start
            self.line(f'   {name} took {self.times.seconds[name]:.1f} s')


def planar_params(x: float, y: float, yaw: float, z: float) -> list[float]:
    return [x, y, z, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


class MainJob:
    """Runs the stages against real node processes; results go into :attr:`results`."""

    def __init__(self, config: JobConfig, progress: Progress | None = None) -> None:
        self.cfg = config
        self.out = config.out.resolve()
        self.progress = progress or Progress()
        self.bag_root = self.out / 'bags'
        self.spec = get_task(self.cfg.task)
        self.task_dir = self.bag_root / self.cfg.task
        self.log_dir = self.out / 'logs'
        self.results: dict[str, Any] = {'config': {
            'robot': config.robot, 'count': config.count, 'inside': config.inside,
            'outside': config.outside, 'seed': config.seed, 'rtf': config.rtf,
            'segmentation': config.segmentation},
            'task': config.task, 'task_description': self.spec.description}
        self.node: Node  # created in run(), after rclpy.init()
        self.episode: Episode | None = None
        self.graph: Graph | None = None
        self.live_events: list[dict[str, Any]] = []
        self.truth_live: dict[str, list[tuple[float, int, str]]] = {}
        self._current_demo = ''
        self._recording = False
        self.demo_outcomes: dict[str, dict[str, Any]] = {}
        self.bag_paths: dict[str, str] = {}
        self.world = LatestState()
        self.object_path: list[np.ndarray] = []
        self.reproductions: dict[str, np.ndarray] = {}
        self.recorded_bags: list[str] = []
        self.stream: tuple[str, ...] = ()   # the live stream's features (stream_features)

    # -- plumbing ------------------------------------------------------------------------------
    def _spin_until(self, predicate: Callable[[], Any], timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if self.graph is not None and (dead := self.graph.failed()) is not None:
                name, code = dead
                msg = f'node {name} died (exit {code}); log: {self.graph.logs[name]}'
                raise JobError(msg)
            if time.monotonic() > deadline:
                msg = f'timed out after {timeout:.0f} s waiting for {what}'
                raise JobError(msg)
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def _spin_for(self, seconds: float) -> None:
        """Process callbacks for ``seconds``, failing early if a node of the graph died."""
        end = time.monotonic() + seconds
        self._spin_until(lambda: time.monotonic() > end, seconds + 5, 'the spin')

    def _call(self, srv_type: Any, name: str, request: Any, timeout: float) -> Any:
        client = self.node.create_client(srv_type, name)
        try:
            self._spin_until(client.service_is_ready, 60.0, f'the service {name}')
            future = client.call_async(request)
            self._spin_until(future.done, timeout, f'the reply of {name}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def description(self) -> LaunchDescription:
        """``launch/graph.launch.yaml`` with this job's robot, folders and library."""
        robot = {'robot': self.cfg.robot}
        if self.cfg.jvrc1_dir:
            robot['jvrc1_dir'] = self.cfg.jvrc1_dir
        roots = [str(self.bag_root), str(self.cfg.samples.resolve())]
        return load_description(find_description('graph.launch.yaml'), overrides={
            'sim_bridge': {**robot, 'real_time_factor': 1.0, 'task': self.cfg.task},
            'recorder': {'bag_root': str(self.bag_root), 'robot': self.cfg.robot},
            'segmenter': {'bag_roots': roots},
            'feature_scorer': {'bag_roots': roots},
            'skill_server': {**robot, 'library': str(self.out / 'library.sqlite'),
                             'bag_roots': roots, 'segmentation': self.cfg.segmentation}})

    # -- stages --------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        self.out.mkdir(parents=True, exist_ok=True)
        if self.task_dir.exists() and any(self.task_dir.iterdir()):
            msg = f'{self.task_dir} already holds demonstrations: remove {self.out} or pick --out'
            raise JobError(msg)
        check_domain(allow_shared=self.cfg.allow_shared_domain, what='lfd demo',
                     nodes=[n.name for n in self.description().nodes])
        rclpy.init()
        self.node = Node('lfd_main_job')
        self.graph = Graph(self.description(), self.log_dir, say=lambda s: None)
        try:
            with self.progress.stage('graph', 'starting the graph'):
                self.graph.start()
                self._subscribe()
                self._initial_selection()
            with self.progress.stage('demonstrations',
                                     f'{self.cfg.count} teleoperated demonstrations '
                                     '(scripted teleoperator, recorder, live segmenter)'):
                self.demonstrate()
            with self.progress.stage('features', 'scoring the features (DTW + correlation)'):
                self.score()
            with self.progress.stage('segmentation', 'segmenting the demonstrations (BOCPDMS)'):
                self.segment()
            with self.progress.stage('learning', 'learning the task (DMP skills)'):
                self.learn()
                self.reproduce()
            with self.progress.stage('execution', 'executing for new object and goal poses '
                                     f'(simulation at {self.cfg.rtf:g} x real time)'):
                self.set_real_time_factor(self.cfg.rtf)
                self._subscribe_state()
                self.execute_all()
        finally:
            codes = self.graph.stop()
            self.results['node_exit_codes'] = codes
            self.node.destroy_node()
            rclpy.try_shutdown()
        self.results['stage_seconds'] = dict(self.progress.times.seconds)
        return self.results

    def set_real_time_factor(self, value: float) -> None:
        """Set the simulation's ``real_time_factor`` at run time (0: as fast as it can)."""
        from rcl_interfaces.msg import Parameter as ParameterMsg
        from rcl_interfaces.msg import ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        req = SetParameters.Request(parameters=[conv.double_parameter(
            'real_time_factor', value, ParameterMsg, ParameterValue,
            ParameterType.PARAMETER_DOUBLE)])
        reply = self._call(SetParameters, '/sim_bridge/set_parameters', req, 30.0)
        if not reply.results or not reply.results[0].successful:
            reason = reply.results[0].reason if reply.results else 'no result'
            msg = f'the simulation refused real_time_factor {value:g}: {reason}'
            raise JobError(msg)

    def _subscribe(self) -> None:
        node = self.node
        node.create_subscription(ChangepointEvent, topics.CHANGEPOINTS, self.changepoint_callback,
                                 100)
        # the ground-truth phases: read to score the live segmentation, nothing else
        node.create_subscription(DemoPhase, topics.DEMO_PHASE, self.phase_callback, 100)
        node.create_subscription(RecorderStatus, topics.RECORDER_STATUS,
                                 self.recorder_callback, 100)
        node.create_subscription(DemoOutcome, topics.DEMO_OUTCOME, self.outcome_callback,
                                 latched_qos(100))
        self._reset_segmenter = node.create_client(Trigger, topics.SEGMENTER_RESET)

    def _subscribe_state(self) -> None:
        """The robot's and the stick's state, for judging executions. Subscribed only then:
        these topics stream at the simulation's rate, and during the demonstrations the
        2-core machine needs every cycle for the teleoperator, the simulation and the
        recorder (a starved teleoperator makes the hand stutter)."""
        node = self.node
        node.create_subscription(PoseStamped, topics.OBJECT_POSE, self.object_callback, 10)
        node.create_subscription(GripperState, topics.gripper_state(self.cfg.hand),
                                 self.gripper_callback, 10)

    def gripper_callback(self, msg: GripperState) -> None:
        self.world.set_gripper(self.cfg.hand, GripperSample(
            float(msg.opening), bool(msg.in_contact), float(msg.grip_force), float(msg.command)))
        if self.episode is not None and self.world.has_object():
            self.episode.observe(self.world)

    def object_callback(self, msg: PoseStamped) -> None:
        pose = conv.pose_to_array(msg.pose)
        self.world.set_object(pose)
        self.object_path.append(pose[:3])
        if self.episode is not None:
            self.episode.observe(self.world)

    def recorder_callback(self, msg: RecorderStatus) -> None:
        """A demonstration's boundaries: the recorder starting and stopping. The live segmenter
        is reset at both (what is pending becomes final at the stop; what streamed between two
        demonstrations is dropped at the start)."""
        if msg.recording and msg.demo_id and msg.bag_path:
            self.bag_paths[msg.demo_id] = msg.bag_path
        if bool(msg.recording) != self._recording:
            self._recording = bool(msg.recording)
            if msg.recording:
                self._current_demo = msg.demo_id
            if self.cfg.reset_segmenter and self._reset_segmenter.service_is_ready():
                self._reset_segmenter.call_async(Trigger.Request())

    def outcome_callback(self, msg: DemoOutcome) -> None:
        self.demo_outcomes[msg.demo_id] = conv.demo_outcome_record(msg)

    def changepoint_callback(self, msg: ChangepointEvent) -> None:
        # kept by time: the filter's last changepoints of a demonstration come at the reset,
        # when the next one has begun; score_live assigns each to the demonstration it is in
        self.live_events.append(conv.changepoint_record(msg))

    def phase_callback(self, msg: DemoPhase) -> None:
        """Ground truth, for scoring the live segmentation only."""
        self.truth_live.setdefault(msg.demo_id, []).append(
            (conv.stamp_to_sec(msg.header.stamp), int(msg.index), msg.phase))

    def _segmenter_param(self, name: str) -> Any:
        """The segmenter's parameter ``name`` in this job's launch description, else its
        default."""
        from lfd_ros.nodes.specs.segmenter import SegmenterParams

        for spec in self.description().nodes:
            if spec.name == 'segmenter' and name in spec.parameters:
                return spec.parameters[name]
        return getattr(SegmenterParams(), name)

    def stream_features(self, timeout: float = 10.0) -> tuple[str, ...]:
        """The features of the live segmenter's stream on the robot in use: one message of
        each sensor topic it subscribes to (its ``hands`` and ``wrench_sensors``), read as it
        reads them. A topic silent for ``timeout`` s has none (a warning line says so)."""
        from lfd_ros.core.features import message_features
        from lfd_ros.nodes.segmenter_live import sensor_topics

        wanted = sensor_topics(list(self._segmenter_param('hands')),
                               list(self._segmenter_param('wrench_sensors')))
        names: dict[str, list[str]] = {}

        def keeper(topic: str, msgtype: str) -> Callable[[Any], None]:
            def keep(msg: Any) -> None:
                names.setdefault(topic, message_features(topic, msgtype, msg)[0])
            return keep

        subs = [self.node.create_subscription(conv.import_message(mt), topic,
                                              keeper(topic, mt), 10)
                for topic, mt in wanted]
        end = time.monotonic() + timeout
        try:
            while len(names) < len(wanted) and time.monotonic() < end:
                self._spin_for(0.05)
        finally:
            for sub in subs:
                self.node.destroy_subscription(sub)
        silent = [topic for topic, _ in wanted if topic not in names]
        if silent:
            self.progress.line(f'   WARNING: no message in {timeout:g} s on {", ".join(silent)}'
                               ': the live stream has no features of them')
        return tuple(dict.fromkeys(n for topic, _ in wanted for n in names.get(topic, [])))

    def _sample_request(self, samples: Path) -> tuple[Any, str]:
        """The ScoreFeatures request for the sample demonstrations of ``samples``, and what it
        scores: the samples recorded on the robot in use when there are two or more; else all
        of them, selecting among the task-space features the robot in use streams when they
        were recorded on another robot (or an unknown one)."""
        from lfd_ros.io.bags import custom_data, find_bags

        bags = find_bags(samples)
        robots = [str(custom_data(b).get('robot', '')) for b in bags]
        mine = [str(b) for b, r in zip(bags, robots, strict=True) if r == self.cfg.robot]
        if len(mine) >= 2:
            return (ScoreFeatures.Request(bag_paths=mine, candidates=list(self.stream)),
                    f'{len(mine)} sample demonstrations of robot {self.cfg.robot!r}')
        recorded = samples_robot(robots)
        same = recorded == self.cfg.robot
        candidates = selection_candidates(self.stream, same_robot=same)
        note = (f'{len(bags)} sample demonstrations of robot {recorded or "unknown"!r}'
                + ('' if same else f', not of {self.cfg.robot!r}: selecting among the '
                   f'{len(candidates)} task-space features it streams'))
        return ScoreFeatures.Request(task_folder=str(samples), candidates=list(candidates)), note

    def _initial_selection(self) -> None:
        """Score the shipped sample demonstrations: the live segmenter's first selection, among
        the features of its stream on the robot in use (:meth:`_sample_request`)."""
        samples = self.cfg.samples.resolve() / self.cfg.task
        sim = self.node.create_client(ResetSim, topics.SIM_RESET)
        self._spin_until(sim.service_is_ready, 120, 'the simulation')
        self.node.destroy_client(sim)
        self.stream = self.stream_features()
        self.results['stream_features'] = list(self.stream)
        self.results['initial_selection'] = []
        if not samples.is_dir():
            self.progress.line(f'   no sample bags in {samples}: the live segmenter waits for '
                               'the first selection')
            return
        request, what = self._sample_request(samples)
        self.progress.line(f'   live selection from {what}')
        reply = self._call(ScoreFeatures, topics.SCORE_FEATURES, request, 300.0)
        if not reply.success and request.candidates and 'candidates' in reply.message:
            self.progress.line(f'   WARNING: no live selection from the samples: '
                               f'{reply.message}')
            return
        if not reply.success:
            msg = f'scoring the sample demonstrations failed: {reply.message}'
            raise JobError(msg)
        for warning in reply.warnings:
            if 'not candidates' in warning:
                self.progress.line(f'   WARNING: {warning}')
        self.results['initial_selection'] = list(reply.selection.features)
        self.results['initial_selection_warnings'] = list(reply.warnings)
        self.progress.line(f'   live selection from the samples: '
                           f'{", ".join(reply.selection.features)}')
        self._check_stream(reply.selection.features, 'the live selection from the samples')

    def _check_stream(self, features: Any, what: str) -> None:
        """A warning line when ``features`` name some the live stream does not have."""
        warning = absent_warning(list(features), self.stream, what) if self.stream else ''
        if warning:
            self.progress.line(f'   {warning}')
            self.results.setdefault('stream_warnings', []).append(warning)

    def demonstrate(self) -> None:
        log = self.log_dir / 'teleop_demonstrator.log'
        params = {'robot': self.cfg.robot, 'count': self.cfg.count, 'seed': self.cfg.seed,
                  'task': self.cfg.task, 'recorder': 'always'}
        if self.cfg.jvrc1_dir:
            params['jvrc1_dir'] = self.cfg.jvrc1_dir
        spec = NodeSpec('teleop_demonstrator', (sys.executable, '-m',
                                                'lfd_ros.nodes.teleop_demonstrator'), params)
        with log.open('wb') as fh:
            proc = subprocess.Popen(spec.argv(), stdout=fh, stderr=subprocess.STDOUT,
                                    env=dict(os.environ, PYTHONUNBUFFERED='1'))
        shown = 0
        timeout = 120.0 * self.cfg.count + 60
        deadline = time.monotonic() + timeout
        try:
            while proc.poll() is None:
                if time.monotonic() > deadline:
                    msg = f'the demonstrations took over {timeout:.0f} s; log: {log}'
                    raise JobError(msg)
                self._spin_for(0.2)
                shown = self._show_outcomes(shown)
                self.progress.status(f'demonstration {self._current_demo or "-"}: '
                                     f'{len(self.demo_outcomes)}/{self.cfg.count} done, '
                                     f'{len(self.live_events)} live changepoints')
        finally:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(10)
        # the outcomes (transient local) and the bags' paths may still be on their way
        end = time.monotonic() + 10.0
        while time.monotonic() < end and not (
                len(self.demo_outcomes) >= self.cfg.count
                and all(d in self.bag_paths for d in self.demo_outcomes)):
            self._spin_for(0.1)
        self._show_outcomes(shown)
        outcomes = [{**o, 'bag_path': self.bag_paths.get(d, '')}
                    for d, o in self.demo_outcomes.items()]
        if len(outcomes) < self.cfg.count:
            msg = (f'teleop_demonstrator exited (code {proc.returncode}) after {len(outcomes)} '
                   f'of {self.cfg.count} demonstration outcomes on {topics.DEMO_OUTCOME}; '
                   f'log: {log}')
            raise JobError(msg)
        self._spin_for(1.0)  # the last live changepoints of the segmenter (reset at the stop)
        self.results['demonstrations'] = outcomes
        # skills are learned from every recorded demonstration, as from a person's: the
        # teleoperator's outcome (/lfd/demo_outcome) is only reported, never used to choose
        self.recorded_bags = [str(o['bag_path']) for o in outcomes if o.get('bag_path')]
        if len(self.recorded_bags) < 2:
            msg = (f'only {len(self.recorded_bags)} of {len(outcomes)} demonstrations have a '
                   'recorded bag; scoring and learning need at least 2')
            raise JobError(msg)

    def _show_outcomes(self, shown: int) -> int:
        """Print the demonstration outcomes received since the first ``shown``."""
        records = list(self.demo_outcomes.values())
        for rec in records[shown:]:
            mark = 'ok  ' if rec['success'] else 'FAIL'
            self.progress.line(f'   {mark} demonstration {rec["demo_id"]}: {rec["message"]}')
        return len(records)

    def score(self) -> None:
        # among the live stream's features: the selection goes to the live segmenter too
        reply = self._call(ScoreFeatures, topics.SCORE_FEATURES, ScoreFeatures.Request(
            bag_paths=self.recorded_bags, candidates=list(self.stream)), 600.0)
        if not reply.success:
            msg = f'feature scoring failed: {reply.message}'
            raise JobError(msg)
        self.results['features'] = {
            'selected': list(reply.selection.features), 'method': reply.selection.method,
            'warnings': list(reply.warnings),
            'ranking': [{'name': s.name, 'correlation': s.correlation,
                         'dtw_distance': s.dtw_distance, 'weighted_score': s.weighted_score,
                         'p_value': s.p_value, 'constant': s.constant, 'selected': s.selected}
                        for s in reply.scores]}
        self.progress.line(f'   selected: {", ".join(reply.selection.features)}')
        self._check_stream(reply.selection.features, 'the selection of the demonstrations')
        # the segmenter and skill server take the selection from the transient-local topic
        got: list[FeatureSelection] = []
        qos = latched_qos()
        sub = self.node.create_subscription(FeatureSelection, topics.FEATURE_SELECTION,
                                            got.append, qos)
        self._spin_until(lambda: got and list(got[-1].features) == list(
            reply.selection.features), 20, 'the published selection')
        self.node.destroy_subscription(sub)

    def segment(self) -> None:
        from lfd_ros.io.bags import find_bags

        per_bag = []
        for bag in find_bags(self.task_dir):
            reply = self._call(SegmentBag, topics.SEGMENT_BAG, SegmentBag.Request(
                bag_path=str(bag), preprocess=True), 600.0)
            if not reply.success:
                msg = f'segmenting {bag.name} failed: {reply.message}'
                raise JobError(msg)
            per_bag.append({'bag': bag.name, 'f1': reply.f1, 'covering': reply.covering,
                            'has_ground_truth': reply.has_ground_truth,
                            'changepoints': [int(c.sample_index) for c in reply.changepoints],
                            'segments': [s.label for s in reply.segments]})
            self.progress.status(f'{bag.name}: F1 {reply.f1:.3f} covering {reply.covering:.3f}')
        self.results['segmentation'] = {'offline': per_bag,
                                        'live': self.score_live(source='sensory'),
                                        'live_detector': self.score_live(source='detector')}
        f1 = [b['f1'] for b in per_bag if b['has_ground_truth']]
        cov = [b['covering'] for b in per_bag if b['has_ground_truth']]
        if f1:
            self.progress.line(f'   offline: mean F1 {np.mean(f1):.3f}, mean covering '
                               f'{np.mean(cov):.3f} over {len(f1)} demonstrations')
        for key, what in (('live', 'live, filtered'), ('live_detector', 'live, detector')):
            live = self.results['segmentation'][key]
            if live['demos']:
                self.progress.line(f'   {what + ":":17s} mean F1 {live["mean_f1"]:.3f}, mean '
                                   f'covering {live["mean_covering"]:.3f}, median delay '
                                   f'{live["median_delay_s"]:.2f} s')

    def score_live(self, rate: float = 100.0, margin_s: float = 0.25,
                   source: str = 'sensory') -> dict[str, Any]:
        """F1 and covering of the live changepoints of ``source`` ('sensory': final, after the
        live sensory filter; 'detector': the raw detections) against the live phases."""
        from lfd_ros.core.metrics import covering, f_measure

        demos = []
        starts = sorted(truth[0][0] for truth in self.truth_live.values() if truth)
        for demo_id, truth in self.truth_live.items():
            if len(truth) < 2:
                continue
            t0 = truth[0][0]
            # the demonstration's window: up to the next one's start (the recording goes on
            # after the last phase begins, as the bag does), not to its last phase's start
            later = [t for t in starts if t > t0]
            t_stop = later[0] if later else float('inf')
            true_cps = sorted({round((t - t0) * rate) for t, _i, _p in truth[1:]})
            mine = [c for c in self.live_events if c['source'] == source and
                    t0 < c['t'] < t_stop]
            cps = sorted({round((c['t'] - t0) * rate) for c in mine})
            t_last = max([truth[-1][0]] + [c['t'] for c in mine])
            n = round((t_last - t0) * rate) + round(margin_s * rate) + 1
            delays = [c['delay_samples'] / rate for c in mine]
            demos.append({'demo_id': demo_id, 'true': true_cps, 'detected': cps,
                          'f1': f_measure({0: true_cps}, cps, margin=round(margin_s * rate)),
                          'covering': covering({0: true_cps}, cps, n),
                          'median_delay_s': float(np.median(delays)) if delays else float('nan')})
        return {'demos': demos,
                'mean_f1': float(np.mean([d['f1'] for d in demos])) if demos else float('nan'),
                'mean_covering': float(np.mean([d['covering'] for d in demos])) if demos
                else float('nan'),
                'median_delay_s': float(np.nanmedian([d['median_delay_s'] for d in demos]))
                if demos else float('nan')}

    def learn(self) -> None:
        """Learn the task from the recorded bags; a bag the learner refuses by name (e.g. no
        object moved in it) is left out and the rest learned, as a person would do."""
        bags = list(self.recorded_bags)
        left_out: list[dict[str, str]] = []
        while True:
            reply = self._call(LearnTask, topics.LEARN_TASK,
                               LearnTask.Request(task=self.cfg.task, bag_paths=bags), 900.0)
            named = [b for b in bags if Path(b).name in reply.message]
            if reply.success or len(named) != 1 or len(bags) <= 2:
                break
            left_out.append({'bag': named[0], 'reason': reply.message})
            self.progress.line(f'   left out {Path(named[0]).name}: {reply.message}')
            bags.remove(named[0])
        self.results['learning_left_out'] = left_out
        if not reply.success:
            msg = f'learning failed: {reply.message}'
            raise JobError(msg)
        desc = reply.task_description
        self.results['learning'] = {'skills': [
            {'name': s.name, 'space': s.space, 'frame': s.frame, 'duration': s.duration,
             'gripper_start': s.gripper_start, 'gripper_end': s.gripper_end,
             'n_demonstrations': s.n_demonstrations} for s in desc.skills],
            'features': list(desc.features)}
        self.progress.line(f'   {len(desc.skills)} skills: '
                           + ', '.join(s.name.rsplit('/', 1)[-1] for s in desc.skills))

    def reproduce(self) -> None:
        """Plan the learned task for each demonstration's poses; compare with its hand path."""
        from lfd_ros.io.bags import custom_data, find_bags
        from lfd_ros.io.demos import load_demonstration

        errors, pct = [], []
        self.reproductions = {}
        cols = [f'{self.cfg.hand}_hand/position_{a}' for a in 'xyz']
        for bag in find_bags(self.task_dir):
            params = custom_data(bag).get('parameters', {})
            if 'object_pose' not in params or 'goal_pose' not in params:
                continue
            req = PlanSkill.Request(task=self.cfg.task, use_parameters=True, dt=0.01)
            req.parameters = conv.task_parameters(params['object_pose'], params['goal_pose'],
                                                  type(req.parameters))
            reply = self._call(PlanSkill, topics.PLAN_SKILL, req, 120.0)
            if not reply.success or not reply.cartesian_path.poses:
                self.progress.line(f'   plan for {bag.name} failed: {reply.message}')
                continue
            t, xyz = conv.path_to_arrays(reply.cartesian_path)
            demo = load_demonstration(bag)
            if not all(demo.has(c) for c in cols):
                continue
            ref = np.column_stack([demo.column(c) for c in cols])
            self.reproductions[demo.name] = np.column_stack([t - t[0], xyz])
            # path error, independent of timing (the demonstrations hesitate, the plan does not)
            err = path_distance(xyz, ref)
            span = float(np.max(np.ptp(ref, axis=0))) or 1.0
            errors.append(err)
            pct.append(100.0 * err / span)
        self.results['reproduction'] = {
            'median_error_m': float(np.median(errors)) if errors else float('nan'),
            'median_error_pct': float(np.median(pct)) if pct else float('nan'),
            'per_demo_error_m': errors}
        if errors:
            self.progress.line(f'   reproduction of the demonstrations: median hand error '
                               f'{1000 * np.median(errors):.1f} mm ({np.median(pct):.1f} % of '
                               'the range)')

    def execution_poses(self) -> list[dict[str, Any]]:
        from lfd_ros.sim.robots import load_robot

        scene = self.spec.scene(load_robot(self.cfg.robot, jvrc1_dir=self.cfg.jvrc1_dir or None))
        inside = self.spec.random_configs(scene, self.cfg.inside, seed=self.cfg.seed)
        outside = self.spec.outside_configs(scene, self.cfg.outside, seed=self.cfg.seed + 1)
        return ([{'kind': 'inside', **c.parameters()} for c in inside]
                + [{'kind': 'outside', **c.parameters()} for c in outside])

    def execute_all(self) -> None:
        runs = []
        for i, params in enumerate(self.execution_poses()):
            outcome = self.execute_one(params)
            runs.append({**params, **outcome})
            mark = 'ok  ' if outcome['success'] else 'FAIL'
            self.progress.line(f'   {mark} execution {i} ({params["kind"]}): {outcome["message"]}')
        # success: the stick's outcome and the skill server's judgement both; each beside it
        self.results['execution'] = {
            'runs': runs,
            'success_inside': success_fraction([r['success'] for r in runs
                                                if r['kind'] == 'inside']),
            'success_outside': success_fraction([r['success'] for r in runs
                                                 if r['kind'] == 'outside']),
            'judged_inside': success_fraction([r.get('execution', {}).get('success', False)
                                               for r in runs if r['kind'] == 'inside']),
            'judged_outside': success_fraction([r.get('execution', {}).get('success', False)
                                                for r in runs if r['kind'] == 'outside'])}

    def execute_one(self, params: dict[str, Any]) -> dict[str, Any]:
        from lfd_ros.sim.robots import load_robot
        from lfd_ros.sim.task import TaskConfig

        req = ResetSim.Request(ready=True)
        req.parameters = conv.task_parameters(params['object_pose'], params['goal_pose'],
                                              type(req.parameters))
        reply = self._call(ResetSim, topics.SIM_RESET, req, 60.0)
        if not reply.success:
            return {'success': False, 'message': f'reset failed: {reply.message}'}
        self.episode = None
        self.world.clear_object()
        self._spin_until(self.world.has_object, 30, 'the object pose')
        self.object_path = []
        rest_z = self.spec.scene(load_robot(self.cfg.robot, jvrc1_dir=self.cfg.jvrc1_dir
                                            or None)).rest_z
        episode = Episode(hand=self.cfg.hand, rest_z=rest_z, monitor=self.spec.make_monitor)
        episode.initialize(self.world, TaskConfig('execution', tuple(params['object_pose']),
                                                  tuple(params['goal_pose']), 0))
        self.episode = episode          # the stick and gripper callbacks feed it from here
        goal = ExecuteTask.Goal(task=self.cfg.task, duration_scale=1.0)
        goal.parameters = req.parameters
        client = ActionClient(self.node, ExecuteTask, topics.EXECUTE_TASK)
        try:
            self._spin_until(client.server_is_ready, 30, 'the execute action')
            handle_future = client.send_goal_async(goal)
            self._spin_until(handle_future.done, 30, 'the goal to be accepted')
            handle = handle_future.result()
            if not handle.accepted:
                return {'success': False, 'message': 'goal rejected'}
            result_future = handle.get_result_async()
            self._spin_until(result_future.done, 180, 'the execution')
            result = result_future.result().result
        finally:
            client.destroy()
        self._spin_for(0.5)
        self.episode = None
        out = episode.outcome()
        record = {**out.as_dict(), 'execution': conv.execution_record(result),
                  'object_path': np.array(self.object_path)[::10].tolist()}
        if not result.success:
            # the skill server's judgement: a skill missed its planned end or its gripper
            # state (or nothing moved: refused); the task's outcome is reported beside it
            record['success'] = False
            record['message'] = f'execution failed: {result.message}; the object: {out.message}'
        return record


def path_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric mean closest-point distance between two 3-D paths (m)."""
    from scipy.spatial import cKDTree

    return 0.5 * float(np.mean(cKDTree(b).query(a)[0]) + np.mean(cKDTree(a).query(b)[0]))


def success_fraction(values: list[bool]) -> float:
    """The fraction of ``values`` that are true (NaN for none: no runs of that kind)."""
    return float(np.mean(values)) if values else float('nan')
