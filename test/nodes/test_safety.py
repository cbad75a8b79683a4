"""Safety for a real robot (issue 14, item 4) and trajectories as JTC takes them (item 6), over
DDS with the real nodes: the e-stop halts the simulated arm and refuses commands until cleared;
the skill server refuses executions under the e-stop and without a simulation unless an operator
enables them, honours a cancel while planning, and refuses plans faster than the robot's
max_hand_speed; a refused ResetSim leaves the clock alone; trajectory outcomes are reported."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import pytest
import rclpy
from builtin_interfaces.msg import Duration
from conftest import NodeProcess, wait_for
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lfd_ros import topics
from lfd_ros.client import call as client_call

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


class Sim:
    """A sim_bridge process and a client node that tracks the arm, the clock and reports."""

    def __init__(self, tmp: Path, *extra: str) -> None:
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState, TimeReference
        from std_msgs.msg import Bool
        from trajectory_msgs.msg import JointTrajectory

        from lfd_msgs.msg import TrajectoryOutcome
        from lfd_msgs.srv import ResetSim
        self.proc = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.sim_bridge', '--ros-args',
                                 '-p', 'real_time_factor:=1.0', *extra], tmp / 'sim.log')
        rclpy.init()
        self.node = Node('test_safety_client')
        self.q: dict[str, float] = {}
        self.clock: list[tuple[float, float]] = []
        self.applied: list[Any] = []
        self.outcomes: list[Any] = []
        n = self.node
        n.create_subscription(JointState, topics.JOINT_STATES, self._joints, 10)
        n.create_subscription(Clock, topics.CLOCK, lambda m: self.clock.append(
            (m.clock.sec + m.clock.nanosec * 1e-9, time.monotonic())), 10)
        n.create_subscription(TimeReference, '/lfd/sim/estop_applied', self.applied.append,
                              LATCHED)
        n.create_subscription(TrajectoryOutcome, '/lfd/joint_trajectory/outcome',
                              self.outcomes.append, 10)
        self.traj_pub = n.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, 10)
        self.estop_pub = n.create_publisher(Bool, topics.ESTOP, LATCHED)
        self.reset = n.create_client(ResetSim, topics.SIM_RESET)
        wait_for(lambda: 'R_ELBOW_P' in self.q and self.traj_pub.get_subscription_count(),
                 60, step=self.spin, what='the simulation')

    def _joints(self, m: Any) -> None:
        self.q.update(zip(m.name, m.position, strict=False))
        self.t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9

    def spin(self) -> None:
        rclpy.spin_once(self.node, timeout_sec=0.02)

    def run_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of simulation time."""
        t0 = self.t
        wait_for(lambda: self.t >= t0 + seconds, 30 + seconds, step=self.spin,
                 what=f'{seconds} s of sim time')

    def send(self, target: float, seconds: float, stamp: float = 0.0) -> None:
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        m = JointTrajectory(joint_names=['R_ELBOW_P'])
        m.header.stamp.sec = int(stamp)
        m.header.stamp.nanosec = int((stamp % 1) * 1e9)
        m.points = [JointTrajectoryPoint(positions=[target], time_from_start=Duration(
            sec=int(seconds), nanosec=int((seconds % 1) * 1e9)))]
        self.traj_pub.publish(m)

    def estop(self, engaged: bool) -> Any:
        from std_msgs.msg import Bool
        n = len(self.applied)
        self.estop_pub.publish(Bool(data=engaged))
        wait_for(lambda: len(self.applied) > n, 10, step=self.spin, what='the e-stop report')
        return self.applied[-1]

    def close(self) -> tuple[int, str]:
        self.node.destroy_node()
        rclpy.try_shutdown()
        return self.proc.stop(), self.proc.output()


@pytest.fixture
def sim(tmp_path: Path) -> Any:
    s = Sim(tmp_path, '-p', 'constraints.goal_time:=0.5', '-p',
            'constraints.R_ELBOW_P.goal:=0.02')
    yield s
    _code, log = s.close()      # the exit code at SIGINT is issue 14 item 8 (another branch)
    assert 'Traceback' not in log, log


