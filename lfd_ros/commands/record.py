"""``lfd record TASK --episodes N``: record a session of demonstrations, episode by episode.

For each episode the simulation is reset to the next configuration (``/lfd/sim/reset``: the
seeded grid/random configurations of the stick-grasp task, or the ones given in ``--configs``),
a countdown runs, the recorder records (``/lfd/recorder/start`` / ``stop``) while the person
demonstrates, and then the person keeps (k or Enter), re-records (r: same configuration again)
or discards (d or Backspace: on to the next one) the episode; Esc or Ctrl-C stops the session.

Inputs (``--input``): ``keyboard`` (the keys of ``lfd teleop keyboard``; Enter ends the episode),
``device`` (a ``lfd_teleop_device`` node or any other publisher drives the hand; Enter or
``--duration`` ends the episode) and ``scripted`` (no input device: the scripted teleoperator's
state machine, :class:`lfd_ros.sim.demonstrator.StickGraspDemonstrator`, drives the hand and ends
the episode; it publishes the ground-truth phases like ``teleop_demonstrator``).

The session is kept in ``--session`` (default ``.lfd_record/<task>.json``), written atomically
after every decision and at the start of every recording: a session that was interrupted,
even killed, resumes where it stopped when the same command is run again (the bag of an episode
cut short is deleted); ``--restart`` starts over.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lfd_ros.commands import CommandError
from lfd_ros.commands.teleop import BACKSPACE, ENTER, ESC, SPACE, key_command, parse_keys

NAME = 'record'
HELP = 'record N demonstrations of a task, episode by episode (keep / re-record / discard)'
INPUTS = ('keyboard', 'device', 'scripted')


class Interrupted(Exception):  # noqa: N818 - control flow (the session ends), not an error
    """The person ended the session (Esc, Ctrl-C, SIGTERM)."""


_SIGNALLED: list[int] = []    # the SIGINT / SIGTERM received, not yet acted on


def on_signal(signum: int, frame: object) -> None:
    """SIGINT / SIGTERM: noted, and acted on at the next safe point (:func:`check_signal`),
    never raised inside rclpy's executor (an exception there can leave it unable to take the
    StopRecording reply the clean-up waits for). A second signal interrupts at once."""
    if _SIGNALLED:
        raise KeyboardInterrupt
    _SIGNALLED.append(signum)


def check_signal() -> None:
    """Raise :class:`Interrupted` when a SIGINT or SIGTERM came (:func:`on_signal`)."""
    if _SIGNALLED:
        raise Interrupted


# ---------------------------------------------------------------------------- session (ROS-free)
@dataclass
class Episode:
    index: int
    status: str            # kept | discarded
    bag_path: str = ''
    outcome: dict[str, Any] = field(default_factory=dict)


@dataclass
class Session:
    """The state of a recording session, saved as JSON after every change."""

    task: str
    episodes: int
    configs: list[dict[str, Any]]
    done: list[Episode] = field(default_factory=list)
    in_progress: str = ''       # bag of the episode being recorded now (deleted on resume)

    @property
    def next_index(self) -> int:
        return len(self.done)

    @property
    def kept(self) -> list[Episode]:
        return [e for e in self.done if e.status == 'kept']

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + '.tmp')
        data = asdict(self)
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> Session:
        try:
            data = json.loads(path.read_text())
            done = [Episode(**e) for e in data.pop('done')]
            return cls(**data, done=done)
        except (OSError, ValueError, TypeError, KeyError) as err:
            raise CommandError(f'session file {path} is unreadable ({err}); use --restart '
                               'to start a new session') from err


def session_for(path: Path, task: str, episodes: int, configs: list[dict[str, Any]], *,
                restart: bool) -> Session:
    """The session to go on with: the saved one when it matches, else a new one."""
    if path.exists() and not restart:
        s = Session.load(path)
        if s.task != task or s.episodes != episodes or s.configs != configs:
            raise CommandError(
                f'session file {path} holds a session of task {s.task!r} with {s.episodes} '
                f'episodes (other configurations); use --restart to start over or --session '
                'for another file')
        return s
    return Session(task, episodes, configs)


def task_configs(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The episodes' configurations: ``--configs`` (JSON list of {object_pose, goal_pose}) or
    the seeded ones of the stick-grasp task."""
    if args.configs:
        p = Path(args.configs)
        try:
            data = json.loads(p.read_text())
        except (OSError, ValueError) as err:
            raise CommandError(f'--configs {p}: cannot read a JSON list ({err})') from err
        if not isinstance(data, list) or len(data) < args.episodes:
            raise CommandError(f'--configs {p}: expected a list of at least {args.episodes} '
                               f'configurations, got {len(data) if isinstance(data, list) else 0}')
        out = []
        for i, c in enumerate(data[:args.episodes]):
            if not isinstance(c, dict) or not all(
                    isinstance(c.get(k), list) and len(c[k]) == 7
                    for k in ('object_pose', 'goal_pose')):
                raise CommandError(f'--configs {p}: entry {i} needs object_pose and goal_pose '
                                   '(7 numbers each: x y z qw qx qy qz)')
            out.append({'demo_id': str(c.get('demo_id', f'demo_{i:03d}')),
                        'object_pose': [float(v) for v in c['object_pose']],
                        'goal_pose': [float(v) for v in c['goal_pose']],
                        'seed': int(c.get('seed', i))})
        return out
    from lfd_ros.sim.robots import load_robot
    from lfd_ros.sim.scene import scene_config
    from lfd_ros.sim.task import default_configs, random_configs
    scene = scene_config(load_robot(args.robot))
    cfgs = (random_configs(scene, args.episodes, seed=args.seed) if args.random
            else default_configs(scene, args.episodes, seed=args.seed))
    return [{'demo_id': c.demo_id, 'object_pose': [float(v) for v in c.object_pose],
             'goal_pose': [float(v) for v in c.goal_pose], 'seed': int(c.seed)} for c in cfgs]


