r"""The simulated world: a robot in the stick-grasp scene under joint PD + gravity compensation.

Every physics step (1 kHz) each actuated joint gets the torque

.. math::

    \tau = K_p (q^* - q) + K_d (\dot q^* - \dot q) + b(q, \dot q)

where :math:`b` is MuJoCo's bias force ``qfrc_bias`` (gravity, Coriolis and centrifugal terms,
Eq. (1) of [1]_), so that a robot at rest holds any pose with zero tracking error. Commands
:math:`q^*, \dot q^*` come, in increasing priority, from the gripper commands (ramped), the
Cartesian teleoperation (:mod:`lfd_ros.sim.teleop`), and the running joint trajectory
(:mod:`lfd_ros.sim.trajectory`); joints nobody commands hold their position.

References
----------
.. [1] E. Todorov, T. Erez and Y. Tassa, "MuJoCo: A physics engine for model-based control",
   IROS 2012.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from lfd_ros.core.kinematics import IKResult
from lfd_ros.sim import scene as scene_mod
from lfd_ros.sim.description import robot_kinematics
from lfd_ros.sim.errors import SimError
from lfd_ros.sim.physics import Physics
from lfd_ros.sim.robots import RobotConfig, load_robot
from lfd_ros.sim.scene import SceneConfig
from lfd_ros.sim.teleop import CartesianTeleop
from lfd_ros.sim.trajectory import JointTrajectory, TrajectoryController


@dataclass(frozen=True)
class GripperReading:
    hand: str
    opening: float
    command: float
    in_contact: bool
    grip_force: float
    contact_fingers: int


class SimWorld:
    """Robot + scene + controllers, stepped at the model's timestep (1 ms).

    ``robot`` is a :class:`RobotConfig` or a robot name; ``scene`` a :class:`SceneConfig`
    (default: the robot config's scene). Reads: :meth:`joint_state`, :meth:`wrench`,
    :meth:`imu`, :meth:`hand_pose`, :meth:`hand_twist`, :meth:`gripper`, :meth:`object_pose`,
    :meth:`goal_pose`. Commands: :meth:`set_hand_target`, :meth:`set_gripper`,
    :meth:`set_trajectory`, :meth:`set_joint_targets`.
    """

    def __init__(self, robot: RobotConfig | str = 'default', scene: SceneConfig | None = None,
                 *, gripper_rate: float = 2.0, jvrc1_dir: str | None = None,
                 max_qvel: float = 200.0) -> None:
        cfg = load_robot(robot, jvrc1_dir=jvrc1_dir) if isinstance(robot, str) else robot
        self.scene = scene if scene is not None else scene_mod.scene_config(cfg)
        model = scene_mod.build_model(cfg, self.scene)
        self.physics = Physics(model, max_qvel=max_qvel)
        self.kin = robot_kinematics(cfg)    # the MJCF, with the URDF's limits if any
        self.joint_names = list(self.kin.joint_names)
        self.robot = cfg.with_gains_from_model(self.joint_names)
        m = model
        jid = [self.physics.joint_id(n) for n in self.joint_names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid], dtype=int)
        self._dadr = np.array([m.jnt_dofadr[j] for j in jid], dtype=int)
        index = {n: i for i, n in enumerate(self.joint_names)}
        act_joint, gear, lo, hi = [], [], [], []
        for a in range(m.nu):
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                continue
            name = m.joint(int(m.actuator_trnid[a, 0])).name
            if name not in index:
                continue
            act_joint.append(index[name])
            gear.append(m.actuator_gear[a, 0])
            limited = bool(m.actuator_ctrllimited[a])
            lo.append(m.actuator_ctrlrange[a, 0] if limited else -np.inf)
            hi.append(m.actuator_ctrlrange[a, 1] if limited else np.inf)
        self._act_ids = np.array([a for a in range(m.nu)
                                  if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                                  and m.joint(int(m.actuator_trnid[a, 0])).name in index])
        self._act = np.array(act_joint, dtype=int)
        self._gear = np.array(gear)
        self._ctrl_lo, self._ctrl_hi = np.array(lo), np.array(hi)
        self.actuated = [self.joint_names[i] for i in self._act]
        gains = np.array([self.robot.gain(n) for n in self.actuated])
        self._kp, self._kd = gains[:, 0], gains[:, 1]
        self._act_qadr, self._act_dadr = self._qadr[self._act], self._dadr[self._act]
        self._tau, self._tmp = np.zeros(len(self._act)), np.zeros(len(self._act))
        self.trajectory = TrajectoryController(self.actuated)
        self.teleop = CartesianTeleop(self.kin, self.robot.arms)
        self.gripper_rate = float(gripper_rate)
        self._grip_idx = {h: index[g.joint] for h, g in self.robot.grippers.items()}
        self._grip_cmd = dict.fromkeys(self.robot.grippers, 0.0)
        self._grip_goal = dict.fromkeys(self.robot.grippers, 0.0)
        self._finger_geoms = {h: self._geoms_of(g.fingers) for h, g in self.robot.grippers.items()}
        robot_bodies = {int(m.jnt_bodyid[j]) for j in jid} | {self.physics.body_id(cfg.base_body)}
        self._robot_geoms = {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in
                             _subtree(m, robot_bodies)}
        self._stick_geom = self.physics.geom_id(scene_mod.STICK_GEOM)
        self._stick_qadr = int(m.jnt_qposadr[self.physics.joint_id(scene_mod.STICK_JOINT)])
        self._stick_dadr = int(m.jnt_dofadr[self.physics.joint_id(scene_mod.STICK_JOINT)])
        self._goal_mocap = int(m.body_mocapid[self.physics.body_id(scene_mod.GOAL_BODY)])
        self._root_qadr = None
        if cfg.floating:
            self._root_qadr = int(m.jnt_qposadr[self.physics.joint_id('root')])
        self.q_cmd = np.zeros(len(self.joint_names))
        self.qd_cmd = np.zeros(len(self.joint_names))
        self.paused = False
        self.reset()

    # -------------------------------------------------------------- set-up
    def _geoms_of(self, bodies: Sequence[str]) -> frozenset[int]:
        m = self.physics.model
        ids = {self.physics.body_id(b) for b in bodies}
        return frozenset(g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in ids)

    def home(self) -> np.ndarray:
        """Home configuration (config ``home``, 0 elsewhere, clipped to the limits)."""
        q = np.zeros(len(self.joint_names))
        for name, value in self.robot.home.items():
            if name in self.joint_names:
                q[self.joint_names.index(name)] = value
        for hand, g in self.robot.grippers.items():
            q[self._grip_idx[hand]] = g.open
        return np.clip(q, np.where(np.isfinite(self.kin.lower), self.kin.lower, -1e9),
                       np.where(np.isfinite(self.kin.upper), self.kin.upper, 1e9))

    def reset(self, *, object_pose: Sequence[float] | np.ndarray | None = None,
              goal_pose: Sequence[float] | np.ndarray | None = None,
              q: Sequence[float] | np.ndarray | None = None) -> None:
        """Robot at home (or ``q``), stick and goal at the given poses (default: the scene's)."""
        obj = self.scene.check_pose(object_pose if object_pose is not None
                                    else self.scene.object(), 'object pose')
        goal = self.scene.check_pose(goal_pose if goal_pose is not None
                                     else self.scene.goal(), 'goal pose')
        q0 = self.home() if q is None else np.asarray(q, dtype=float)
        if q0.shape != (len(self.joint_names),):
            msg = f'q has {q0.shape[0]} values, the robot has {len(self.joint_names)} joints'
            raise SimError(msg)
        with self.physics.reset_context() as ph:
            d = ph.data
            if self._root_qadr is not None:
                d.qpos[self._root_qadr:self._root_qadr + 7] = self.robot.base_pose
            d.qpos[self._qadr] = q0
            _apply_joint_equalities(ph.model, d)
            d.qpos[self._stick_qadr:self._stick_qadr + 7] = obj
            d.mocap_pos[self._goal_mocap] = goal[:3]
            d.mocap_quat[self._goal_mocap] = goal[3:]
        self.object_start = obj
        self.goal = goal
        self.q_cmd = self.physics.data.qpos[self._qadr].copy()
        self.qd_cmd = np.zeros_like(q0)
        self.trajectory.cancel()
        self.teleop.reset()
        for hand, g in self.robot.grippers.items():
            c = 0.0 if abs(g.closed - g.open) < 1e-12 else \
                float(np.clip((q0[self._grip_idx[hand]] - g.open) / (g.closed - g.open), 0, 1))
            self._grip_cmd[hand] = self._grip_goal[hand] = c

    # ------------------------------------------------------------ commands
    @property
    def time(self) -> float:
        return self.physics.time

    def set_gripper(self, hand: str, command: float) -> None:
        """Gripper command 0 (open) .. 1 (closed); the finger target ramps at ``gripper_rate``."""
        if hand not in self._grip_goal:
            msg = f'unknown hand {hand!r}; valid: {sorted(self._grip_goal)}'
            raise SimError(msg)
        if not np.isfinite(command):
            msg = f'gripper command must be finite, got {command}'
            raise SimError(msg)
        if self._grip_cmd[hand] != self._grip_cmd[hand]:   # NaN: a trajectory had the gripper
            g = self.robot.grippers[hand]
            span = g.closed - g.open
            now = (self.q_cmd[self._grip_idx[hand]] - g.open) / span if span else 0.0
            self._grip_cmd[hand] = float(np.clip(now, 0.0, 1.0))
        self._grip_goal[hand] = float(np.clip(command, 0.0, 1.0))

    def set_hand_target(self, hand: str, pos: Sequence[float] | np.ndarray,
                        quat_wxyz: Sequence[float] | np.ndarray | None = None) -> IKResult:
        """Cartesian target of ``hand``'s end-effector site (world frame), solved by IK."""
        if hand not in self.robot.arms:
            msg = f'unknown hand {hand!r}; valid: {sorted(self.robot.arms)}'
            raise SimError(msg)
        return self.teleop.set_target(hand, pos, quat_wxyz, self.time, self.q_cmd)

    def set_trajectory(self, traj: JointTrajectory) -> str:
        """Run ``traj`` (JointTrajectoryController semantics); TrajectoryError if invalid."""
        kind = self.trajectory.set(traj, self.time, self.q_cmd[self._act], self.qd_cmd[self._act])
        self.teleop.release(traj.joint_names)
        for hand, g in self.robot.grippers.items():
            if g.joint in traj.joint_names:
                self._grip_goal[hand] = self._grip_cmd[hand] = float('nan')
        return kind

    def halt(self) -> None:
        """Stop every motion from the next control step (the emergency stop): the running
        trajectory and teleop ramps dropped, each actuated joint held at its measured position
        with zero velocity, the grippers where they are."""
        self.trajectory.cancel()
        self.teleop.reset()
        self.q_cmd[self._act] = self.physics.data.qpos[self._act_qadr]
        self.qd_cmd[:] = 0.0
        for hand, g in self.robot.grippers.items():
            cmd = self._grip_cmd[hand]
            if cmd == cmd:          # ramping: stop where it is (NaN: held by q_cmd)
                self._grip_goal[hand] = cmd
                self.q_cmd[self._grip_idx[hand]] = g.target(cmd)

    def hold_trajectory(self) -> list[str]:
        """Stop following the running trajectory (its sender is gone: JTC's hold on a lost
        goal): each of its arm joints held at its measured position with zero velocity, a
        gripper joint at its current command (a grasp keeps its grip); teleop and the other
        joints untouched. Returns the joints held (empty without a running trajectory)."""
        index = self.trajectory.active_joints
        if not len(index):
            return []
        self.trajectory.cancel()
        grippers = set(self._grip_idx.values())
        for i in index:
            j = int(self._act[i])
            if j not in grippers:
                self.q_cmd[j] = self.physics.data.qpos[self._act_qadr[i]]
            self.qd_cmd[j] = 0.0
        return [self.actuated[int(i)] for i in index]

    def actuated_positions(self) -> np.ndarray:
        """Measured positions of the actuated joints (``actuated`` order)."""
        result: np.ndarray = self.physics.data.qpos[self._act_qadr].copy()
        return result

    def set_joint_targets(self, targets: dict[str, float]) -> None:
        """Hold the named joints at fixed targets (a step command)."""
        for name, value in targets.items():
            if name not in self.joint_names:
                msg = f'unknown joint {name!r}'
                raise SimError(msg)
            self.q_cmd[self.joint_names.index(name)] = float(value)
            self.qd_cmd[self.joint_names.index(name)] = 0.0
        self.teleop.release(list(targets))

    # -------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` control+physics steps (PhysicsError on divergence).

        The PD law of the module docstring is evaluated with preallocated buffers and scalar
        gripper ramps: per step it costs a few microseconds of Python beside ``mj_step``.
        """
        ph = self.physics
        m, d = ph.model, ph.data
        ramp = self.gripper_rate * ph.timestep
        grippers = [(hand, self._grip_idx[hand], g.open, g.closed - g.open)
                    for hand, g in self.robot.grippers.items()]
        q_cmd, qd_cmd = self.q_cmd, self.qd_cmd
        act, qadr, dadr = self._act, self._act_qadr, self._act_dadr
        kp, kd, gear = self._kp, self._kd, self._gear
        lo, hi, ctrl_ids = self._ctrl_lo, self._ctrl_hi, self._act_ids
        tau, tmp = self._tau, self._tmp
        teleop, trajectory = self.teleop, self.trajectory
        for _ in range(n):
            now = d.time
            for hand, idx, open_, span in grippers:
                goal = self._grip_goal[hand]
                if goal != goal:        # NaN: the gripper joint follows a trajectory
                    continue
                cur = self._grip_cmd[hand]
                if cur != goal:
                    cur = min(goal, cur + ramp) if goal > cur else max(goal, cur - ramp)
                    self._grip_cmd[hand] = cur
                q_cmd[idx] = open_ + cur * span
                qd_cmd[idx] = 0.0
            teleop.sample(now, q_cmd, qd_cmd)
            sample = trajectory.sample(now)
            if sample is not None:
                rows, p, v, _ = sample
                q_cmd[act[rows]] = p
                qd_cmd[act[rows]] = v
            # tau = kp (q* - q) + kd (qd* - qd) + qfrc_bias, then clipped to the ctrl range
            np.subtract(q_cmd.take(act), d.qpos.take(qadr), out=tau)
            tau *= kp
            np.subtract(qd_cmd.take(act), d.qvel.take(dadr), out=tmp)
            tmp *= kd
            tau += tmp
            tau += d.qfrc_bias.take(dadr)
            tau /= gear
            np.clip(tau, lo, hi, out=tau)
            d.ctrl[ctrl_ids] = tau
            mujoco.mj_step(m, d)
        ph.check()

    # ----------------------------------------------------------------- reads
    def joint_state(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Names, positions, velocities and efforts (actuator torques) of every robot joint."""
        d = self.physics.data
        return (self.joint_names, d.qpos[self._qadr].copy(), d.qvel[self._dadr].copy(),
                d.qfrc_actuator[self._dadr].copy())

    def wrench(self, sensor: str) -> tuple[np.ndarray, np.ndarray]:
        """Force and torque of a config wrench sensor, in its site frame."""
        s = self.robot.wrench_sensors[sensor]
        return self.physics.sensor(s.force), self.physics.sensor(s.torque)

    def imu(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """IMU orientation ``[w, x, y, z]``, angular velocity and linear acceleration."""
        imu = self.robot.imu
        if imu is None:
            msg = f'robot {self.robot.name!r} has no IMU'
            raise SimError(msg)
        _, quat = self.physics.site_pose(imu.site)
        return quat, self.physics.sensor(imu.gyro), self.physics.sensor(imu.accelerometer)

    def hand_pose(self, hand: str) -> tuple[np.ndarray, np.ndarray]:
        return self.physics.site_pose(self.robot.ee_site[hand])

    def hand_twist(self, hand: str) -> tuple[np.ndarray, np.ndarray]:
        """World-frame linear and angular velocity of the hand's site."""
        return self.physics.site_velocity(self.robot.ee_site[hand])

    def gripper(self, hand: str) -> GripperReading:
        """Opening (m), command, contact with a scene object and grip force (N) of a gripper."""
        g = self.robot.grippers[hand]
        ph = self.physics
        ia, ib = self._opening_ids[hand]
        a, b = ph.data.xpos[ia], ph.data.xpos[ib]
        opening = float(np.linalg.norm(a - b)) - g.opening_offset
        force, fingers = self._finger_contacts(hand)
        cmd = self._grip_goal[hand]
        return GripperReading(hand, opening, float(cmd) if cmd == cmd else float('nan'),
                              fingers > 0, force, fingers)

    @functools.cached_property
    def _opening_ids(self) -> dict[str, tuple[int, int]]:
        """The ids of the two bodies whose distance is each gripper's opening."""
        return {h: (self.physics.body_id(g.opening_bodies[0]),
                    self.physics.body_id(g.opening_bodies[1]))
                for h, g in self.robot.grippers.items()}

    def _finger_contacts(self, hand: str) -> tuple[float, int]:
        """Total normal force of finger contacts on non-robot geoms, and how many fingers touch.

        The contacts' geoms are read as two lists (a ``d.contact[i]`` view per contact cost
        twice as much, at 500 Hz for each hand)."""
        m, d = self.physics.model, self.physics.data
        n = d.ncon
        if n == 0:
            return 0.0, 0
        g1s, g2s = d.contact.geom1[:n].tolist(), d.contact.geom2[:n].tolist()
        geoms, robot = self._finger_geoms[hand], self._robot_geoms
        total = 0.0
        touching: set[int] = set()
        wrench = np.empty(6)
        for i, (g1, g2) in enumerate(zip(g1s, g2s, strict=True)):
            if g1 in geoms and g2 not in robot:
                finger = g1
            elif g2 in geoms and g1 not in robot:
                finger = g2
            else:
                continue
            mujoco.mj_contactForce(m, d, i, wrench)
            total += abs(float(wrench[0]))
            touching.add(int(m.geom_bodyid[finger]))
        return total, len(touching)

    def object_pose(self) -> np.ndarray:
        """The stick's pose ``[x, y, z, qw, qx, qy, qz]``."""
        result: np.ndarray = self.physics.data.qpos[self._stick_qadr:self._stick_qadr + 7].copy()
        return result

    def object_velocity(self) -> np.ndarray:
        result: np.ndarray = self.physics.data.qvel[self._stick_dadr:self._stick_dadr + 6].copy()
        return result

    def goal_pose(self) -> np.ndarray:
        d = self.physics.data
        return np.concatenate([d.mocap_pos[self._goal_mocap], d.mocap_quat[self._goal_mocap]])

    def stick_touches_table(self) -> bool:
        d = self.physics.data
        table = self.physics.geom_id(scene_mod.TABLE_GEOM)
        pair = {table, self._stick_geom}
        return any({int(d.contact[i].geom1), int(d.contact[i].geom2)} == pair
                   for i in range(d.ncon))

    def describe(self) -> dict[str, Any]:
        return {'robot': self.robot.name, 'joints': len(self.joint_names),
                'actuated': len(self.actuated), 'timestep': self.physics.timestep}


def _apply_joint_equalities(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """Set joints coupled by joint equalities (mimic fingers) to their polynomial value."""
    for e in range(m.neq):
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not m.eq_active0[e]:
            continue
        j1, j2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        c = m.eq_data[e, :5]
        if j2 < 0:
            d.qpos[m.jnt_qposadr[j1]] = c[0]
            continue
        x = d.qpos[m.jnt_qposadr[j2]] - m.qpos0[m.jnt_qposadr[j2]]
        value = c[0] + c[1] * x + c[2] * x ** 2 + c[3] * x ** 3 + c[4] * x ** 4
        d.qpos[m.jnt_qposadr[j1]] = m.qpos0[m.jnt_qposadr[j1]] + value


def _subtree(m: mujoco.MjModel, roots: set[int]) -> set[int]:
    """Bodies in the subtrees of ``roots``."""
    out = set(roots)
    changed = True
    while changed:
        changed = False
        for b in range(m.nbody):
            if b not in out and int(m.body_parentid[b]) in out and b != 0:
                out.add(b)
                changed = True
    return out
