"""The skill server's ExecuteTask action: a thin wrapper of
:class:`lfd_ros.core.skills.execution.TaskExecution`.

It validates the goal and plans the whole task first (refused goals move nothing; planning runs
in a worker thread so a cancel or the e-stop is honoured meanwhile), runs it on the measured
state and reports each skill's judged end. An execution stops when the server shuts down, the
robot node is gone or restarted, the e-stop is engaged or the goal is cancelled.

Node faults (issue 14): an execution in progress whose robot is gone
(:class:`~lfd_ros.nodes.skill_server_robot.RobotWatch`) is aborted within about a second of the
death (0.8-1.0 s measured: the 0.5 s lease, one 50 ms poll, the result's way back) with a
message naming the node, and no execution starts until it is back (a respawned node).

Boundary and safety (issue 14): every goal is validated first (lfd_ros.core.validation; the
limits are in msg_defs/), an unexpected error is answered as success=false naming it; the e-stop
``/lfd/estop`` (std_msgs/Bool, transient local) refuses executions and stops a running one (the
arm is held by the controller); every plan (ExecuteTask, re-plans, goal switches; PlanSkill too)
is checked against the robot config's ``safety`` workspace box and ``max_hand_speed``
(lfd_ros.core.safety); ExecuteTask plans in a worker thread so a cancel is honoured while
planning. ``execution_enabled`` 'auto' allows executions only while a ``sim_bridge`` is in the
graph (:func:`simulation_present`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import rclpy

from lfd_msgs.action import ExecuteTask

from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.core.skills.frames import frame_parameter
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes.skill_server_robot import (
    STALE_WAIT_S,
    NodeRobot,
    StoppablePlanner,
    run_stoppable,
    stale_state,
)
from lfd_ros.nodes.skill_server_services import load_task, request_parameters

if TYPE_CHECKING:
    from lfd_ros.core.skills.execution import ExecutionConfig, TaskExecution
    from lfd_ros.nodes.skill_server import SkillServerNode


#: s an auto-enabled execution waits for a sim_bridge to be discovered before it is refused
SIM_DISCOVERY_S = 5.0


def simulation_present(node: Any, wait_s: float = SIM_DISCOVERY_S) -> bool:
    """Whether a ``sim_bridge`` is in the graph: its node name or its heartbeat publisher
    discovered. Discovery is asynchronous (node names travel on their own topic and were
    seen to lag the topics by seconds on a loaded machine), so a graph without one is
    looked at again for up to ``wait_s`` s before an execution is refused; the action's
    thread waits, no callback blocks."""
    deadline = time.monotonic() + wait_s
    while True:
        names = {n for n, _ns in node.get_node_names_and_namespaces()}
        if 'sim_bridge' in names or node.count_publishers(topics.heartbeat('sim_bridge')):
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.1)


def execution_allowed(server: SkillServerNode) -> str | None:
    """None when an execution may move the robot, else why not (the e-stop, the
    ``execution_enabled`` parameter)."""
    if server.estopped():
        return (f'the emergency stop is engaged ({topics.ESTOP} is true): no execution '
                'until it is cleared')
    value = server.params.execution_enabled
    if isinstance(value, str) and value.lower() in ('auto', ''):
        if simulation_present(server):
            return None
        return ('execution is disabled: execution_enabled is auto and no sim_bridge is '
                'in the graph (a real robot); an operator sets execution_enabled:=true')
    if value is True or (isinstance(value, str) and value.lower() == 'true'):
        return None
    if value is False or (isinstance(value, str) and value.lower() == 'false'):
        return 'execution is disabled (execution_enabled is false)'
    return f'execution_enabled must be true, false or auto, got {value!r}'


def _failed(goal_handle: Any, message: str, *, cancelled: bool = False) -> ExecuteTask.Result:
    if cancelled:
        goal_handle.canceled()
    else:
        goal_handle.abort()
    return ExecuteTask.Result(success=False, message=message)


def prepare(server: SkillServerNode, req: Any, stop: Any) -> tuple[TaskExecution,
                                                                   ExecutionConfig]:
    """The execution of goal ``req`` (validated: the limits of ExecuteTask.action, the robot
    there and executions allowed, the task known and not too long, its frames' parameters
    given or perceived); ``stop`` is the stop predicate its re-plans poll."""
    from lfd_ros.core.skills.execution import ExecutionConfig, TaskExecution, with_tolerances
    val.check_name(req.task, 'task')
    val.check_number(req.duration_scale, 'duration_scale', lo=0.0, hi=val.DURATION_SCALE_MAX)
    val.check_number(req.position_tolerance, 'position_tolerance (m)', lo=0.0,
                     hi=val.POSITION_TOLERANCE_MAX)
    val.check_number(req.orientation_tolerance, 'orientation_tolerance (rad)', lo=0.0,
                     hi=val.ORIENTATION_TOLERANCE_MAX)
    refused = server.watch.lost() or execution_allowed(server)
    if refused:
        raise val.RequestError(refused)
    task = load_task(server, req.task)
    scale = float(req.duration_scale) or 1.0
    server.model.check_plan_size([float(s.duration) * scale for s in task.skills],
                                 server.plan_dt, f'task {task.name!r}')
    params = request_parameters(req.parameters, server.perceived_poses,
                                use_current=req.use_current_object_pose)
    needed = {frame_parameter(s.frame) for s in task.skills} - {None}
    missing = sorted(k for k in needed if k is not None and k not in params)
    if missing:
        raise val.RequestError(f'no {" and ".join(missing)}: give it or publish it on its topic')
    config = with_tolerances(
        ExecutionConfig(switch_goals=bool(req.use_current_object_pose),
                        switch_threshold=server.switch_threshold,
                        duration_scale=float(req.duration_scale)),
        req.position_tolerance, req.orientation_tolerance)
    planner = server.model.planner_for(task.hand)
    server.gripper_key(planner.hand)
    # StoppablePlanner stands in for the TaskPlanner (duck-typed)
    run = TaskExecution(StoppablePlanner(planner, stop), task, params,  # type: ignore[arg-type]
                        NodeRobot(server, planner), config, log=server.get_logger().info)
    return run, config


class ExecutionStop:
    """Why the execution of ``goal_handle``, starting now, must stop (called: None while it
    goes on); ``restarts`` and ``started`` are the robot node's restarts and the monotonic time
    at its start."""

    def __init__(self, server: SkillServerNode, goal_handle: Any) -> None:
        self.server = server
        self.goal_handle = goal_handle
        self.restarts = server.watch.restarts
        self.started = time.monotonic()

    def __call__(self) -> str | None:
        server, watch = self.server, self.server.watch
        if server.stopping.is_set() or not rclpy.ok():
            return 'the skill server is shutting down'
        lost = watch.lost()
        if lost:
            return f'{lost}: execution aborted'
        if watch.restarted_since(self.restarts, self.started):
            return (f'the robot node {watch.robot_node} died and started again during the '
                    'execution: execution aborted')
        if server.estopped():
            return f'emergency stop ({topics.ESTOP})'
        return 'cancel' if self.goal_handle.is_cancel_requested else None


def execute(server: SkillServerNode, goal_handle: Any) -> ExecuteTask.Result:
    """Run the ExecuteTask goal of ``goal_handle`` (the action's execute callback)."""
    stop_box: list[ExecutionStop] = []     # the stop predicate, once the goal is validated
    try:
        run, config = prepare(server, goal_handle.request, lambda: stop_box[0]())
    except Exception as err:  # noqa: BLE001 - refused, with a message; the node lives
        return _failed(goal_handle, val.error_message(err))
    stop = ExecutionStop(server, goal_handle)
    stop_box.append(stop)
    # plan the whole task first (validates all before anything moves), in a thread so a
    # cancel (or the e-stop) is honoured while planning too (polled every 50 ms)
    q_now, stale = _measured_start(server, stop)
    if stale:
        return _failed(goal_handle, 'cancelled while waiting for a joint state'
                       if stale == 'cancel' else stale, cancelled=stale == 'cancel')

    def planning() -> None:
        server.model.check_safety(run.plan(q_now))
    try:
        _, reason = run_stoppable(planning, stop, 'plan_task', poll_last=True)
    except BaseException as err:  # noqa: BLE001 - the planning's error, answered
        return _failed(goal_handle, val.error_message(err))
    if reason:
        return _failed(goal_handle, 'cancelled while planning' if reason == 'cancel' else
                       f'{reason} while planning', cancelled=reason == 'cancel')
    return _run(server, goal_handle, run, config, stop)


def _measured_start(server: SkillServerNode, stop: ExecutionStop) -> tuple[Any, str | None]:
    """The configuration to plan from, and why not (None: fresh; 'cancel': cancelled while
    waiting). A joint state older than ``STALE_START_S`` (a respawned robot node whose states
    have not reached this node yet) is waited for up to ``STALE_WAIT_S``, the stop predicate
    polled every 50 ms. The freshness is judged before the configuration is read, so the
    configuration is never older than the state judged fresh."""
    deadline = time.monotonic() + STALE_WAIT_S
    while True:
        stale = stale_state(server.watch.robot_node, server.watch.last_joint_state(),
                            time.monotonic())
        if not stale or time.monotonic() > deadline:
            return server.current_q(), stale
        reason = stop()
        if reason:
            return server.current_q(), ('cancel' if reason == 'cancel'
                                        else f'{reason} while waiting for a joint state')
        time.sleep(0.05)


def _run(server: SkillServerNode, goal_handle: Any, run: TaskExecution,
         config: ExecutionConfig, stop: ExecutionStop) -> ExecuteTask.Result:
    """Execute the planned task; its result (each skill's judged end)."""
    name = run.task.name
    try:
        out = run.run(stop=stop, feedback=lambda fb: goal_handle.publish_feedback(
            conv.execution_feedback(fb, ExecuteTask.Feedback)))
    except Exception as err:  # noqa: BLE001 - e.g. a re-plan refused by the safety check
        if not server.watch.lost():
            server.hold()
        result = _failed(goal_handle, f'execution of {name!r} stopped: '
                         f'{val.error_message(err)}')
        server.get_logger().error(result.message)
        return result
    if out.status == 'cancelled':
        goal_handle.canceled()
    elif out.success:
        goal_handle.succeed()
    else:
        goal_handle.abort()
    message = out.message if out.success else server.watch.explain(
        out.message, restarts=stop.restarts, started=stop.started)
    if not out.success:
        server.get_logger().info(f'execution of {name!r}: {out.message}')
    return conv.execution_result(out, message, config.position_tolerance,
                                 config.orientation_tolerance, ExecuteTask.Result)