def delete_bag(path: str) -> None:
    from lfd_ros.nodes.teleop_hand import discard_bag
    if path and Path(path).exists() and not discard_bag(path):
        raise CommandError(f'cannot delete {path}: not a bag directory')


# ------------------------------------------------------------------------------ arguments
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('task')
    parser.add_argument('--episodes', type=int, required=True, help='episodes to keep or drop')
    parser.add_argument('--input', choices=INPUTS, default='keyboard')
    parser.add_argument('--seed', type=int, default=0, help='seed of the configurations')
    parser.add_argument('--random', action='store_true',
                        help='seeded random configurations (default: the 3 x 3 grid first)')
    parser.add_argument('--configs', help='JSON list of {object_pose, goal_pose} per episode')
    parser.add_argument('--countdown', type=float, default=3.0, help='seconds before recording')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='end each episode after this many seconds (0: by Enter / script)')
    parser.add_argument('--decide', choices=['ask', 'keep'], default='ask',
                        help='ask after each episode (default), or keep every one')
    parser.add_argument('--session', help='session file (default .lfd_record/TASK.json)')
    parser.add_argument('--restart', action='store_true', help='ignore a saved session')
    parser.add_argument('--hand', default='right', choices=['right', 'left'])
    parser.add_argument('--robot', default='default')
    parser.add_argument('--speed', type=float, default=0.08, help='keyboard: m/s')
    parser.add_argument('--yaw-rate', type=float, default=0.6, help='keyboard: rad/s')
    parser.add_argument('--key-hold', type=float, default=0.15, help='keyboard: s per press')
    parser.add_argument('--wait', type=float, default=15.0,
                        help='seconds to wait for sim_bridge and the recorder')


