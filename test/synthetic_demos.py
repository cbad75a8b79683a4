"""Synthetic demonstration bags for the feature tests: known signals in every message type.

Signals (t in s from the start, ``phase`` of the 8 stick-grasp phases by time):

- joints ``R_ELBOW_P`` = ``amp * sin(2 pi f t)``, ``R_SHOULDER_P`` = ``0.5 t``, ``L_ELBOW_P``
  constant 0.3 (a still joint); velocity and effort likewise known.
- the right gripper opens 0.08 m, closes to 0.0 during ``grasp .. place``; grip force 10 N then.
- right-hand wrench force_z = grip force; pose and twist of the right hand follow the elbow.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.io import bags

PHASES = ('approach', 'pre_grasp', 'grasp', 'lift', 'transport', 'place', 'release', 'retreat')
JOINTS = ('R_SHOULDER_P', 'R_ELBOW_P', 'L_ELBOW_P')
NS = 1_000_000_000


def _header(t_ns: int, frame: str = 'world') -> Any:
    header = bags.message_class('std_msgs/msg/Header')
    time = bags.message_class('builtin_interfaces/msg/Time')
    return header(stamp=time(sec=t_ns // NS, nanosec=t_ns % NS), frame_id=frame)


def _vec(x: float, y: float, z: float) -> Any:
    return bags.message_class('geometry_msgs/msg/Vector3')(x=float(x), y=float(y), z=float(z))


def _quat(w: float, x: float, y: float, z: float) -> Any:
    return bags.message_class('geometry_msgs/msg/Quaternion')(x=float(x), y=float(y), z=float(z),
                                                             w=float(w))


def signals(t: np.ndarray, *, amp: float = 0.4, freq: float = 0.3,
            duration: float = 4.0) -> dict[str, np.ndarray]:
    """The known feature values at times ``t`` (s from the start)."""
    closed = (t >= 0.3 * duration) & (t < 0.75 * duration)
    return {
        'joint/R_SHOULDER_P/position': 0.5 * t,
        'joint/R_ELBOW_P/position': amp * np.sin(2 * np.pi * freq * t),
        'joint/L_ELBOW_P/position': np.full_like(t, 0.3),
        'joint/R_ELBOW_P/velocity': amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t),
        'right_hand/gripper_opening': np.where(closed, 0.0, 0.08),
        'right_hand/grip_force': np.where(closed, 10.0, 0.0),
        'wrench/right_hand/force_z': np.where(closed, 10.0, 0.0),
        'right_hand/position_x': 0.3 + 0.1 * np.sin(2 * np.pi * freq * t),
        'imu/linear_acceleration_z': np.full_like(t, 9.81),
    }


def demo_messages(*, duration: float = 4.0, rate: float = 200.0, start_ns: int = 5 * NS,
                  amp: float = 0.4, freq: float = 0.3, flip_quaternion: bool = True,
                  demo_id: str = 'demo_0', with_cartesian: bool = True,
                  nan_at: float | None = None) -> Iterator[tuple[str, str, int, Any]]:
    """Messages of one synthetic demonstration, every topic at ``rate`` Hz (stamps in headers)."""
    js_cls = bags.message_class('sensor_msgs/msg/JointState')
    wr_cls = bags.message_class('geometry_msgs/msg/WrenchStamped')
    w_cls = bags.message_class('geometry_msgs/msg/Wrench')
    imu_cls = bags.message_class('sensor_msgs/msg/Imu')
    ps_cls = bags.message_class('geometry_msgs/msg/PoseStamped')
    pose_cls = bags.message_class('geometry_msgs/msg/Pose')
    pt_cls = bags.message_class('geometry_msgs/msg/Point')
    ts_cls = bags.message_class('geometry_msgs/msg/TwistStamped')
    tw_cls = bags.message_class('geometry_msgs/msg/Twist')
    gr_cls = bags.message_class('lfd_msgs/msg/GripperState')
    ph_cls = bags.message_class('lfd_msgs/msg/DemoPhase')
    n = int(duration * rate) + 1
    phase = -1
    for i in range(n):
        t = i / rate
        t_ns = start_ns + round(t * NS)
        s = {k: float(v[0]) for k, v in signals(np.array([t]), amp=amp, freq=freq,
                                                 duration=duration).items()}
        k = min(int(t / duration * len(PHASES)), len(PHASES) - 1)
        if k != phase:
            phase = k
            yield ('/lfd/demo_phase', 'lfd_msgs/msg/DemoPhase', t_ns,
                   ph_cls(header=_header(t_ns), demo_id=demo_id, index=k, phase=PHASES[k]))
        pos = np.array([s['joint/R_SHOULDER_P/position'], s['joint/R_ELBOW_P/position'],
                        s['joint/L_ELBOW_P/position']])
        if nan_at is not None and abs(t - nan_at) < 0.5 / rate:
            pos[1] = np.nan
        vel = np.array([0.5, s['joint/R_ELBOW_P/velocity'], 0.0])
        yield ('/joint_states', 'sensor_msgs/msg/JointState', t_ns,
               js_cls(header=_header(t_ns), name=list(JOINTS), position=pos, velocity=vel,
                      effort=np.array([1.0, 2.0 * pos[1], 0.0])))
        yield ('/lfd/wrench/right_hand', 'geometry_msgs/msg/WrenchStamped', t_ns,
               wr_cls(header=_header(t_ns, 'rh_force'),
                      wrench=w_cls(force=_vec(0.0, 0.0, s['wrench/right_hand/force_z']),
                                   torque=_vec(0.01, 0.0, 0.0))))
        imu_q = (1.0, 0.0, 0.0, 0.0)
        yield ('/lfd/imu', 'sensor_msgs/msg/Imu', t_ns,
               imu_cls(header=_header(t_ns, 'imu'), orientation=_quat(*imu_q),
                       orientation_covariance=np.zeros(9),
                       angular_velocity=_vec(0.0, 0.0, 0.0),
                       angular_velocity_covariance=np.zeros(9),
                       linear_acceleration=_vec(0.0, 0.0, 9.81),
                       linear_acceleration_covariance=np.zeros(9)))
        if with_cartesian:
            ang = 0.5 * t  # rotation about z; the quaternion sign flips every other sample
            sign = -1.0 if (flip_quaternion and i % 2) else 1.0
            q = sign * np.array([np.cos(ang / 2), 0.0, 0.0, np.sin(ang / 2)])
            yield ('/lfd/right_hand/pose', 'geometry_msgs/msg/PoseStamped', t_ns,
                   ps_cls(header=_header(t_ns),
                          pose=pose_cls(position=pt_cls(x=s['right_hand/position_x'], y=-0.2,
                                                        z=0.9),
                                        orientation=_quat(*q))))
            yield ('/lfd/right_hand/twist', 'geometry_msgs/msg/TwistStamped', t_ns,
                   ts_cls(header=_header(t_ns),
                          twist=tw_cls(linear=_vec(0.1, 0.0, 0.0), angular=_vec(0.0, 0.0, 0.5))))
        yield ('/lfd/right_hand/gripper', 'lfd_msgs/msg/GripperState', t_ns,
               gr_cls(header=_header(t_ns), hand='right',
                      opening=s['right_hand/gripper_opening'],
                      command=1.0 if s['right_hand/grip_force'] > 0 else 0.0,
                      in_contact=s['right_hand/grip_force'] > 0,
                      grip_force=s['right_hand/grip_force']))


def write_demo_bag(path: Path, *, task: str = 'stick_grasp', demo_id: str = 'demo_0',
                   robot: str = 'synthetic', **kwargs: Any) -> Path:
    """Write one synthetic demonstration bag with lfd metadata."""
    meta = {'task': task, 'demo_id': demo_id, 'robot': robot,
            'parameters': {'object_pose': [0.4, -0.2, 0.8, 1.0, 0.0, 0.0, 0.0],
                           'goal_pose': [0.4, 0.1, 0.8, 1.0, 0.0, 0.0, 0.0]},
            'outcome': {'success': True, 'message': 'placed'}, 'notes': 'synthetic'}
    return bags.write_bag(path, demo_messages(demo_id=demo_id, **kwargs), metadata=meta)


def time_warp(n: int, rng: np.random.Generator, strength: float = 0.15) -> np.ndarray:
    """A random monotone map of ``[0, 1]`` onto itself sampled at ``n`` points."""
    knots = np.linspace(0.0, 1.0, 6)
    inc = rng.uniform(1.0 - strength * 3, 1.0 + strength * 3, size=5).clip(0.2)
    vals = np.concatenate([[0.0], np.cumsum(inc)])
    vals /= vals[-1]
    return np.interp(np.linspace(0.0, 1.0, n), knots, vals)


def template(u: np.ndarray) -> np.ndarray:
    """A task-like shape on ``u`` in [0, 1]: a plateau, a bump and a step."""
    return (np.where((u > 0.3) & (u < 0.7), 1.0, 0.0) + 0.5 * np.sin(2 * np.pi * u)
            + 0.3 * np.exp(-((u - 0.85) / 0.05) ** 2))


def known_answer_demos(n_demos: int = 5, *, seed: int = 0, rate: float = 50.0,
                       duration: tuple[float, float] = (6.0, 9.0)) -> list[Any]:
    """Demonstrations with features of known relevance.

    ``warped``: the shared template under random time warps (relevant); ``warped_noisy``: the
    same with a little noise; ``offset``: the template delayed by a random time offset (up to
    0.6 s, within the DTW band); ``noise``: white noise; ``walk``: independent random walks;
    ``still``: constant (a joint that does not move).
    """
    from lfd_ros.core.demo import Demonstration
    rng = np.random.default_rng(seed)
    demos = []
    for k in range(n_demos):
        n = int(rng.uniform(*duration) * rate)
        t = np.arange(n) / rate
        u = time_warp(n, rng)
        shift = rng.uniform(0.0, 0.6) / (n / rate)
        cols = {
            'warped': template(u),
            'warped_noisy': template(u) + 0.05 * rng.standard_normal(n),
            'offset': template(np.clip(np.linspace(0, 1, n) - shift, 0, 1)),
            'noise': rng.standard_normal(n),
            'walk': np.cumsum(rng.standard_normal(n)),
            'still': np.full(n, 0.3),
        }
        demos.append(Demonstration(name=f'demo_{k}', task='synthetic', robot='synthetic', t=t,
                                   features=np.column_stack(list(cols.values())),
                                   feature_names=tuple(cols)))
    return demos
