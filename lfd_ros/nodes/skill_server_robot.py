"""The skill server's robot: its node's heartbeat watched, and the robot an execution drives.

:class:`RobotWatch`: liveliness events of ``robot_node``'s heartbeat
(:mod:`lfd_ros.nodes.heartbeat`; no polling: DDS reports the change, in the executor's threads).
The robot is *gone* when its heartbeat ran out (the node died, SIGKILL too) and no joint state
came for :data:`ROBOT_SILENT_S`: a heartbeat alone can run out under CPU starvation while the
node lives (seen on a loaded 2-core machine, mostly back within 0.3 s), its joint states
(500 Hz) then mostly still come.

:class:`NodeRobot`: the :class:`lfd_ros.core.skills.execution.Robot` of an execution (the measured
state from the server's streams, trajectories on its ``trajectory_topic``, its clock).
:class:`StoppablePlanner`: the planner of an execution's re-plans and goal switches, stoppable.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from lfd_ros import topics

if TYPE_CHECKING:
    from lfd_ros.core.skills.planner import SkillPlan, TaskPlanner
    from lfd_ros.nodes.skill_server import SkillServerNode

ROBOT_SILENT_S = 0.4    # s without a joint state that confirm a lost robot heartbeat
#: s since the latest joint state (read just now) beyond which an execution is not planned: the
#: state is not the robot's any more (a respawned sim_bridge whose heartbeat came back before
#: its joint states reached this node: 3.7 s in a fault test, planned from the dead one's state)
STALE_START_S = 1.0
#: s an execution waits for a fresh joint state before it is refused as not running
STALE_WAIT_S = 2.0


def stale_state(robot_node: str, last: float, now: float,
                limit: float = STALE_START_S) -> str | None:
    """Why an execution must not start from the joint state measured at ``last`` (monotonic;
    -inf: never, e.g. no robot in the graph: not judged here), else None."""
    silent = now - last
    if not robot_node or last == -math.inf or silent < limit:
        return None
    return (f'the robot node {robot_node} is not running (no joint state for '
            f'{min(silent, 999):.1f} s): not planned from a stale state')


class RobotWatch:
    """Whether ``robot_node`` (a node name, or '': not watched) runs: its heartbeat's
    liveliness, confirmed by ``last_joint_state()`` (monotonic time of the latest joint
    state)."""

    def __init__(self, node: Any, robot_node: str, last_joint_state: Callable[[], float],
                 group: Any) -> None:
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Empty

        from lfd_ros.nodes import heartbeat
        self._log = node.get_logger()
        self.robot_node = robot_node
        self.last_joint_state = last_joint_state
        self.alive: bool | None = None   # None: its heartbeat not seen yet
        #: how many times the robot node started again (a new heartbeat writer after one was
        #: seen: a respawn after its death); an execution that sees it change aborts
        self.restarts = 0
        self.lost_at = -math.inf         # monotonic time its heartbeat was last lost
        if robot_node:
            self._subscription = node.create_subscription(
                Empty, topics.heartbeat(robot_node), lambda _msg: None, heartbeat.QOS,
                event_callbacks=SubscriptionEventCallbacks(liveliness=self.changed),
                callback_group=group)

    def changed(self, event: Any) -> None:
        """A liveliness change of the heartbeat."""
        alive = event.alive_count > 0
        if event.alive_count_change < 0 and not alive:
            self.lost_at = time.monotonic()
            self._log.warning(f'the robot node {self.robot_node} lost its '
                              'heartbeat (gone if its joint states stop too)')
        elif alive and self.alive is False:
            self._log.info(f'the robot node {self.robot_node} is back')
        if (event.alive_count_change > 0 and event.not_alive_count_change >= 0
                and self.alive is False):
            # a writer that was not there before (a late heartbeat of the same writer
            # comes back from not-alive: not_alive_count_change -1): the node restarted
            self.restarts += 1
        self.alive = alive

    def lost(self) -> str | None:
        """Why the robot node is gone (its heartbeat not alive and no joint state for
        ``ROBOT_SILENT_S``), else None. Cheap: a take of the depth-1 joint state stream.

        Judged on the joint states' silence, not on when the heartbeat was lost: a node killed
        while its heartbeat was already late (a starved process on a loaded machine) gives
        no new liveliness event, and its joint states stop all the same."""
        if self.alive is not False:
            return None
        silent = time.monotonic() - self.last_joint_state()
        if silent < ROBOT_SILENT_S:
            return None         # a heartbeat late under load: the node still publishes
        return (f'the robot node {self.robot_node} is not running (its heartbeat ran out, no '
                f'joint state for {min(silent, 999):.1f} s)')

    def restarted_since(self, restarts: int, _started: float) -> bool:
        """The robot node started again since ``restarts`` were counted (a new heartbeat
        writer after the old one was lost), whenever its heartbeat was lost (before the
        execution's start too: killed while its heartbeat was late)."""
        return self.restarts != restarts

    def explain(self, message: str, *, restarts: int, started: float) -> str:
        """The message of a failed execution (started at ``started`` with ``restarts``), naming
        the robot node when it restarted meanwhile or its joint states stopped."""
        if self.restarted_since(restarts, started):
            return (f'the robot node {self.robot_node} died and started again during '
                    f'the execution: {message}')
        if self.robot_node:
            # judged on a measurement that stopped coming (the heartbeat's loss may not be
            # reported yet on a loaded machine): say so rather than blame the skill
            last = self.last_joint_state()
            silent = time.monotonic() - last
            if last > -math.inf and silent >= ROBOT_SILENT_S:   # (never measured: not died)
                return (f'the robot node {self.robot_node} sent no joint state for '
                        f'{min(silent, 999):.1f} s (died?): {message}')
        return message


def run_stoppable(fn: Callable[[], Any], stop: Callable[[], Any], name: str, *,
                  poll_last: bool = False) -> tuple[Any, Any]:
    """Run ``fn`` in a worker thread, polling ``stop()`` every 50 ms: ``(value, None)`` when it
    ended, ``(None, reason)`` when ``stop()`` gave a reason first (the worker, a daemon, is
    left to end); an exception of ``fn`` is raised here. With ``poll_last``, ``stop()`` is
    polled after the wait in which the worker ended too (its reason then wins)."""
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box['value'] = fn()
        except BaseException as err:  # noqa: BLE001 - handed to the caller
            box['error'] = err
    worker = threading.Thread(target=work, name=name, daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.05)
        if poll_last or worker.is_alive():
            reason = stop()
            if reason:
                return None, reason
    if 'error' in box:
        raise box['error']
    return box['value'], None


class StoppablePlanner:
    """The planner for an execution's re-plans and goal switches: each runs in a worker thread
    while ``stop()`` is polled every 50 ms, so a cancel or the e-stop is honoured during a
    re-plan too (a SkillError then: the execution's loop sees the stop right after)."""

    def __init__(self, planner: TaskPlanner, stop: Callable[[], Any]) -> None:
        self._planner = planner
        self._stop = stop

    def __getattr__(self, name: str) -> Any:
        return getattr(self._planner, name)

    def _stoppable(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        from lfd_ros.core.skills.errors import SkillError
        value, reason = run_stoppable(lambda: fn(*args, **kwargs), self._stop, 'replan')
        if reason:
            msg = 'stopped while re-planning'
            raise SkillError(msg)
        return value

    def plan_skill(self, *args: Any, **kwargs: Any) -> SkillPlan:
        return self._stoppable(self._planner.plan_skill, *args, **kwargs)

    def switch_goal(self, *args: Any, **kwargs: Any) -> SkillPlan:
        return self._stoppable(self._planner.switch_goal, *args, **kwargs)


class NodeRobot:
    """The skill server's robot for :class:`TaskExecution`: the measured state from the
    subscriptions, trajectories on ``trajectory_topic``, the node's clock (sim time when
    ``use_sim_time``)."""

    def __init__(self, node: SkillServerNode, planner: TaskPlanner | None = None) -> None:
        self.node = node
        self.planner = planner or node.model.planner

    def now(self) -> float:
        return self.node.now_ns() / 1e9

    def joint_positions(self) -> np.ndarray | None:
        q = self.node.current_q()
        with self.node.lock:
            measured = bool(self.node.streams.joints_seen())
        return q if measured else None

    def object_pose(self) -> np.ndarray | None:
        from geometry_msgs.msg import PoseStamped
        with self.node.lock:
            pose = self.node.streams.pose('object', PoseStamped)
        return None if pose is None else pose.copy()

    def gripper(self) -> Any:
        from lfd_msgs.msg import GripperState

        from lfd_ros.core.skills.execution import GripperMeasurement
        with self.node.lock:
            msg = self.node.streams.latest(self.node.gripper_key(self.planner.hand),
                                           GripperState)
        if msg is None:
            return None
        return GripperMeasurement(float(msg.opening), bool(msg.in_contact),
                                  float(msg.grip_force))

    def send(self, plan: SkillPlan) -> None:
        self.node.model.check_safety([plan])      # every plan, re-plans and goal switches too
        if self.node.estopped():
            from lfd_ros.core.safety import SafetyError
            msg = f'emergency stop ({topics.ESTOP}): {plan.skill.name!r} not sent'
            raise SafetyError(msg)
        self.node.traj_pub.publish(self.node.trajectory_msg(plan))

    def hold(self) -> None:
        # under the e-stop the controller holds already; without the robot node nobody
        # listens, and the stale state must not reach a respawned one as a target
        if not self.node.estopped() and not self.node.watch.lost():
            self.node.hold(self.planner.joints)

    def wait(self, seconds: float) -> None:
        time.sleep(seconds)
