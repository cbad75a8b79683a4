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

This module wires; the rest is beside it: the services (validated requests, the feature
selection they learn and recognize with) in :mod:`~lfd_ros.nodes.skill_server_services`, the
action (the e-stop, node faults, safety checks) in :mod:`~lfd_ros.nodes.skill_server_execution`,
the robot model and planners in :mod:`~lfd_ros.nodes.skill_server_model`, the heartbeat watch
and the execution's robot in :mod:`~lfd_ros.nodes.skill_server_robot`, the on-demand state
streams in :mod:`~lfd_ros.nodes.skill_server_streams`.
"""

from __future__ import annotations

import functools
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose, PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from lfd_msgs.action import ExecuteTask
from lfd_msgs.msg import FeatureSelection
from lfd_msgs.srv import LearnTask, ListSkills, PlanSkill, RecognizeTask

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.core.skills.chain import chain_poses
from lfd_ros.core.skills.planner import SkillPlan
from lfd_ros.errors import LfdError
from lfd_ros.io.skill_store import SkillStore
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes import skill_server_execution as execution
from lfd_ros.nodes import skill_server_services as services
from lfd_ros.nodes.skill_server_model import RobotModel
from lfd_ros.nodes.skill_server_robot import ROBOT_SILENT_S, RobotWatch
from lfd_ros.nodes.skill_server_streams import StateStreams
from lfd_ros.nodes.specs.skill_server import SkillServerParams

RequestError = val.RequestError     # a request the skill server refuses (the message says why)
SIM_DISCOVERY_S = execution.SIM_DISCOVERY_S
__all__ = ['ROBOT_SILENT_S', 'SIM_DISCOVERY_S', 'RequestError', 'SkillServerNode', 'main']


class SkillServerNode(Node):
    """Thin ROS wrapper of lfd_ros.core.skills and lfd_ros.io.skill_store."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('skill_server', **kwargs)
        self.params = p = params.declare(self, SkillServerParams, on_change=self._on_params)
        self.segmentation, self.n_basis, self.rate = p.segmentation, p.n_basis, p.rate
        self.object_topics = [t for t in p.object_topics if t]   # checked by the spec
        self.annotation_tolerance = p.annotation_tolerance
        self.learn_hand = p.hand or None                # None: the data says which hand
        self.threshold, self.switch_threshold = p.recognition_threshold, p.switch_threshold
        self.include_gripper = p.include_gripper
        self.roots = [Path(r).resolve() for r in p.bag_roots if r]
        self.store = SkillStore(p.library)
        self.model = m = RobotModel(p.robot, hand=p.hand, urdf=p.robot_description, dt=p.dt,
                                    jvrc1_dir=p.jvrc1_dir)
        self.robot, self.hand, self.plan_dt = m.robot, m.hand, m.dt
        if p.robot_description:
            self.get_logger().info(f'model and limits from the robot_description parameter '
                                   f'({m.kin.nq} joints); {m.planner.self_collision_note}')
        else:       # the robot's model until a URDF arrives on /robot_description
            from std_msgs.msg import String

            from lfd_ros.sim.description import ROBOT_DESCRIPTION_TOPIC
            self.create_subscription(
                String, ROBOT_DESCRIPTION_TOPIC, self.description_callback, latched_qos())
        self.lock = threading.Lock()
        self.stopping = threading.Event()     # set by main() on SIGINT/SIGTERM
        self.streams = StateStreams(self, idle_timeout=p.state_idle_timeout,
                                    stopping=lambda: self.stopping.is_set())
        group = ReentrantCallbackGroup()
        self.traj_pub = self.create_publisher(JointTrajectory, p.trajectory_topic, 10)
        self.create_timer(min(5.0, p.state_idle_timeout / 4), self.streams.release_idle)
        self._create_streams()
        self._create_interfaces(group)
        self.watch = RobotWatch(self, p.robot_node, lambda: self.streams.last_sample('joints'),
                                group)
        for line in self.store.problems():
            self.get_logger().warning(f'skill library: {line}')
        self.get_logger().info(f'skill library {self.store.path}: '
                               f'{len(self.store.task_names())} task(s); robot '
                               f'{self.robot.name}, {self.hand} hand')
        # the DMP rollout's filter (scipy.signal: 0.6 s of CPU to import) loads in the
        # background once the node is up, not in its start-up (a respawn is ready sooner)
        import importlib
        threading.Thread(target=importlib.import_module, args=('scipy.signal',),
                         name='warm_imports', daemon=True).start()

    def _create_streams(self) -> None:
        """The state streams (taken when read, :mod:`~lfd_ros.nodes.skill_server_streams`):
        with use_sim_time the latest /clock too, instead of a TimeSource handling every /clock
        message (100 Hz: ~9 % of a core idle; the node's own clock stays wall); the e-stop."""
        from std_msgs.msg import Bool

        from lfd_msgs.msg import GripperState
        s = self.streams
        s.add('joints', JointState, topics.JOINT_STATES)
        s.add('object', PoseStamped, topics.OBJECT_POSE)
        s.add('goal', PoseStamped, topics.GOAL_POSE)
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        if self.sim_time:
            from rclpy.parameter import Parameter
            from rosgraph_msgs.msg import Clock
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self._clock_type = Clock
            s.add('clock', Clock, topics.CLOCK)
        s.latch('estop', Bool, topics.ESTOP)
        s.add('gripper', GripperState, topics.gripper_state(self.hand))

    def _create_interfaces(self, group: Any) -> None:
        """The feature selection subscription, the services and the ExecuteTask action."""
        self.selections: dict[str, tuple[str, ...]] = {}   # each task's (transient local)
        self.create_subscription(
            FeatureSelection, topics.FEATURE_SELECTION, self.selection_callback,
            latched_qos(), callback_group=group)
        for srv, name, callback in (
                (LearnTask, topics.LEARN_TASK, services.learn_callback),
                (ListSkills, topics.LIST_SKILLS, services.list_callback),
                (PlanSkill, topics.PLAN_SKILL, services.plan_callback),
                (RecognizeTask, topics.RECOGNIZE_TASK, services.recognize_callback)):
            self.create_service(srv, name, functools.partial(callback, self), callback_group=group)
        self._action = ActionServer(
            self, ExecuteTask, topics.EXECUTE_TASK,
            execute_callback=functools.partial(execution.execute, self),
            goal_callback=lambda _goal: GoalResponse.ACCEPT,   # validated when executed
            cancel_callback=lambda _handle: CancelResponse.ACCEPT, callback_group=group)

    # ------------------------------------------------------------------ topics
    def description_callback(self, msg: Any) -> None:
        """A URDF on /robot_description: plan with its model and limits from now on."""
        try:
            nq = self.model.use_urdf(msg.data)
        except (LfdError, ValueError) as err:
            self.get_logger().error(f'ignoring /robot_description: {err}')
            return
        self.get_logger().info(f'model and limits from /robot_description ({nq} joints); '
                               f'{self.model.planner.self_collision_note}')

    def selection_callback(self, msg: FeatureSelection) -> None:
        feats = tuple(str(f) for f in msg.features)
        with self.lock:
            self.selections[str(msg.task)] = feats
        self.get_logger().info(f'feature selection for task {msg.task!r}: {list(feats)[:8]}'
                               + (' ...' if len(feats) > 8 else ''))

    def gripper_key(self, hand: str) -> str:
        """The state stream of ``hand``'s GripperState (subscribed on first use)."""
        if hand == self.hand:
            return 'gripper'
        key = f'gripper_{hand}'
        if key not in self.streams:
            from lfd_msgs.msg import GripperState
            self.streams.add(key, GripperState, topics.gripper_state(hand))
        return key

    def estopped(self) -> bool:
        """The latest /lfd/estop (std_msgs/Bool, transient local) is true."""
        from std_msgs.msg import Bool
        msg = self.streams.latest('estop', Bool)
        return bool(msg is not None and msg.data)

    def now_ns(self) -> int:
        """The time (ns): the latest /clock with ``use_sim_time`` (0 before the first, as ROS
        time before any /clock), else the node's wall clock."""
        if not self.sim_time:
            return int(self.get_clock().now().nanoseconds)
        msg = self.streams.latest('clock', self._clock_type)
        return 0 if msg is None else conv.stamp_to_ns(msg.clock)

    def current_q(self) -> np.ndarray:
        """Measured configuration; the robot's home for joints not (yet) measured."""
        with self.lock:
            state = dict(self.streams.joints())
        return self.model.configuration(state)

    def perceived_poses(self) -> dict[str, np.ndarray | None]:
        """The latest object and goal poses of their topics (None: none yet)."""
        with self.lock:
            return {'object_pose': self.streams.pose('object', PoseStamped),
                    'goal_pose': self.streams.pose('goal', PoseStamped)}

    # ------------------------------------------------------------------ core -> messages
    def trajectory_msg(self, plan: SkillPlan) -> JointTrajectory:
        names, q, qd = self.model.trajectory(plan, include_gripper=self.include_gripper)
        return conv.arrays_to_joint_trajectory(names, plan.joints.t, q, qd, JointTrajectory,
                                               JointTrajectoryPoint, Duration)

    def path_msg(self, plans: list[SkillPlan]) -> PathMsg:
        poses, times = chain_poses(plans)
        return conv.poses_to_path(poses, times, self.now_ns(), 'world', PathMsg, PoseStamped,
                                  Pose, Time)

    def hold(self, joints: list[str] | None = None) -> None:
        """Stop the arm (``joints``, default the server's hand's) where it is (a one-point
        trajectory at the measured position)."""
        names, q = self.model.hold_point(self.current_q(), joints)
        self.traj_pub.publish(conv.arrays_to_joint_trajectory(
            names, [0.1], q[None, :], np.zeros((1, len(names))), JointTrajectory,
            JointTrajectoryPoint, Duration))

    def _on_params(self, new: SkillServerParams, changed: frozenset[str]) -> str | None:
        """Run-time changes (validated by the spec): ``execution_enabled``, read at each
        execution (:func:`~lfd_ros.nodes.skill_server_execution.execution_allowed`)."""
        self.params = new
        if 'execution_enabled' in changed:
            self.get_logger().info(f'execution_enabled: {new.execution_enabled!r}')
        return None


# services and the action run concurrently (an execution lasts seconds): a multi-threaded
# executor; nothing streams through it (state and /clock are taken when read)
COMPONENT = runtime.Component(SkillServerNode, 'skill_server', threads=4,
                              on_start=lambda node, stop: setattr(node, 'stopping', stop),
                              drain_timeout=10.0)
# SIGINT/SIGTERM stop it cleanly: a running execution is aborted, the arm told to hold and the
# action answered while the executor drains, then the nodes and the context are shut down
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