# ------------------------------------------------------------------------------- terminal
class Terminal:
    """Keys from stdin in cbreak mode (None when stdin is not a terminal)."""

    def __init__(self) -> None:
        self.fd = sys.stdin.fileno()
        self.tty = os.isatty(self.fd)
        self._saved: Any = None

    def __enter__(self) -> Terminal:
        if self.tty:
            import termios
            import tty
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._saved is not None:
            import termios
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)

    def keys(self) -> list[str]:
        check_signal()
        if not self.tty or not select.select([self.fd], [], [], 0.0)[0]:
            return []
        data = os.read(self.fd, 64)
        if not data:
            raise Interrupted
        return parse_keys(data)


def say(text: str, *, end: str = '\n') -> None:
    sys.stdout.write('\r' + text + '\x1b[K' + end if sys.stdout.isatty() else text + '\n')
    sys.stdout.flush()


# ------------------------------------------------------------------------------------ run
def run(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise CommandError(f'--episodes must be >= 1, got {args.episodes}')
    from lfd_ros.io.recording import check_name
    try:
        check_name(args.task, 'task')
    except Exception as err:
        raise CommandError(str(err)) from err
    term = Terminal()
    if (args.input == 'keyboard' or args.decide == 'ask') and not term.tty:
        raise CommandError(f'--input {args.input} --decide {args.decide} needs a terminal; '
                           'use --input scripted|device --decide keep without one')
    if args.input == 'device' and args.duration <= 0 and not term.tty:
        raise CommandError('--input device without a terminal needs --duration')
    configs = task_configs(args)
    path = Path(args.session or Path('.lfd_record') / f'{args.task}.json')
    session = session_for(path, args.task, args.episodes, configs, restart=args.restart)
    if session.in_progress:
        say(f'deleting the bag of the episode cut short: {session.in_progress}')
        delete_bag(session.in_progress)
        session.in_progress = ''
        session.save(path)
    if session.next_index >= args.episodes:
        say(f'session {path} is complete: {len(session.kept)} kept of {args.episodes}')
        return 0
    if session.done:
        say(f'resuming {path} at episode {session.next_index + 1}/{args.episodes} '
            f'({len(session.kept)} kept)')
    import signal
    _SIGNALLED.clear()
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    recorder = Recording(args)
    try:
        with term:
            recorder.wait_ready()
            while session.next_index < args.episodes:
                episode(recorder, term, session, path, args)
    except (KeyboardInterrupt, Interrupted):
        recorder.abort(session, path)
        say(f'interrupted: {len(session.kept)} kept, {args.episodes - session.next_index} '
            f'episodes to go; run the same command to resume')
        return 130
    finally:
        recorder.close()
    say(f'session complete: {len(session.kept)} kept of {args.episodes}: '
        + ' '.join(e.bag_path for e in session.kept))
    return 0


def episode(rec: Recording, term: Terminal, session: Session, path: Path,
            args: argparse.Namespace) -> None:
    """Record episode ``session.next_index`` until it is kept or discarded."""
    i = session.next_index
    cfg = session.configs[i]
    while True:
        rec.reset(cfg, ready=args.input == 'scripted')
        end = time.monotonic() + args.countdown
        while time.monotonic() < end:
            say(f'episode {i + 1}/{args.episodes}: recording in {end - time.monotonic():.0f} s',
                end='')
            rec.spin(0.1)
            if ESC in term.keys():  # noqa: SIM118 - the key presses read now, not a dict
                raise Interrupted
        bag = rec.start(cfg, i)
        session.in_progress = bag
        session.save(path)
        outcome = rec.demonstrate(term, cfg, i)
        bag = rec.stop(outcome)
        decision = 'keep' if args.decide == 'keep' else ask(rec, term, i, args.episodes, bag)
        if decision == 'rerecord':
            delete_bag(bag)
            session.in_progress = ''
            session.save(path)
            say(f'episode {i + 1}: deleted, again')
            continue
        if decision == 'discard':
            delete_bag(bag)
            session.done.append(Episode(i, 'discarded', '', outcome))
        else:
            session.done.append(Episode(i, 'kept', bag, outcome))
        session.in_progress = ''
        session.save(path)
        say(f'episode {i + 1}/{args.episodes}: {session.done[-1].status}'
            + (f' {bag}' if decision == 'keep' else ''))
        return


def ask(rec: Recording, term: Terminal, i: int, n: int, bag: str) -> str:
    say(f'episode {i + 1}/{n} recorded ({bag}): [k]eep (Enter), [r]e-record, [d]iscard '
        '(Backspace), Esc quit', end='')
    while True:
        for key in term.keys():  # noqa: SIM118 - the key presses read now
            if key in ('k', ENTER):
                return 'keep'
            if key == 'r':
                return 'rerecord'
            if key in ('d', BACKSPACE):
                return 'discard'
            if key == ESC:
                raise Interrupted
        rec.spin(0.02)


class Recording:
    """The ROS side of a session: reset, recorder, and the inputs that drive the hand."""

    def __init__(self, args: argparse.Namespace) -> None:
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter

        from lfd_msgs.msg import DemoPhase, GripperState, RecorderStatus
        from lfd_msgs.srv import ResetSim, StartRecording, StopRecording

        from lfd_ros import topics
        from lfd_ros.nodes import conversions as conv
        from lfd_ros.nodes.teleop_hand import HandTeleop, scene_workspace
        self.args = args
        self.conv = conv
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)   # Ctrl-C: our cleanup
        self.node = Node('lfd_record', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, args.input == 'scripted')])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        n = self.node
        self.reset_client = n.create_client(ResetSim, topics.SIM_RESET)
        self.start_client = n.create_client(StartRecording, topics.RECORDER_START)
        self.stop_client = n.create_client(StopRecording, topics.RECORDER_STOP)
        self.teleop = None
        if args.input == 'keyboard':
            self.teleop = HandTeleop(n, args.hand, scene_workspace(args.robot, hand=args.hand),
                                     timeout=args.key_hold)
        self.state: dict[str, Any] = {'object': None, 'object_t': -1.0, 'hand': None,
                                      'grip': None, 'status': None}
        n.create_subscription(PoseStamped, topics.OBJECT_POSE, self._object, 10)
        n.create_subscription(PoseStamped, topics.hand_pose(args.hand), self._hand, 10)
        n.create_subscription(GripperState, topics.gripper_state(args.hand),
                              lambda m: self.state.__setitem__('grip', m), 10)
        n.create_subscription(RecorderStatus, topics.RECORDER_STATUS,
                              lambda m: self.state.__setitem__('status', m), 10)
        self.phase_pub = n.create_publisher(DemoPhase, topics.DEMO_PHASE, 10)
        self.target_pub = n.create_publisher(PoseStamped, topics.teleop_target(args.hand), 10)
        from std_msgs.msg import Float64
        self.gripper_pub = n.create_publisher(Float64, topics.teleop_gripper(args.hand), 10)
        self.bag = ''
        self.recording = False

    def _hand(self, msg: Any) -> None:
        self.state['hand'] = self.conv.pose_to_array(msg.pose)

    def _object(self, msg: Any) -> None:
        self.state['object'] = self.conv.pose_to_array(msg.pose)
        self.state['object_t'] = self.conv.stamp_to_sec(msg.header.stamp)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            check_signal()
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def call(self, client: Any, request: Any, timeout: float, what: str) -> Any:
        """Call a service of the graph (``what`` serves it), spinning this command's executor."""
        from lfd_ros.client import ClientTimeoutError, call
        try:
            return call(None, client, request, 30.0, spinner=self.executor,
                        ready_timeout=timeout)
        except ClientTimeoutError as err:
            raise CommandError(f'{err} (is the {what} running?)') from None

    def wait_ready(self) -> None:
        end = time.monotonic() + self.args.wait
        for client, what in ((self.reset_client, 'sim_bridge'), (self.start_client, 'recorder'),
                             (self.stop_client, 'recorder')):
            while not client.service_is_ready():
                if time.monotonic() > end:
                    raise CommandError(f'no {what} serves {client.srv_name} after '
                                       f'{self.args.wait:.0f} s (start the graph: lfd launch '
                                       'launch/graph.launch.yaml)')
                self.spin(0.05)

    def _params(self, cfg: dict[str, Any]) -> Any:
        from lfd_msgs.msg import TaskParameters
        return self.conv.task_parameters(cfg['object_pose'], cfg['goal_pose'], TaskParameters)

    def reset(self, cfg: dict[str, Any], *, ready: bool) -> None:
        from lfd_msgs.srv import ResetSim
        req = ResetSim.Request(parameters=self._params(cfg), ready=ready)
        res = self.call(self.reset_client, req, self.args.wait, 'sim_bridge')
        if not res.success:
            raise CommandError(f'simulation reset failed: {res.message}')
        if self.teleop is not None:          # the reset opened the gripper, moved the hand
            self.teleop.integrator.resync()
            self.teleop.gripper.closed = False
        self.spin(0.3)

    def start(self, cfg: dict[str, Any], index: int) -> str:
        from lfd_msgs.srv import StartRecording
        req = StartRecording.Request(task=self.args.task, demo_id=f'{index:03d}',
                                     parameters=self._params(cfg), robot=self.args.robot,
                                     notes=f'lfd record --input {self.args.input}')
        res = self.call(self.start_client, req, self.args.wait, 'recorder')
        if not res.success:
            raise CommandError(f'the recorder did not start: {res.message}')
        self.bag, self.recording = res.bag_path, True
        return str(res.bag_path)

    def stop(self, outcome: dict[str, Any] | None = None) -> str:
        from lfd_msgs.srv import StopRecording
        req = StopRecording.Request()
        if outcome:
            req.outcome.success = bool(outcome.get('success', False))
            req.outcome.message = str(outcome.get('message', ''))
            req.outcome.max_lift = float(outcome.get('max_lift', 0.0))
            req.outcome.place_error = float(outcome.get('place_error', float('nan')))
        res = self.call(self.stop_client, req, self.args.wait, 'recorder')
        self.recording = False
        if not res.success:
            raise CommandError(f'the recorder did not stop cleanly: {res.message}')
        return str(res.bag_path or self.bag)

    def abort(self, session: Session, path: Path) -> None:
        """Interrupted: close and delete the bag being recorded; the session is kept."""
        try:
            if self.recording:
                bag = self.stop()
                delete_bag(bag)
            elif session.in_progress:
                delete_bag(session.in_progress)
        except CommandError as err:
            say(f'while stopping: {err}')
        session.in_progress = ''
        session.save(path)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown()

    # --------------------------------------------------------------- inputs
    def _status(self, i: int, t0: float) -> str:
        st = self.state['status']
        extra = ''
        if st is not None and st.recording:
            rate = st.messages / st.duration if st.duration > 0 else 0.0
            extra = f' | recorder {st.messages} msgs {rate:.0f} msg/s dropped {st.dropped}'
        return (f'episode {i + 1}/{self.args.episodes} REC {time.monotonic() - t0:5.1f} s'
                f'{extra} | Enter ends')

    def demonstrate(self, term: Terminal, cfg: dict[str, Any], i: int) -> dict[str, Any]:
        """Until the episode ends; returns the scripted outcome (empty for a person)."""
        if self.args.input == 'scripted':
            return self._scripted(term, cfg, i)
        t0 = time.monotonic()
        last = 0.0
        while True:
            for key in term.keys():  # noqa: SIM118 - the key presses read now
                if key == ESC:
                    raise Interrupted
                if key == ENTER:
                    return {}
                if self.teleop is not None:
                    cmd = key_command(key, self.args.speed, self.args.yaw_rate)
                    if cmd is not None:
                        self.teleop.command(cmd)
                    elif key == SPACE:
                        self.teleop.toggle_gripper()
            self.executor.spin_once(timeout_sec=0.005)
            now = time.monotonic()
            if self.args.duration > 0 and now - t0 >= self.args.duration:
                return {}
            if now - last > 0.2:
                say(self._status(i, t0), end='')
                last = now

    def _scripted_operator(self, cfg: dict[str, Any]) -> tuple[Any, Any, Any]:
        """The configuration of ``cfg``, its scripted teleoperator and its outcome monitor."""
        import numpy as np

        from lfd_ros.sim.demonstrator import StickGraspDemonstrator, Variation
        from lfd_ros.sim.robots import load_robot
        from lfd_ros.sim.scene import scene_config
        from lfd_ros.sim.task import OutcomeMonitor, TaskConfig
        robot = load_robot(self.args.robot)
        scene = scene_config(robot)
        config = TaskConfig(cfg['demo_id'], tuple(cfg['object_pose']), tuple(cfg['goal_pose']),
                            int(cfg['seed']))
        demo = StickGraspDemonstrator(config, rest_z=scene.rest_z, hand=self.args.hand,
                                      variation=Variation(),
                                      rng=np.random.default_rng(config.seed))
        monitor = OutcomeMonitor(config.object_pose, config.goal_pose, scene.rest_z)
        return config, demo, monitor

    def _observe(self) -> Any:
        """What the scripted teleoperator sees: the latest stick pose and gripper state."""
        from lfd_ros.sim.demonstrator import Observation
        g = self.state['grip']
        fingers = 0 if g is None or not g.in_contact else (2 if g.grip_force > 0.5 else 1)
        return Observation(tuple(self.state['object']), fingers,
                           0.0 if g is None else g.opening)

    def _send(self, cmd: Any, t: float, demo_id: str) -> None:
        """Publish the scripted command ``cmd`` at ``t`` (s), and its phase when it changed."""
        from builtin_interfaces.msg import Time
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Float64

        from lfd_msgs.msg import DemoPhase
        stamp = self.conv.sec_to_stamp(t, Time)
        msg = self.conv.array_to_pose_stamped([*cmd.position, *cmd.quat_wxyz], stamp,
                                              PoseStamped)
        self.target_pub.publish(msg)
        self.gripper_pub.publish(Float64(data=float(cmd.gripper)))
        if cmd.phase_changed:
            self.phase_pub.publish(self.conv.demo_phase(demo_id, cmd.phase_index,
                                                        cmd.phase, stamp, DemoPhase))

    def _scripted(self, term: Terminal, cfg: dict[str, Any], i: int) -> dict[str, Any]:
        config, demo, monitor = self._scripted_operator(cfg)
        clock = self.node.get_clock()

        def now() -> float:
            return clock.now().nanoseconds / 1e9

        t_start = now()
        while (self.state['hand'] is None or self.state['object'] is None
               or self.state['object_t'] < t_start):
            self.spin(0.02)
        t0 = time.monotonic()
        t = now()
        hand = self.state['hand']
        cmd = demo.start(t, hand[:3], hand[3:], self._observe())
        self._send(cmd, t, config.demo_id)
        phase = cmd.phase
        last_draw, done_at = 0.0, None
        while True:
            for key in term.keys():  # noqa: SIM118 - the key presses read now
                if key == ESC:
                    raise Interrupted
            self.spin(0.01)
            t = now()
            obs = self._observe()
            monitor.update(phase, obs.object_pose, obs.fingers_touching)
            if done_at is None:
                cmd = demo.update(t, obs)
                phase = cmd.phase
                self._send(cmd, t, config.demo_id)
                if cmd.done:
                    done_at = t
            elif t >= done_at + 0.5:
                return monitor.result(obs.object_pose, obs.fingers_touching).as_dict()
            if self.args.duration > 0 and time.monotonic() - t0 >= self.args.duration:
                return monitor.result(obs.object_pose, obs.fingers_touching).as_dict()
            if time.monotonic() - last_draw > 0.2:
                say(self._status(i, t0).replace(' | Enter ends', f' | scripted: {phase}'),
                    end='')
                last_draw = time.monotonic()