def test_estop_halts_within_one_control_period_and_refuses_until_cleared(sim: Sim) -> None:
    q0 = sim.q['R_ELBOW_P']
    sim.send(q0 - 1.5, 3.0)                              # 0.5 rad/s
    sim.run_for(1.0)
    assert sim.q['R_ELBOW_P'] < q0 - 0.3                 # moving
    rep = sim.estop(True)
    assert rep.source == 'engaged'
    applied = rep.header.stamp.sec + rep.header.stamp.nanosec * 1e-9
    checked = rep.time_ref.sec + rep.time_ref.nanosec * 1e-9
    assert 0.0 <= applied - checked <= 0.010              # one loop of the sim: <= 10 ms
    sim.run_for(0.3)
    held = sim.q['R_ELBOW_P']
    sim.run_for(1.5)                                     # the trajectory would have gone on
    assert abs(sim.q['R_ELBOW_P'] - held) < 0.01
    assert sim.q['R_ELBOW_P'] > q0 - 1.2                 # it never got where it was going
    sim.send(q0, 0.5)                                    # refused while engaged
    sim.run_for(1.0)
    assert abs(sim.q['R_ELBOW_P'] - held) < 0.01
    assert 'emergency stop is engaged' in sim.proc.output()
    assert sim.estop(False).source == 'cleared'
    sim.send(q0, 0.5)
    sim.run_for(1.2)
    assert abs(sim.q['R_ELBOW_P'] - q0) < 0.03           # accepted again


def test_trajectory_outcomes_end_in_the_past_and_limits(sim: Sim) -> None:
    q0 = sim.q['R_ELBOW_P']
    sim.send(q0 - 0.3, 0.5)
    wait_for(lambda: sim.outcomes, 20, step=sim.spin, what='a trajectory outcome')
    out = sim.outcomes[-1]
    assert out.arrived and list(out.joint_names) == ['R_ELBOW_P']
    assert out.position_errors[0] <= 0.02 and list(out.goal_tolerances) == [0.02]
    # a target beyond the limits (range [-2.53, 0]) is refused, and one ending in the past
    sim.send(1.0, 0.5)
    if sim.t < 2.0:
        sim.run_for(2.0 - sim.t)
    sim.send(q0, 0.2, stamp=sim.t - 1.0)                 # ended 0.8 s ago
    wait_for(lambda: 'ends in the past' in sim.proc.output()
             and 'outside its limits' in sim.proc.output(), 20, step=sim.spin,
             what='both refusals in the log')
    # a trajectory the arm cannot follow in time violates its goal tolerance
    n = len(sim.outcomes)
    sim.send(-2.4, 0.01)                                 # within [-2.53, 0], in 10 ms
    wait_for(lambda: len(sim.outcomes) > n, 20, step=sim.spin, what='a second outcome')
    assert not sim.outcomes[-1].arrived and 'goal tolerance violated' in sim.outcomes[-1].message


def test_a_refused_reset_leaves_the_clock_alone(sim: Sim) -> None:
    from lfd_msgs.srv import ResetSim
    wait_for(sim.reset.service_is_ready, 30, step=sim.spin, what='the reset service')
    sim.clock.clear()
    for _ in range(5):
        req = ResetSim.Request()
        req.parameters.object_pose.position.x = 9.0          # off the table: refused
        req.parameters.object_pose.orientation.w = 1.0
        reply = client_call(sim.node, sim.reset, req, 10)
        assert not reply.success and 'off the table' in reply.message
    sim.run_for(0.5)
    steps = [b[0] - a[0] for a, b in zip(sim.clock, sim.clock[1:], strict=False)]
    assert steps and max(steps) < 0.3, max(steps)       # no jump of the clock


