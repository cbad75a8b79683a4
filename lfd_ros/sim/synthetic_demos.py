r"""Synthetic stick-grasp demonstrations with ground-truth phases (tests and benchmarks).

Stands in for recorded bags until the simulator writes them: the right hand follows the
stick-grasp phases (approach, pre_grasp, grasp, lift, transport, place, release, retreat),
each moving phase a minimum-jerk movement :math:`s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`
between jittered via points, the gripper closes during ``grasp`` and opens during ``release``,
the grip force rises on contact and falls on release, the stick moves with the hand while held.
Seven joint positions are a fixed smooth map of the hand position; the left hand and the IMU
carry only noise and slow drift (irrelevant features). Everything random comes from the
``np.random.Generator`` passed in.
"""

from __future__ import annotations

import numpy as np

from lfd_ros.core.demo import Demonstration

PHASES = ('approach', 'pre_grasp', 'grasp', 'lift', 'transport', 'place', 'release', 'retreat')
DURATIONS = (2.0, 1.2, 0.8, 1.0, 2.0, 1.2, 0.8, 1.5)


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    result: np.ndarray = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    return result


def _phase_paths(rng: np.random.Generator, rate: float, durs: list[float],
                 targets: dict[str, np.ndarray],
                 start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand's path phase by phase (minimum jerk to each phase's target, jittered), each
    sample's phase index and the gripper closure (0 open .. 1 closed)."""
    pieces, phases, grip = [], [], []
    pos = start
    for k, (ph, d) in enumerate(zip(PHASES, durs, strict=False)):
        n = max(int(round(d * rate)), 2)
        tau = np.arange(1, n + 1) / n
        tgt = targets[ph] + rng.normal(0, 0.01, 3)
        if ph in ('grasp', 'release'):
            tgt = pos
        s = _min_jerk(tau)[:, None]
        pieces.append(pos + s * (tgt - pos))
        pos = tgt
        phases.append(np.full(n, k))
        if ph == 'grasp':
            grip.append(_min_jerk(tau))
        elif ph == 'release':
            grip.append(1.0 - _min_jerk(tau))
        else:
            grip.append(np.full(n, 1.0 if ph in ('lift', 'transport', 'place') else 0.0))
    return np.vstack(pieces), np.concatenate(phases), np.concatenate(grip)


def _object_path(hand: np.ndarray, contact: np.ndarray, obj: np.ndarray) -> np.ndarray:
    """The object: static before the grasp, with the hand while held, static after the
    release."""
    obj_pos = np.empty_like(hand)
    last = obj.copy()
    for i in range(len(hand)):
        if contact[i]:
            last = hand[i]
        obj_pos[i] = last
    return obj_pos


def synthetic_stick_grasp(rng: np.random.Generator, *, rate: float = 100.0,
                          name: str = 'synthetic', noise: float = 0.002) -> Demonstration:
    """One synthetic demonstration (see the module docstring), sampled at ``rate`` Hz."""
    speed = rng.uniform(0.8, 1.25)
    durs = [d * speed * rng.uniform(0.85, 1.15) for d in DURATIONS]
    obj = np.array([0.45, -0.2, 0.80]) + rng.uniform(-0.05, 0.05, 3) * [1, 1, 0]
    goal = np.array([0.40, 0.15, 0.80]) + rng.uniform(-0.05, 0.05, 3) * [1, 1, 0]
    start = np.array([0.15, -0.35, 0.95])
    up = np.array([0.0, 0.0, 0.15])
    back = np.array([-0.10, 0.0, 0.0])
    targets = {'approach': obj + back + up * 0.3, 'pre_grasp': obj, 'grasp': obj,
               'lift': obj + up, 'transport': goal + up, 'place': goal, 'release': goal,
               'retreat': goal + back + up}
    hand, phases, closure = _phase_paths(rng, rate, durs, targets, start)
    n_samples = len(hand)
    t = np.arange(n_samples) / rate
    hand = hand + 0.0005 * np.sin(2 * np.pi * 7.0 * t)[:, None] + rng.normal(0, noise / 4,
                                                                             hand.shape)
    opening = 0.08 * (1.0 - closure) + rng.normal(0, 0.001, n_samples)
    contact = closure > 0.6
    force = np.where(contact, 8.0 + rng.normal(0, 0.3, n_samples), 0.0)
    force = force + np.abs(rng.normal(0, 0.05, n_samples))
    obj_pos = _object_path(hand, contact, obj)
    vel = np.gradient(hand, 1.0 / rate, axis=0) + rng.normal(0, noise, hand.shape)
    mix = rng.normal(0, 1.0, (3, 7))
    joints = np.tanh(hand @ mix) + rng.normal(0, noise, (n_samples, 7))
    left = np.array([0.15, 0.35, 0.95]) + np.cumsum(rng.normal(0, 1e-4, (n_samples, 3)), axis=0)
    imu = rng.normal(0, 0.02, (n_samples, 3))
    cols = {f'right_hand/position_{c}': hand[:, i] for i, c in enumerate('xyz')}
    cols |= {f'right_hand/linear_velocity_{c}': vel[:, i] for i, c in enumerate('xyz')}
    cols['right_hand/gripper_opening'] = opening
    cols['right_hand/grip_force'] = force
    cols |= {f'object/position_{c}': obj_pos[:, i] for i, c in enumerate('xyz')}
    joint_names = ('R_SHOULDER_P', 'R_SHOULDER_R', 'R_SHOULDER_Y', 'R_ELBOW_P', 'R_ELBOW_Y',
                   'R_WRIST_R', 'R_WRIST_Y')
    cols |= {f'joint/{j}/position': joints[:, i] for i, j in enumerate(joint_names)}
    cols |= {f'left_hand/position_{c}': left[:, i] for i, c in enumerate('xyz')}
    cols |= {f'imu/angular_velocity_{c}': imu[:, i] for i, c in enumerate('xyz')}
    names = tuple(cols)
    return Demonstration(
        name=name, task='stick_grasp', robot='synthetic', t=t,
        features=np.column_stack([cols[k] for k in names]), feature_names=names,
        phases=phases, phase_names=PHASES,
        parameters={'object_pose': [*obj, 1, 0, 0, 0], 'goal_pose': [*goal, 1, 0, 0, 0]},
        outcome={'success': True, 'message': 'synthetic'})
