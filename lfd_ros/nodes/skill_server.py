"""``skill_server``: learns DMP skills from demonstration bags, keeps the library, recognizes,
plans and executes tasks.

Services (lfd_msgs): ``/lfd/learn_task`` (LearnTask: bags or a folder inside ``bag_roots`` ->
learned task), ``/lfd/list_skills`` (ListSkills), ``/lfd/plan_skill`` (PlanSkill: a skill or a
task -> JointTrajectory + nav_msgs/Path), ``/lfd/recognize_task`` (RecognizeTask: a bag or a
live window). Action ``/lfd/execute_task`` (ExecuteTask): plans every skill of the task for the
given (or the current) object and goal poses, sends each JointTrajectory on
``trajectory_topic`` (default ``/lfd/joint_trajectory``), reports the current skill, DMP phase
and progress, is cancellable (the arm then holds its position), and re-plans the running skill
with goal switching when the object pose topic moves by more than ``switch_threshold``.

Parameters: :class:`lfd_ros.nodes.specs.skill_server.SkillServerParams` (their table is in the
README, generated from it); ``execution_enabled`` ('auto': executions only while a ``sim_bridge``
is in the graph, i.e. in simulation; true / false: an operator's decision) is settable at run
time.

Node faults (issue 14): the server watches ``robot_node``'s heartbeat
(:mod:`lfd_ros.nodes.heartbeat`); the robot is *gone* when its heartbeat ran out (the node died,
SIGKILL too) and no joint state came for ``ROBOT_SILENT_S`` (0.4 s): a heartbeat alone can run
out under CPU starvation while the node lives (seen on a loaded 2-core machine, mostly back
within 0.3 s), its joint states (500 Hz) then mostly still come. An execution in progress whose
robot is gone is aborted within about a second of the death (0.8-1.0 s measured: the 0.5 s
lease, one 50 ms poll, the result's way back) with a message naming the node, and no execution
starts until it is back (a respawned node).

Boundary and safety (issue 14): every request is validated first (lfd_ros.core.validation; the
limits are in msg_defs/), an unexpected error is answered as success=false naming it; the e-stop
``/lfd/estop`` (std_msgs/Bool, transient local) refuses executions and stops a running one (the
arm is held by the controller); every plan (PlanSkill, ExecuteTask, re-plans, goal switches) is
checked against the robot config's ``safety`` workspace box and ``max_hand_speed``
(lfd_ros.core.safety); ExecuteTask plans in a worker thread so a cancel is honoured while
planning.

Learning and recognition use the feature selection: the latest ``/lfd/feature_selection``
(transient local, from the feature scorer) of the task, unless the LearnTask request names
features; it decides which hand the task is about (unless ``hand`` is set), which features the
segments are matched on, and the recognition templates (stored with the task; a RecognizeTask
window is compared on each task's own features).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose, PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from lfd_msgs.action import ExecuteTask
from lfd_msgs.msg import FeatureSelection, SkillDescription, TaskDescription
from lfd_msgs.srv import LearnTask, ListSkills, PlanSkill, RecognizeTask

from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.core.skills.frames import frame_parameter
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.planner import SkillPlan, TaskPlanner
from lfd_ros.core.skills.recognition import TaskRecognizer
from lfd_ros.core.skills.task import Task
from lfd_ros.errors import LfdError
from lfd_ros.io.paths import resolve_in_roots
from lfd_ros.io.skill_store import SkillStore
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.specs.skill_server import SkillServerParams

#: s an auto-enabled execution waits for a sim_bridge to be discovered before it is refused
SIM_DISCOVERY_S = 5.0
#: the robot's state streams: the latest sample (best effort, depth 1)
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
#: s a state stream read while unsubscribed (after the ``state_idle_timeout``) waits for its
#: first sample
FIRST_SAMPLE_S = 0.5


RequestError = val.RequestError     # a request the skill server refuses (the message says why)
ROBOT_SILENT_S = 0.4    # s without a joint state that confirm a lost robot heartbeat
_log_error = lambda node: node.get_logger().error  # noqa: E731 - unexpected errors, logged


def pose_is_set(pose: Pose) -> bool:
    """False for the default Pose (origin, identity or zero quaternion): "not given"."""
    q = pose.orientation
    at_origin = pose.position.x == pose.position.y == pose.position.z == 0.0
    return not (at_origin and q.x == q.y == q.z == 0.0 and q.w in (0.0, 1.0))


def task_description(task: Task | Any, stamp: Time) -> TaskDescription:
    msg = TaskDescription(name=task.name, robot=task.robot, features=list(task.features),
                          n_demonstrations=int(task.n_demonstrations))
    sec = float(task.learned_at)
    msg.learned_at = Time(sec=int(sec), nanosec=int((sec % 1) * 1e9))
    for s in task.skills:
        meta = s if isinstance(s, dict) else s.meta()
        msg.skills.append(SkillDescription(
            name=meta['name'], task=meta['task'], index=int(meta['index']), space=meta['space'],
            dimensions=list(meta['dimensions']), frame=meta['frame'],
            n_basis=int(meta['n_basis']), duration=float(meta['duration']),
            gripper_start=float(meta['gripper_start']), gripper_end=float(meta['gripper_end']),
            n_demonstrations=int(task.n_demonstrations)))
    return msg


class SkillServerNode(Node):
    """Thin ROS wrapper of lfd_ros.core.skills and lfd_ros.io.skill_store."""

    def __init__(self) -> None:
        super().__init__('skill_server')
        self.params = p = params.declare(self, SkillServerParams,
                                         on_change=self._on_params)
        self.segmentation = p.segmentation
        self.object_topics = [t for t in p.object_topics if t]   # checked by the spec
        self.annotation_tolerance = p.annotation_tolerance
        self.learn_hand = p.hand or None                # None: the data says which hand
        self.n_basis = p.n_basis
        self.rate = p.rate
        self.threshold = p.recognition_threshold
        self.switch_threshold = p.switch_threshold
        self.include_gripper = p.include_gripper
        self.roots = [Path(r).resolve() for r in p.bag_roots if r]
        self.store = SkillStore(p.library)
        from lfd_ros.sim.description import robot_kinematics
        from lfd_ros.sim.robots import load_robot
        self.robot = load_robot(p.robot)
        from lfd_ros.core.safety import SafetyLimits
        self.safety = SafetyLimits.from_config(self.robot.safety)
        self.hand = p.hand or self.robot.grasp_hand
        if self.hand not in self.robot.arms:
            raise params.ParameterError(f"parameter 'hand': expected one of the robot's arms "
                                        f'{sorted(self.robot.arms)}, got {self.hand!r}')
        # model and limits: the robot_description parameter (a URDF), else the robot's model
        # until a URDF arrives on /robot_description (description_callback)
        urdf = p.robot_description
        self.kin = robot_kinematics(self.robot, urdf=urdf or None)
        self._plan_dt = p.dt
        self.planner = TaskPlanner(self.kin, hand=self.hand, joints=self.robot.arms[self.hand],
                                   dt=self._plan_dt)
        if urdf:
            self.get_logger().info(f'model and limits from the robot_description parameter '
                                   f'({self.kin.nq} joints)')
        else:
            self._description_subscription()
        self._lock = threading.Lock()
        self.stopping = threading.Event()     # set by main() on SIGINT/SIGTERM
        self._joints: dict[str, float] = {}
        # the robot's state streams at up to 1 kHz, and the server reads it only to plan and
        # execute: a stream is subscribed when it is first read (waiting up to FIRST_SAMPLE_S
        # for its first sample) and released after state_idle_timeout unread,
        # so an idle server costs the robot's driver no reader; while subscribed, a depth-1
        # subscription on a helper node that no executor spins keeps the latest sample, taken
        # when read (no per-message cost in this process: DDS overwrites)
        self._raw: dict[str, bytes] = {}
        self._fresh: dict[str, float] = {}      # monotonic time a new sample was taken
        self._decoded: dict[str, Any] = {}
        self._state_lock = threading.Lock()
        self._state_node = rclpy.create_node(
            f'_{self.get_name()}_state', context=self.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        group = ReentrantCallbackGroup()
        self.traj_pub = self.create_publisher(JointTrajectory, p.trajectory_topic, 10)
        self._streams: dict[str, tuple[Any, str]] = {
            key: (cls, self.resolve_topic_name(topic))
            for key, cls, topic in (('joints', JointState, topics.JOINT_STATES),
                                    ('object', PoseStamped, topics.OBJECT_POSE),
                                    ('goal', PoseStamped, topics.GOAL_POSE))}
        self._state_subs: dict[str, Any] = {}       # the streams subscribed now, + the e-stop
        self._used: dict[str, float] = {}           # monotonic time each stream was last read
        self.state_idle_timeout = p.state_idle_timeout
        self.create_timer(min(5.0, p.state_idle_timeout / 4), self._release_idle_streams)
        # sim time, read on demand: with use_sim_time the latest /clock is taken when the time
        # is read (a depth-1 subscription like the state's) instead of a TimeSource handling
        # every /clock message (100 Hz: ~9 % of a core idle); the node's own clock stays wall
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        if self.sim_time:
            from rclpy.parameter import Parameter
            from rosgraph_msgs.msg import Clock
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self._clock_type = Clock
            self._streams['clock'] = (Clock, self.resolve_topic_name(topics.CLOCK))
        # the feature selection of each task (transient local: the latest one of the scorer)
        self.selections: dict[str, tuple[str, ...]] = {}
        self.create_subscription(
            FeatureSelection, topics.FEATURE_SELECTION, self.selection_callback,
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       reliability=ReliabilityPolicy.RELIABLE), callback_group=group)
        self.create_service(LearnTask, topics.LEARN_TASK, self.learn_callback,
                            callback_group=group)
        self.create_service(ListSkills, topics.LIST_SKILLS, self.list_callback,
                            callback_group=group)
        self.create_service(PlanSkill, topics.PLAN_SKILL, self.plan_callback,
                            callback_group=group)
        self.create_service(RecognizeTask, topics.RECOGNIZE_TASK, self.recognize_callback,
                            callback_group=group)
        self._action = ActionServer(self, ExecuteTask, topics.EXECUTE_TASK,
                                    execute_callback=self.execute_callback,
                                    goal_callback=self.goal_callback,
                                    cancel_callback=self.cancel_callback, callback_group=group)
        self._subscribe_execution_state(group)
        self._watch_robot_node(group)
        problems = self.store.problems()
        for line in problems:
            self.get_logger().warning(f'skill library: {line}')
        self.get_logger().info(f'skill library {self.store.path}: '
                               f'{len(self.store.task_names())} task(s); robot '
                               f'{self.robot.name}, {self.hand} hand')
        # the DMP rollout's filter (scipy.signal: 0.6 s of CPU to import) loads in the
        # background once the node is up, not in its start-up (a respawn is ready sooner)
        import importlib
        threading.Thread(target=importlib.import_module, args=('scipy.signal',),
                         name='warm_imports', daemon=True).start()

    # ------------------------------------------------------------------ topics
    def _description_subscription(self) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import String

        from lfd_ros.sim.description import ROBOT_DESCRIPTION_TOPIC
        self.create_subscription(String, ROBOT_DESCRIPTION_TOPIC, self.description_callback,
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def description_callback(self, msg: Any) -> None:
        """A URDF on /robot_description: plan with its model and limits from now on."""
        from lfd_ros.sim.description import robot_kinematics
        try:
            kin = robot_kinematics(self.robot, urdf=msg.data)
            planner = TaskPlanner(kin, hand=self.hand, joints=self.robot.arms[self.hand],
                                  dt=self._plan_dt)
        except (LfdError, ValueError) as err:
            self.get_logger().error(f'ignoring /robot_description: {err}')
            return
        with self._lock:
            self.kin, self.planner = kin, planner
        self.get_logger().info(f'model and limits from /robot_description ({kin.nq} joints)')

    def planner_for(self, hand: str) -> TaskPlanner:
        """The planner of ``hand`` (the hand the learned skills drive; the ``hand`` parameter
        only names the default)."""
        with self._lock:
            base = self.planner
        if not hand or hand == base.hand:
            return base
        if hand not in self.robot.arms:
            raise RequestError(f'the skills drive the {hand} hand; the robot '
                               f'{self.robot.name} has {sorted(self.robot.arms)}')
        key = (hand, id(base.kin))
        planners = self.__dict__.setdefault('_planners', {})
        if key not in planners:
            planners[key] = TaskPlanner(base.kin, hand=hand, joints=self.robot.arms[hand],
                                        dt=self._plan_dt)
        return planners[key]

    def gripper_key(self, hand: str) -> str:
        """The state stream of ``hand``'s GripperState (subscribed on first use)."""
        if hand == self.hand:
            return 'gripper'
        key = f'gripper_{hand}'
        if key not in self._streams:
            from lfd_msgs.msg import GripperState
            self._streams[key] = (GripperState,
                                  self.resolve_topic_name(topics.gripper_state(hand)))
        return key

    def _take(self, key: str) -> None:
        """Take the pending sample of stream ``key`` (raw; when it came: ``_fresh``); a
        stream not subscribed now is subscribed, and its first sample awaited for up to
        ``FIRST_SAMPLE_S`` (discovery and one period of the publisher)."""
        now = time.monotonic()
        with self._state_lock:
            sub = self._state_subs.get(key)
            fresh = sub is None
            if fresh:
                cls, topic = self._streams[key]
                # the latest sample only: best effort, so that a sample lost while this
                # process was starved does not hold the later ones back until it is repaired
                sub = self._state_node.create_subscription(cls, topic, lambda *_: None,
                                                           LATEST_QOS, raw=True)
                self._state_subs[key] = sub
            self._used[key] = now
            if self._drain(key, sub) or not fresh:
                return
        while time.monotonic() - now < FIRST_SAMPLE_S and not self.stopping.is_set():
            time.sleep(0.005)
            with self._state_lock:
                if self._state_subs.get(key) is not sub or self._drain(key, sub):
                    return

    def _drain(self, key: str, sub: Any) -> bool:
        """Take every pending sample of ``sub`` into stream ``key``; whether one came."""
        got = False
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return got
            self._raw[key] = taken[0]
            self._fresh[key] = time.monotonic()
            got = True

    def _release_idle_streams(self) -> None:
        """Unsubscribe the state streams not read for ``state_idle_timeout`` (their samples
        go: a stream read again is taken fresh)."""
        now = time.monotonic()
        with self._state_lock:
            for key in [k for k in self._state_subs if k in self._streams]:
                if now - self._used.get(key, now) > self.state_idle_timeout:
                    self._state_node.destroy_subscription(self._state_subs.pop(key))
                    for cache in (self._raw, self._fresh, self._decoded):
                        cache.pop(key, None)
                    if key == 'joints':
                        self._joints.clear()

    def _latest(self, key: str, cls: Any) -> Any:
        """The latest message of stream ``key``, deserialized once (None before the first)."""
        self._take(key)
        data = self._raw.get(key)
        if data is None:
            return None
        cached = self._decoded.get(key)
        if cached is not None and cached[0] is data:
            return cached[1]
        msg = deserialize_message(data, cls)
        self._decoded[key] = (data, msg)
        return msg

    @property
    def _joint_state(self) -> dict[str, float]:
        """Measured joint positions (the latest message merged into those seen before)."""
        msg = self._latest('joints', JointState)
        if msg is not None:
            names, pos, _, _ = conv.joint_state_to_arrays(msg)
            self._joints.update({n: float(v) for n, v in zip(names, pos, strict=False)
                                 if np.isfinite(v)})
        return self._joints

    @property
    def _object_pose(self) -> np.ndarray | None:
        msg = self._latest('object', PoseStamped)
        return None if msg is None else conv.pose_to_array(msg.pose)

    @property
    def _goal_pose(self) -> np.ndarray | None:
        msg = self._latest('goal', PoseStamped)
        return None if msg is None else conv.pose_to_array(msg.pose)

    # ------------------------------------------------------------------ helpers
    def now_ns(self) -> int:
        """The time (ns): the latest /clock with ``use_sim_time`` (0 before the first, as ROS
        time before any /clock), else the node's wall clock."""
        if not self.sim_time:
            return int(self.get_clock().now().nanoseconds)
        msg = self._latest('clock', self._clock_type)
        return 0 if msg is None else int(msg.clock.sec) * 10**9 + int(msg.clock.nanosec)

    def now_msg(self) -> Time:
        ns = self.now_ns()
        return Time(sec=ns // 10**9, nanosec=ns % 10**9)

    def current_q(self) -> np.ndarray:
        """Measured configuration; the robot's home for joints not (yet) measured."""
        q = np.zeros(len(self.kin.joint_names))
        with self._lock:
            state = dict(self._joint_state)
        for i, n in enumerate(self.kin.joint_names):
            q[i] = state.get(n, self.robot.home.get(n, 0.0))
        return q

    def start_q(self, start: JointState) -> np.ndarray:
        if not start.name and not start.position:
            return self.current_q()
        val.check_count(len(start.name), 'start_state names', val.TRAJECTORY_JOINTS_MAX)
        if len(start.name) != len(start.position):
            raise RequestError(f'start_state has {len(start.name)} names but '
                               f'{len(start.position)} positions')
        unknown = [n for n in start.name if n not in self.kin.joint_names]
        if unknown:
            raise RequestError(f'start_state names joints the robot lacks: {unknown[:5]}')
        q = self.current_q()
        for n, v in zip(start.name, start.position, strict=False):
            if not np.isfinite(v):
                raise RequestError(f'start_state position of {n} is not finite')
            q[self.kin.joint_names.index(n)] = float(v)
        return q

    def parameters(self, msg: Any, *, use_current: bool = False) -> dict[str, list[float]]:
        params: dict[str, list[float]] = {}
        for key, pose in (('object_pose', msg.object_pose), ('goal_pose', msg.goal_pose)):
            if pose_is_set(pose):
                arr = conv.pose_to_array(pose)
                if not np.all(np.isfinite(arr)):
                    raise RequestError(f'{key} has non-finite values')
                if np.linalg.norm(arr[3:]) < 1e-9:
                    arr[3:] = [1.0, 0.0, 0.0, 0.0]   # planar x, y given without orientation
                params[key] = arr.tolist()
        with self._lock:
            current = {'object_pose': self._object_pose, 'goal_pose': self._goal_pose}
        for key, value in current.items():
            if key not in params and value is not None and (use_current or not params):
                params[key] = value.tolist()
        return params

    def trajectory_msg(self, plan: SkillPlan) -> JointTrajectory:
        names = list(plan.joints.joint_names)
        q, qd = plan.joints.q, plan.joints.qd
        hand = plan.skill.hand or self.hand
        if self.include_gripper and hand in self.robot.grippers:
            g = self.robot.grippers[hand]
            val = g.open + (g.closed - g.open) * plan.gripper
            names.append(g.joint)
            q = np.column_stack([q, val])
            qd = np.column_stack([qd, np.gradient(val, plan.joints.t) if len(val) > 2
                                  else np.zeros(len(val))])
        return conv.arrays_to_joint_trajectory(names, plan.joints.t, q, qd, JointTrajectory,
                                               JointTrajectoryPoint, Duration)

    def path_msg(self, plans: list[SkillPlan]) -> PathMsg:
        poses, times, offset = [], [], 0.0
        for pl in plans:
            poses.append(pl.poses)
            times.append(pl.joints.t + offset)
            offset += float(pl.joints.t[-1])
        now = self.now_ns()
        return conv.poses_to_path(np.vstack(poses), np.concatenate(times), now, 'world',
                                  PathMsg, PoseStamped, Pose, Time)

    def load_task(self, name: str) -> Task:
        if not name:
            raise RequestError('no task named: give a task')
        return self.store.load_task(name)

    # ------------------------------------------------------------------ services
    def selection_callback(self, msg: FeatureSelection) -> None:
        feats = tuple(str(f) for f in msg.features)
        with self._lock:
            self.selections[str(msg.task)] = feats
        self.get_logger().info(f'feature selection for task {msg.task!r}: {list(feats)[:8]}'
                               + (' ...' if len(feats) > 8 else ''))

    def learning_features(self, request: LearnTask.Request, task: str
                          ) -> tuple[tuple[str, ...], str]:
        """The features to learn ``task`` with, and where they came from."""
        given = tuple(getattr(request, 'features', ()) or ())
        if given:
            return given, 'the request'
        with self._lock:
            sel = self.selections.get(task) or self.selections.get('')
        if sel:
            return sel, f'{topics.FEATURE_SELECTION} of {task!r}'
        return (), 'no feature selection: the hand position'

    @val.answer_errors(_log_error)
    def learn_callback(self, request: LearnTask.Request,
                       response: LearnTask.Response) -> LearnTask.Response:
        try:
            from lfd_ros.core.skills.learning import SEGMENTATIONS
            from lfd_ros.io.demos import load_task
            # the limits of LearnTask.srv, checked before anything is read or allocated
            val.check_name(request.task, 'task', allow_empty=True)
            bag_paths = val.check_paths(list(request.bag_paths))
            val.check_path(request.folder, 'folder')
            val.check_features(list(request.features))
            n_basis = int(request.n_basis) or self.n_basis
            val.check_count(n_basis, 'n_basis', val.N_BASIS_MAX, min_count=2)
            segmentation = str(getattr(request, 'segmentation', '') or self.segmentation)
            val.check_choice(segmentation, 'segmentation', SEGMENTATIONS)
            if bag_paths and request.folder:
                raise RequestError('give bag_paths or a folder, not both')
            if bag_paths:
                paths: Any = [resolve_in_roots(p, self.roots) for p in bag_paths]
            elif request.folder:
                paths = resolve_in_roots(request.folder, self.roots)
            else:
                raise RequestError('give bag_paths or a folder of demonstration bags')
            demos = load_task(paths, rate=self.rate)
            name = request.task or val.check_name(demos[0].task, "the bags' task name")
            if not request.task and name in self.store.task_names():
                raise RequestError(
                    f"no task name given and the library already has the bags' task {name!r}: "
                    f'name the task (task={name!r} replaces it)')
            features, source = self.learning_features(request, name)
            task = learn_task(demos, task=request.task or None, n_basis=n_basis,
                              hand=self.learn_hand, segmentation=segmentation,
                              features=features, object_topics=self.object_topics,
                              tolerance=self.annotation_tolerance)
            self.store.save_task(task)
            response.task_description = task_description(task, self.now_msg())
            if hasattr(response, 'warnings'):
                response.warnings = list(task.warnings)
            cut = ('at the ground-truth phases (an evaluation option)'
                   if task.skills[0].segmentation == 'ground_truth' else
                   'by the segmenter' if task.skills[0].segmentation == 'bocpd' else
                   'at the given changepoints')
            frames = ', '.join(f'{s.name.rsplit("/", 1)[-1]}[{s.frame}]' for s in task.skills)
            response.success = True
            response.message = (
                f'learned task {task.name!r}: {len(task.skills)} skills from '
                f'{task.n_demonstrations} demonstrations, cut {cut}; {task.hand} hand; '
                f'features from {source}; frames {frames}')
            if task.hand != self.hand:
                response.message += (f'; the skills drive the {task.hand} hand (planned and '
                                     f'executed for it; the hand parameter says {self.hand})')
            if task.warnings:
                response.message += f'; {len(task.warnings)} warning(s): ' + \
                    '; '.join(task.warnings)
        except (LfdError, ValueError) as err:
            response.success = False
            response.message = str(err)
        return response

    @val.answer_errors(_log_error)
    def list_callback(self, request: ListSkills.Request,
                      response: ListSkills.Response) -> ListSkills.Response:
        try:
            val.check_name(request.task, 'task', allow_empty=True)
            stamp = self.now_msg()
            tasks = self.store.list_tasks(request.task)
            if request.task and not tasks:
                raise RequestError(f'unknown task {request.task!r}; the library has '
                                   f'{self.store.task_names() or "no tasks"}')
            response.tasks = [task_description(t, stamp) for t in tasks]
            problems = self.store.problems()
            response.success = True
            response.message = f'{len(tasks)} task(s)' + (
                f'; {len(problems)} corrupted row(s): {"; ".join(problems)}' if problems else '')
        except LfdError as err:
            response.success = False
            response.message = str(err)
        return response

    def _check_plan_size(self, durations: list[float], dt: float, what: str) -> None:
        """Refuse a plan of more than SAMPLES_MAX samples before it is computed."""
        settle = float(getattr(self.planner, 'settle', 0.0) or 0.0)
        val.check_samples(sum(d + settle for d in durations), dt, what)

    @val.answer_errors(_log_error)
    def plan_callback(self, request: PlanSkill.Request,
                      response: PlanSkill.Response) -> PlanSkill.Response:
        try:
            if bool(request.skill) == bool(request.task):
                raise RequestError('give exactly one of skill or task')
            # the limits of PlanSkill.srv, checked before anything is planned
            if request.task:
                val.check_name(request.task, 'task')
            else:
                val.check_skill_name(request.skill)
            val.check_number(request.duration, 'duration (s)', lo=0.0, hi=val.DURATION_MAX)
            val.check_number(request.dt, 'dt (s)', lo=val.DT_MIN, hi=val.DT_MAX, zero_ok=True)
            val.check_count(int(request.seg_length), 'seg_length', val.SAMPLES_MAX)
            val.check_count(len(request.goal), 'goal values', val.GOAL_VALUES_MAX)
            val.check_finite(request.goal, 'goal')
            q0 = self.start_q(request.start_state)
            goal = list(request.goal) or None
            params = self.parameters(request.parameters) if request.use_parameters else None
            if request.use_parameters and not params:
                raise RequestError('use_parameters is set but no object or goal pose is '
                                   'given or known from the topics')
            if request.task:
                task = self.load_task(request.task)
                if goal is not None:
                    raise RequestError('an explicit goal applies to one skill, not a task')
                self._check_plan_size([float(s.duration) for s in task.skills],
                                      self._plan_dt, f'task {task.name!r}')
                plans = self.planner_for(task.hand).plan_task(task, q0, parameters=params)
            else:
                skill = self.store.find_skill(request.skill)
                if goal is not None and len(goal) != len(skill.dimensions):
                    raise RequestError(f'goal has {len(goal)} values, skill '
                                       f'{skill.name!r} has {len(skill.dimensions)} '
                                       f'({" ".join(skill.dimensions)})')
                self._check_plan_size([float(request.duration or skill.duration)],
                                      float(request.dt or self._plan_dt),
                                      f'skill {skill.name!r}')
                plans = [self.planner_for(skill.hand).plan_skill(
                    skill, q0, parameters=params, goal=goal, duration=request.duration,
                    dt=request.dt, max_samples=int(request.seg_length))]
            self.check_safety(plans)
            merged = self.merge(plans)
            response.trajectory = self.trajectory_msg(merged)
            response.cartesian_path = self.path_msg(plans)
            response.skills = [pl.skill.name for pl in plans]
            response.success = True
            response.message = f'planned {len(plans)} skill(s), ' \
                               f'{len(response.trajectory.points)} points, ' \
                               f'{merged.joints.t[-1]:.2f} s'
        except (LfdError, ValueError) as err:
            response.success = False
            response.message = str(err)
        return response

    @staticmethod
    def merge(plans: list[SkillPlan]) -> SkillPlan:
        """One plan of several chained ones (times offset; the first skill stands for all)."""
        if len(plans) == 1:
            return plans[0]
        from dataclasses import replace
        ts, qs, qds, grips, poses, offset = [], [], [], [], [], 0.0
        for i, pl in enumerate(plans):
            k = 0 if i == 0 else 1      # drop the duplicated joint sample
            ts.append(pl.joints.t[k:] + offset)
            qs.append(pl.joints.q[k:])
            qds.append(pl.joints.qd[k:])
            grips.append(pl.gripper[k:])
            poses.append(pl.poses[k:])
            offset += float(pl.joints.t[-1])
        joints = replace(plans[0].joints, t=np.concatenate(ts), q=np.vstack(qs),
                         qd=np.vstack(qds))
        return replace(plans[0], t=joints.t, poses=np.vstack(poses), joints=joints,
                       gripper=np.concatenate(grips), q_end=plans[-1].q_end)

    @val.answer_errors(_log_error)
    def recognize_callback(self, request: RecognizeTask.Request,
                           response: RecognizeTask.Response) -> RecognizeTask.Response:
        try:
            # the limits of RecognizeTask.srv
            val.check_path(request.bag_path, 'bag_path')
            val.check_number(request.threshold, 'threshold', lo=0.0, hi=1.0)
            val.check_features(list(request.feature_names), 'feature_names')
            val.check_count(len(request.window), 'window values', val.WINDOW_VALUES_MAX)
            if len(request.window):
                val.check_finite(request.window, 'window')
            threshold = request.threshold or self.threshold
            tasks = {n: self.store.load_task(n) for n in self.store.task_names()
                     if not any(p.startswith(f'{n}:') for p in self.store.problems())}
            if not tasks:
                raise RequestError('the skill library has no tasks to recognize')
            own = {n: t.recognition_features() for n, t in tasks.items()}
            if request.bag_path:
                from lfd_ros.io.demos import load_demonstration
                demo = load_demonstration(resolve_in_roots(request.bag_path, self.roots),
                                          rate=self.rate)
                names = sorted({f for fs in own.values() for f in fs if demo.has(f)})
                if not names:
                    raise RequestError(f'the bag {request.bag_path} has none of the features '
                                       f'the tasks compare ({sorted(own)})')
                window = np.column_stack([demo.column(n) for n in names])
            else:
                n_f = len(request.feature_names)
                if n_f == 0 or len(request.window) == 0 or len(request.window) % n_f:
                    raise RequestError(f'window has {len(request.window)} values, not a '
                                       f'multiple of its {n_f} feature names')
                window = np.asarray(request.window, dtype=float).reshape(-1, n_f)
                names = list(request.feature_names)
                if not any(all(f in names for f in fs) for fs in own.values()):
                    raise RequestError(
                        f'the window must hold the features of a task: got {names[:6]}, the '
                        f'tasks compare ' + '; '.join(f'{n}: {list(fs)[:6]}'
                                                      for n, fs in own.items()))
            rec = TaskRecognizer(threshold=threshold).fit(
                {n: t.templates for n, t in tasks.items()}, own)
            best, conf, scores = rec.predict(window, names)
            response.known = best is not None
            response.task = best or ''
            response.confidence = conf
            order = sorted(scores, key=scores.__getitem__)
            response.candidates = order
            response.scores = [float(scores[n]) for n in order]
            response.success = True
            response.message = (f'recognized {best!r} (confidence {conf:.2f})' if best else
                                f'unknown task: best {order[0]!r} with confidence {conf:.2f} '
                                f'< {threshold}')
        except (LfdError, ValueError) as err:
            response.success = False
            response.message = str(err)
        return response

    # ------------------------------------------------------------------ action
    def goal_callback(self, goal: ExecuteTask.Goal) -> GoalResponse:
        return GoalResponse.ACCEPT   # validated in execute_callback, with a message

    def estopped(self) -> bool:
        """The latest /lfd/estop (std_msgs/Bool, transient local) is true."""
        from std_msgs.msg import Bool
        if 'estop' not in self._state_subs:
            return False
        msg = self._latest('estop', Bool)
        return bool(msg is not None and msg.data)

    def _on_params(self, new: SkillServerParams, changed: frozenset[str]) -> str | None:
        """Run-time changes (validated by the spec): ``execution_enabled``, read by
        :meth:`execution_allowed` at each execution."""
        self.params = new
        if 'execution_enabled' in changed:
            self.get_logger().info(f'execution_enabled: {new.execution_enabled!r}')
        return None

    def execution_allowed(self) -> str | None:
        """None when an execution may move the robot, else why not."""
        if self.estopped():
            return (f'the emergency stop is engaged ({topics.ESTOP} is true): no execution '
                    'until it is cleared')
        value = self.params.execution_enabled
        if isinstance(value, str) and value.lower() in ('auto', ''):
            if self.simulation_present():
                return None
            return ('execution is disabled: execution_enabled is auto and no sim_bridge is '
                    'in the graph (a real robot); an operator sets execution_enabled:=true')
        if value is True or (isinstance(value, str) and value.lower() == 'true'):
            return None
        if value is False or (isinstance(value, str) and value.lower() == 'false'):
            return 'execution is disabled (execution_enabled is false)'
        return f'execution_enabled must be true, false or auto, got {value!r}'

    def simulation_present(self, wait_s: float = SIM_DISCOVERY_S) -> bool:
        """Whether a ``sim_bridge`` is in the graph: its node name or its heartbeat publisher
        discovered. Discovery is asynchronous (node names travel on their own topic and were
        seen to lag the topics by seconds on a loaded machine), so a graph without one is
        looked at again for up to ``wait_s`` s before an execution is refused; the action's
        thread waits, no callback blocks."""
        deadline = time.monotonic() + wait_s
        while True:
            names = {n for n, _ns in self.get_node_names_and_namespaces()}
            if 'sim_bridge' in names or self.count_publishers(topics.heartbeat('sim_bridge')):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.1)

    def check_safety(self, plans: list[SkillPlan]) -> None:
        """The robot config's workspace box and max hand speed, on every plan."""
        from lfd_ros.core.safety import check_plan
        for pl in plans:
            check_plan(pl.t, pl.poses, self.safety, f'skill {pl.skill.name!r}')

    def cancel_callback(self, goal_handle: Any) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _subscribe_execution_state(self, group: Any) -> None:
        """The executing hand's GripperState: the execution judges the gripper from it (a
        depth-1 subscription taken when read, as the other state streams); the e-stop
        (transient local, taken when read: every poll of an execution)."""
        from std_msgs.msg import Bool

        from lfd_msgs.msg import GripperState
        self._state_subs['estop'] = self._state_node.create_subscription(
            Bool, self.resolve_topic_name(topics.ESTOP), lambda *_: None,
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self._streams['gripper'] = (GripperState,
                                    self.resolve_topic_name(topics.gripper_state(self.hand)))

    def _watch_robot_node(self, group: Any) -> None:
        """Liveliness events of ``robot_node``'s heartbeat (no polling: DDS reports the change,
        in the executor's threads); :meth:`robot_lost` confirms a loss by the joint states'
        silence."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Empty

        from lfd_ros.nodes import heartbeat
        self.robot_node = self.params.robot_node          # a node name or '': the spec
        self._robot_alive: bool | None = None   # None: its heartbeat not seen yet
        #: how many times the robot node started again (a new heartbeat writer after one was
        #: seen: a respawn after its death); an execution that sees it change aborts
        self.robot_restarts = 0
        self.robot_lost_at = -math.inf          # monotonic time its heartbeat was last lost
        if not self.robot_node:
            return

        def changed(event: Any) -> None:
            alive = event.alive_count > 0
            if event.alive_count_change < 0 and not alive:
                self.robot_lost_at = time.monotonic()
                self.get_logger().warning(f'the robot node {self.robot_node} lost its '
                                          'heartbeat (gone if its joint states stop too)')
            elif alive and self._robot_alive is False:
                self.get_logger().info(f'the robot node {self.robot_node} is back')
            if (event.alive_count_change > 0 and event.not_alive_count_change >= 0
                    and self._robot_alive is False):
                # a writer that was not there before (a late heartbeat of the same writer
                # comes back from not-alive: not_alive_count_change -1): the node restarted
                self.robot_restarts += 1
            self._robot_alive = alive
        self._robot_heartbeat = self.create_subscription(
            Empty, topics.heartbeat(self.robot_node), lambda _msg: None, heartbeat.QOS,
            event_callbacks=SubscriptionEventCallbacks(liveliness=changed),
            callback_group=group)

    def _last_joint_state(self) -> float:
        """Monotonic time the latest joint state came (-inf: none yet)."""
        self._take('joints')
        return self._fresh.get('joints', -math.inf)

    def robot_lost(self) -> str | None:
        """Why the robot node is gone (its heartbeat seen, then lost, and no joint state for
        ``ROBOT_SILENT_S``), else None. Cheap: a take of the depth-1 joint state stream."""
        if self._robot_alive is not False:
            return None
        last = self._last_joint_state()
        if last > self.robot_lost_at + 0.05:
            return None         # joint states after the loss: a late heartbeat, or a new node
        silent = time.monotonic() - last
        if silent < ROBOT_SILENT_S:
            return None         # a heartbeat late under load: the node still publishes
        return (f'the robot node {self.robot_node} is not running (its heartbeat ran out, no '
                f'joint state for {min(silent, 999):.1f} s)')

    def hold(self, joints: list[str] | None = None) -> None:
        """Stop the arm (``joints``, default the server's hand's) where it is (a one-point
        trajectory at the measured position)."""
        q = self.current_q()
        joints = list(joints or self.planner.joints)
        idx = self.kin.joint_indices(joints)
        msg = conv.arrays_to_joint_trajectory(joints, [0.1], q[idx][None, :],
                                              np.zeros((1, len(idx))), JointTrajectory,
                                              JointTrajectoryPoint, Duration)
        self.traj_pub.publish(msg)

    def execute_callback(self, goal_handle: Any) -> ExecuteTask.Result:
        """Thin wrapper of :class:`lfd_ros.core.skills.execution.TaskExecution`: validates and
        plans the whole task first (refused goals move nothing), runs it on the measured state
        and reports each skill's judged end."""
        from lfd_ros.core.skills.execution import ExecutionConfig, TaskExecution, with_tolerances
        req = goal_handle.request
        result = ExecuteTask.Result()
        try:
            # the limits of ExecuteTask.action, checked before anything is planned
            val.check_name(req.task, 'task')
            val.check_number(req.duration_scale, 'duration_scale', lo=0.0,
                             hi=val.DURATION_SCALE_MAX)
            val.check_number(req.position_tolerance, 'position_tolerance (m)', lo=0.0,
                             hi=val.POSITION_TOLERANCE_MAX)
            val.check_number(req.orientation_tolerance, 'orientation_tolerance (rad)', lo=0.0,
                             hi=val.ORIENTATION_TOLERANCE_MAX)
            refused = self.robot_lost() or self.execution_allowed()
            if refused:
                raise RequestError(refused)
            task = self.load_task(req.task)
            scale = float(req.duration_scale) or 1.0
            self._check_plan_size([float(s.duration) * scale for s in task.skills],
                                  self._plan_dt, f'task {task.name!r}')
            params = self.parameters(req.parameters, use_current=req.use_current_object_pose)
            needed = {frame_parameter(s.frame) for s in task.skills} - {None}
            missing = sorted(k for k in needed if k is not None and k not in params)
            if missing:
                raise RequestError(f'no {" and ".join(missing)}: give it or publish it on its '
                                   'topic')
            config = with_tolerances(
                ExecutionConfig(switch_goals=bool(req.use_current_object_pose),
                                switch_threshold=self.switch_threshold,
                                duration_scale=float(req.duration_scale)),
                req.position_tolerance, req.orientation_tolerance)
            planner = self.planner_for(task.hand)
            self.gripper_key(planner.hand)
            stop_box: list[Any] = []     # the stop predicate, once defined below
            # _StoppablePlanner stands in for the TaskPlanner (duck-typed)
            run = TaskExecution(_StoppablePlanner(planner, lambda: stop_box[0]()),  # type: ignore[arg-type]
                                task, params, _NodeRobot(self, planner), config,
                                log=self.get_logger().info)
        except Exception as err:  # noqa: BLE001 - refused, with a message; the node lives
            goal_handle.abort()
            result.success = False
            result.message = val.error_message(err)
            return result

        restarts = self.robot_restarts
        started = time.monotonic()

        def restarted() -> bool:
            """The robot node died during this execution and a new one runs (its heartbeat
            lost after the start, then a new heartbeat writer)."""
            return self.robot_restarts != restarts and self.robot_lost_at > started

        def stop() -> str | None:
            if self.stopping.is_set() or not rclpy.ok():
                return 'the skill server is shutting down'
            lost = self.robot_lost()
            if lost:
                return f'{lost}: execution aborted'
            if restarted():
                return (f'the robot node {self.robot_node} died and started again during the '
                        'execution: execution aborted')
            if self.estopped():
                return f'emergency stop ({topics.ESTOP})'
            return 'cancel' if goal_handle.is_cancel_requested else None
        stop_box.append(stop)

        # plan the whole task first (validates all before anything moves), in a thread so a
        # cancel (or the e-stop) is honoured while planning too (polled every 50 ms)
        box: dict[str, Any] = {}
        q_now = self.current_q()

        def planning() -> None:
            try:
                box['plans'] = run.plan(q_now)
                self.check_safety(box['plans'])
            except BaseException as err:  # noqa: BLE001 - handed to the action thread
                box['error'] = err
        worker = threading.Thread(target=planning, name='plan_task', daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(0.05)
            reason = stop()
            if reason:
                result.success = False
                result.message = ('cancelled while planning' if reason == 'cancel' else
                                  f'{reason} while planning')
                if reason == 'cancel':
                    goal_handle.canceled()
                else:
                    goal_handle.abort()
                return result
        if 'error' in box:
            goal_handle.abort()
            result.success = False
            result.message = val.error_message(box['error'])
            return result

        def feedback(fb: Any) -> None:
            goal_handle.publish_feedback(ExecuteTask.Feedback(
                current_skill=fb.skill, skill_index=fb.index, skill_count=fb.count,
                phase=fb.phase, progress=fb.progress))

        try:
            out = run.run(stop=stop, feedback=feedback)
        except Exception as err:  # noqa: BLE001 - e.g. a re-plan refused by the safety check
            if not self.robot_lost():
                self.hold()
            goal_handle.abort()
            result.success = False
            result.message = f'execution of {task.name!r} stopped: {val.error_message(err)}'
            self.get_logger().error(result.message)
            return result
        if out.status == 'cancelled':
            goal_handle.canceled()
        elif out.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        result.success = out.success
        result.message = out.message
        if not out.success and restarted():
            result.message = (f'the robot node {self.robot_node} died and started again during '
                              f'the execution: {out.message}')
        elif not out.success and self.robot_node:
            # judged on a measurement that stopped coming (the heartbeat's loss may not be
            # reported yet on a loaded machine): say so rather than blame the skill
            last = self._last_joint_state()
            silent = time.monotonic() - last
            if last > -math.inf and silent >= ROBOT_SILENT_S:   # (never measured: not died)
                result.message = (f'the robot node {self.robot_node} sent no joint state for '
                                  f'{min(silent, 999):.1f} s (died?): {out.message}')
        result.skills_executed = out.skills_executed
        result.outcome.success = out.success
        result.outcome.message = out.message
        result.skill_names = [o.name for o in out.skills]
        result.end_position_errors = [float(o.position_error) for o in out.skills]
        result.end_orientation_errors = [float(o.orientation_error) for o in out.skills]
        result.end_reached = [bool(o.reached) for o in out.skills]
        result.gripper_expected = [o.gripper_expected for o in out.skills]
        result.gripper_measured = [o.gripper_measured for o in out.skills]
        result.position_tolerance = config.position_tolerance
        result.orientation_tolerance = config.orientation_tolerance
        if not out.success:
            self.get_logger().info(f'execution of {task.name!r}: {out.message}')
        return result


class _StoppablePlanner:
    """The planner for an execution's re-plans and goal switches: each runs in a worker thread
    while ``stop()`` is polled every 50 ms, so a cancel or the e-stop is honoured during a
    re-plan too (a SkillError then: the execution's loop sees the stop right after)."""

    def __init__(self, planner: TaskPlanner, stop: Any) -> None:
        self._planner = planner
        self._stop = stop

    def __getattr__(self, name: str) -> Any:
        return getattr(self._planner, name)

    def _stoppable(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        from lfd_ros.core.skills.errors import SkillError
        box: dict[str, Any] = {}

        def work() -> None:
            try:
                box['value'] = fn(*args, **kwargs)
            except BaseException as err:  # noqa: BLE001 - handed to the caller
                box['error'] = err
        worker = threading.Thread(target=work, name='replan', daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(0.05)
            if worker.is_alive() and self._stop():
                msg = 'stopped while re-planning'
                raise SkillError(msg)
        if 'error' in box:
            raise box['error']
        return box['value']

    def plan_skill(self, *args: Any, **kwargs: Any) -> SkillPlan:
        return self._stoppable(self._planner.plan_skill, *args, **kwargs)

    def switch_goal(self, *args: Any, **kwargs: Any) -> SkillPlan:
        return self._stoppable(self._planner.switch_goal, *args, **kwargs)


class _NodeRobot:
    """The skill server's robot for :class:`TaskExecution`: the measured state from the
    subscriptions, trajectories on ``trajectory_topic``, the node's clock (sim time when
    ``use_sim_time``)."""

    def __init__(self, node: SkillServerNode, planner: TaskPlanner | None = None) -> None:
        self.node = node
        self.planner = planner or node.planner

    def now(self) -> float:
        return self.node.now_ns() / 1e9

    def joint_positions(self) -> np.ndarray | None:
        q = self.node.current_q()
        with self.node._lock:
            measured = bool(self.node._joints)
        return q if measured else None

    def object_pose(self) -> np.ndarray | None:
        with self.node._lock:
            pose = self.node._object_pose
        return None if pose is None else pose.copy()

    def gripper(self) -> Any:
        from lfd_msgs.msg import GripperState

        from lfd_ros.core.skills.execution import GripperMeasurement
        with self.node._lock:
            msg = self.node._latest(self.node.gripper_key(self.planner.hand), GripperState)
        if msg is None:
            return None
        return GripperMeasurement(float(msg.opening), bool(msg.in_contact),
                                  float(msg.grip_force))

    def send(self, plan: SkillPlan) -> None:
        self.node.check_safety([plan])      # every plan, re-plans and goal switches too
        if self.node.estopped():
            from lfd_ros.core.safety import SafetyError
            msg = f'emergency stop ({topics.ESTOP}): {plan.skill.name!r} not sent'
            raise SafetyError(msg)
        self.node.traj_pub.publish(self.node.trajectory_msg(plan))

    def hold(self) -> None:
        # under the e-stop the controller holds already; without the robot node nobody
        # listens, and the stale state must not reach a respawned one as a target
        if not self.node.estopped() and not self.node.robot_lost():
            self.node.hold(self.planner.joints)

    def wait(self, seconds: float) -> None:
        time.sleep(seconds)


def main(args: list[str] | None = None) -> None:
    """Run the node; SIGINT/SIGTERM stop it cleanly (a running execution is aborted, the arm
    told to hold and the action answered while the executor drains, then the nodes and the
    context are shut down in order)."""
    # services and the action run concurrently (an execution lasts seconds): a multi-threaded
    # executor; nothing streams through it (state and /clock are taken when read)
    sys.exit(runtime.run(SkillServerNode, 'skill_server', args, threads=4,
                         on_start=lambda node, stop: setattr(node, 'stopping', stop),
                         drain_timeout=10.0))


if __name__ == '__main__':
    main(sys.argv)