@pytest.fixture
def server(tmp_path: Path) -> Any:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'core' / 'skills'))
    from rclpy.action import ActionClient
    from rclpy.node import Node
    from test_skill_server import robot_task

    from lfd_msgs.action import ExecuteTask
    from lfd_msgs.srv import PlanSkill

    from lfd_ros.io.skill_store import SkillStore
    task, kw, p = robot_task()
    SkillStore(tmp_path / 'lib.db').save_task(task)
    # the default robot with a hand speed limit of 2 cm/s: every plan of the task exceeds it
    from lfd_ros.sim.robots import ROBOTS_DIR
    text = (ROBOTS_DIR / 'default.yaml').read_text()
    assert 'max_hand_speed: 1.5 ' in text
    robot = tmp_path / 'slow_default.yaml'
    robot.write_text(text.replace('max_hand_speed: 1.5 ', 'max_hand_speed: 0.02 '))
    proc = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.skill_server', '--ros-args', '-p',
                        f'robot:={robot}', '-p', f'library:={tmp_path / "lib.db"}', '-p',
                        'trajectory_topic:=/test_safety/joint_trajectory'],
                       tmp_path / 'skill_server.log')
    rclpy.init()
    node = Node('test_safety_server_client')
    action = ActionClient(node, ExecuteTask, topics.EXECUTE_TASK)
    plan = node.create_client(PlanSkill, topics.PLAN_SKILL)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.02)  # noqa: E731
    wait_for(lambda: action.server_is_ready() and plan.service_is_ready(), 60, step=spin,
             what='the skill server')
    try:
        yield node, action, plan, proc, task, kw, p, spin
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        code = proc.stop()
    assert code == 0 and 'Traceback' not in proc.output(), proc.output()


def _goal(task: Any, p: Any, **kw: Any) -> Any:
    from lfd_msgs.action import ExecuteTask
    g = ExecuteTask.Goal(task=task.name, **kw)
    g.parameters.object_pose.position.x, g.parameters.object_pose.position.y = p[0] + 0.09, p[1]
    g.parameters.object_pose.position.z = p[2]
    g.parameters.object_pose.orientation.w = 1.0
    g.parameters.goal_pose.position.x, g.parameters.goal_pose.position.y = p[0] + 0.13, p[1] + 0.1
    g.parameters.goal_pose.position.z = p[2]
    g.parameters.goal_pose.orientation.w = 1.0
    return g


def _run(node: Any, action: Any, goal: Any, spin: Any, cancel: bool = False) -> tuple[Any, float]:
    fut = action.send_goal_async(goal)
    wait_for(fut.done, 30, step=spin, what='the goal answer')
    handle = fut.result()
    assert handle.accepted
    t0 = time.monotonic()
    if cancel:
        handle.cancel_goal_async()
    res = handle.get_result_async()
    wait_for(res.done, 60, step=spin, what='the result')
    return res.result(), time.monotonic() - t0


def test_execution_refused_without_a_simulation_and_under_the_estop(server: Any) -> None:
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from std_msgs.msg import Bool
    node, action, plan, proc, task, kw, p, spin = server
    out, _ = _run(node, action, _goal(task, p), spin)
    assert not out.result.success and 'no sim_bridge is in the graph' in out.result.message
    params = AsyncParameterClient(node, 'skill_server')
    wait_for(lambda: params.services_are_ready(), 20, step=spin, what='parameter services')
    fut = params.set_parameters([Parameter('execution_enabled', Parameter.Type.BOOL, True)])
    wait_for(fut.done, 20, step=spin, what='set execution_enabled')
    estop = node.create_publisher(Bool, topics.ESTOP, LATCHED)
    estop.publish(Bool(data=True))
    time.sleep(0.5)
    out, _ = _run(node, action, _goal(task, p), spin)
    assert not out.result.success and 'emergency stop is engaged' in out.result.message
    estop.publish(Bool(data=False))
    time.sleep(0.5)
    # a cancel while planning (20 x slower: thousands of IK samples) is honoured at once
    out, waited = _run(node, action, _goal(task, p, duration_scale=20.0), spin, cancel=True)
    assert out.status == 5 and out.result.message == 'cancelled while planning', out  # CANCELED
    assert waited < 2.0, waited          # the 0.5 s target; was 21 s before (issue 14)


def test_plans_faster_than_the_robot_allows_are_refused(server: Any) -> None:
    from lfd_msgs.srv import PlanSkill
    node, action, plan, proc, task, kw, p, spin = server
    for req in (PlanSkill.Request(skill=task.skills[0].name), PlanSkill.Request(task=task.name)):
        reply = client_call(node, plan, req, 60)
        assert not reply.success, reply.message
        assert "above the robot's max_hand_speed 0.02 m/s" in reply.message
    for bad, text in ((PlanSkill.Request(skill=task.skills[0].name, duration=1e9, dt=1e-9),
                       'duration'),
                      (PlanSkill.Request(skill=task.skills[0].name, duration=500.0, dt=1e-4),
                       'samples')):
        reply = client_call(node, plan, bad, 20)
        assert not reply.success and text in reply.message, reply.message
    assert proc.alive()
