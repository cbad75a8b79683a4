"""``teleop_demonstrator``: the scripted teleoperator, performing the stick-grasp task over DDS.

Thin: the FSM is :class:`lfd_ros.sim.demonstrator.StickGraspDemonstrator` and the episode (what
the teleoperator sees, and the judgement) :class:`lfd_ros.sim.episode.Episode`, fed from the
stick pose and GripperState topics. For each configuration (the 3 x 3 grid, or seeded random
ones) the node resets the simulation (``/lfd/sim/reset``), starts the recorder when one serves
``/lfd/recorder/start``, drives the hand through the Cartesian teleoperation topics only, publishes
the ground-truth phase on ``/lfd/demo_phase`` at each change and the outcome on
``/lfd/demo_outcome`` (transient local; ``bag_path`` is not a field of DemoOutcome: the recorder's
status names the bag), then stops the recorder with the outcome. It runs on simulation time. Each
outcome is also printed on stdout as one ``lfd-outcome: {json}`` line (for people reading the
log; programs read the topic). Its parts: teleop_demonstrator_plan.py, _streams.py.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from lfd_msgs.srv import ResetSim

from lfd_ros import LfdError, topics
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes import teleop_demonstrator_plan as plan
from lfd_ros.nodes import teleop_demonstrator_streams as streams
from lfd_ros.nodes.specs.teleop_demonstrator import TeleopDemonstratorParams
from lfd_ros.sim.demonstrator import Command, Variation
from lfd_ros.sim.episode import Episode
from lfd_ros.sim.person_demo import Operator
from lfd_ros.sim.robots import load_robot
from lfd_ros.sim.task import TaskConfig

_NO_RESPONSE = object()     # a service call that ended without a response


class TeleopDemonstratorNode(Node):
    """Runs ``count`` demonstrations one after the other, then reports ``finished``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('teleop_demonstrator', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, True)], **kwargs)
        self.params = p = params.declare(self, TeleopDemonstratorParams)
        self.robot = robot = load_robot(p.robot, jvrc1_dir=p.jvrc1_dir or None)
        self.hand = robot.grasp_hand
        self.task, self.plan = p.task, plan.demo_plan(p, robot)
        self.spec, self.scene, self.configs = self.plan.spec, self.plan.scene, self.plan.configs
        self.variation = Variation() if p.variation else Variation.none()
        self._create_interfaces(p.rate)
        # after the interfaces: recorder_wait (the wall time to discover the recorder) starts
        # once its clients exist (started before them, test_demos_as_person went on without
        # the recorder in 4 of 5 runs)
        self.state = 'wait'
        self.index = 0
        self._future: Future | None = None
        self._deadline = 0.0
        self._reset_t = 0.0
        self._wall0 = time.monotonic()
        self._use_recorder = False
        self.demo: Operator | None = None
        self.episode = Episode(hand=self.hand, rest_z=self.scene.rest_z,
                               monitor=self.spec.make_monitor if self.spec else None)
        self.outcomes: list[dict[str, Any]] = []
        self.finished = False
        self.get_logger().info(f'{len(self.configs)} demonstrations of {self.task!r} on '
                               f'{robot.name!r} ({self.hand} hand)')

    def _create_interfaces(self, rate: float) -> None:
        """The teleoperation and event publishers, the state subscriptions, the simulation and
        recorder clients, the FSM's timer at ``rate`` Hz."""
        self.out = streams.Teleoperation(self, self.hand)
        # the latest state, read by readers no executor spins (teleop_demonstrator_streams)
        self.obs = streams.Observations(self.hand)
        self.readers = streams.LatestReaders(self, self.obs.streams())
        self.reset_client = self.create_client(ResetSim, topics.SIM_RESET)
        self.recorder = streams.RecorderCalls(self, task=self.task, robot=self.robot.name,
                                              notes=self.params.notes,
                                              as_person=self.params.as_person)
        self.create_timer(1.0 / rate, self.timer_callback)

    def destroy_node(self) -> None:
        """Destroy the state readers' node too."""
        self.readers.destroy()
        super().destroy_node()

    # ---------------------------------------------------------------- helpers
    def _send(self, cmd: Command, now: float) -> None:
        ph = self.out.send(cmd, now, None if self.params.as_person
                           else lambda: self.configs[self.index].demo_id)
        if ph is not None:
            self.get_logger().info(f'{ph.demo_id}: {cmd.phase}')

    # -------------------------------------------------------------- the FSM
    def timer_callback(self) -> None:
        try:
            self.readers.take()
            self._tick()
        except LfdError as err:
            self.get_logger().error(f'demonstration failed: {err}')
            self._finish_demo(plan.failure_outcome(err))

    def _tick(self) -> None:
        """One step of the demonstration FSM: the handler of the current state (``wait``,
        ``resetting``, ``settling``, ``starting``, ``begin``, ``running``, ``after``,
        ``stopping``; ``finished`` has none)."""
        now = self.get_clock().now().nanoseconds / 1e9
        config = self.configs[self.index] if self.index < len(self.configs) else None
        handler = getattr(self, f'_on_{self.state}', None)
        if handler is not None:
            handler(now, config)

    def _done(self) -> Any:
        """The answer of the pending service call (None while it is pending)."""
        if not self._future or not self._future.done():
            return None
        res = self._future.result()
        return _NO_RESPONSE if res is None else res

    def _on_wait(self, now: float, config: TaskConfig | None) -> None:
        """Once the simulation (and the recorder, unless ``never``) serves: reset the scene."""
        if now <= 0 or not self.reset_client.service_is_ready():
            return
        use = plan.use_recorder(self.params.recorder, self.recorder.serving,
                                waited=time.monotonic() - self._wall0,
                                wait=self.params.recorder_wait, first=self.index == 0)
        if use is None:
            return
        self._use_recorder = use
        assert config is not None
        self._future = self.reset_client.call_async(
            conv.reset_request(streams.params_msg(config), ResetSim.Request))
        self.state = 'resetting'

    def _on_resetting(self, now: float, config: TaskConfig | None) -> None:
        res = self._done()
        if res is None:
            return
        if res is _NO_RESPONSE or not res.success:
            msg = f'reset failed: {getattr(res, "message", "no response")}'
            raise LfdError(msg)
        self._reset_t = now
        self.state = 'settling'

    def _on_settling(self, now: float, config: TaskConfig | None) -> None:
        """Settled (and a fresh object pose): start the recorder, if one is used."""
        settled = self._reset_t + self.params.settle
        if now < settled or self.obs.sync.object_t < self._reset_t + 0.05:
            return
        assert config is not None
        if not self._use_recorder:
            self.state = 'begin'
            return
        self._future = self.recorder.start(config.demo_id, streams.params_msg(config))
        self.state = 'starting'

    def _on_recorder(self, now: float, config: TaskConfig | None) -> None:
        """The recorder's answer (states ``starting`` and ``stopping``). A failure is a warning:
        a recorder that did not start is not used for this demonstration; the bag of a clean
        stop goes into the outcome's record. Then the teleoperator begins, or the next one."""
        res = self._done()
        if res is None:
            return
        starting = self.state == 'starting'
        if res is _NO_RESPONSE or not res.success:
            self.get_logger().warning(
                f'recorder did not {"start" if starting else "stop cleanly"}: '
                f'{getattr(res, "message", "no response")}')
            if starting:
                self._use_recorder = False
        elif not starting and res.bag_path:
            self.outcomes[-1]['bag_path'] = res.bag_path
        if starting:
            self.state = 'begin'
        else:
            self._next()

    _on_starting = _on_stopping = _on_recorder

    def _on_begin(self, now: float, config: TaskConfig | None) -> None:
        """The teleoperator of this configuration takes over the hand."""
        hand = self.obs.hand_pose
        assert config is not None and hand is not None
        self.demo = plan.make_teleoperator(self.plan, config, hand=self.hand,
                                           style=self.params.style, variation=self.variation)
        obs = self.episode.initialize(self.obs.world, config)
        cmd = self.demo.start(now, hand[:3], hand[3:], obs)
        self._send(cmd, now)
        self.state = 'running'

    def _on_running(self, now: float, config: TaskConfig | None) -> None:
        assert self.demo is not None
        obs = self.episode.observe(self.obs.world, judge=self.obs.sync.synchronized())
        cmd = self.demo.update(now, obs)
        self._send(cmd, now)
        if cmd.done:
            self._deadline = now + self.params.after
            self.state = 'after'

    def _on_after(self, now: float, config: TaskConfig | None) -> None:
        if now < self._deadline:
            return
        self.episode.observe(self.obs.world, judge=self.obs.sync.synchronized())
        self._finish_demo(self.episode.outcome().as_dict())

    def _finish_demo(self, outcome: dict[str, Any]) -> None:
        config = self.configs[min(self.index, len(self.configs) - 1)]
        warning = self.obs.sync.take_warning(config.demo_id)
        if warning is not None:
            self.get_logger().warning(warning)
        msg = self.out.outcome(config.demo_id, outcome, streams.params_msg(config),
                               self.get_clock().now().to_msg())
        self.outcomes.append(plan.outcome_record(
            config, outcome, self.demo.timeline if self.demo is not None else None))
        self.get_logger().info(f'{config.demo_id}: {"success" if msg.success else "FAILED"} - '
                               f'{msg.message}')
        if self._use_recorder and self.state in ('after', 'running', 'begin'):
            self._future = self.recorder.stop(msg)
            self.state = 'stopping'
            return
        self._next()

    def _next(self) -> None:
        print(plan.outcome_line(self.outcomes[-1]), flush=True)
        self.index += 1
        if self.index >= len(self.configs):
            self.state = 'finished'
            self.finished = True
        else:
            self.state = 'wait'


def _until_finished(node: TeleopDemonstratorNode, stop: runtime.StopRequest) -> int:
    """Wait for the last demonstration (or a stop): 0, or 3 when one failed its task."""
    while not stop.is_set() and not node.finished:
        time.sleep(0.05)
    return plan.exit_code(node.outcomes, stopped=stop.is_set())


COMPONENT = runtime.Component(TeleopDemonstratorNode, 'teleop_demonstrator',
                              loop=_until_finished)
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
