"""Synthetic stick-grasp-like demonstrations with known task frames (for the skills tests).

The right hand starts at HOME, approaches the grasp pose GRASP_REL in the object frame, lifts
by LIFT, transports to PLACE_REL in the goal frame, and retreats by RETREAT; the gripper closes
during lift/transport. Each phase is a minimum-jerk motion with a demonstration-specific
duration, so the phases and their boundaries are known exactly. The object (features
``object/position_x..orientation_z``, as the ``/lfd/object/pose`` topic gives) rests at its pose
until the grip closes, moves with the hand while it is closed, and once released settles onto
its goal pose within 0.1 s: the perceived task parameters are known exactly (the object's pose
and the goal).
"""

from __future__ import annotations

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.skills.frames import compose, inverse, yaw_quat

PHASES = ('approach', 'lift', 'transport', 'retreat')
HOME = np.array([0.2, -0.3, 0.9, 1.0, 0.0, 0.0, 0.0])
GRASP_REL = np.array([0.0, 0.0, 0.05, 0.0, 1.0, 0.0, 0.0])   # above the stick, pointing down
LIFT = np.array([0.0, 0.0, 0.15])
PLACE_REL = np.array([0.0, 0.0, 0.06, 0.0, 1.0, 0.0, 0.0])
RETREAT = np.array([-0.1, 0.0, 0.15])
NAMES = tuple(f'right_hand/{n}' for n in ('position_x', 'position_y', 'position_z',
                                           'orientation_w', 'orientation_x', 'orientation_y',
                                           'orientation_z', 'gripper_opening'))
OBJECT_NAMES = tuple(f'object/{n}' for n in ('position_x', 'position_y', 'position_z',
                                              'orientation_w', 'orientation_x',
                                              'orientation_y', 'orientation_z'))


def min_jerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    from lfd_ros.core.dmp import quaternion as quat
    s = np.linspace(0, 1, n)
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    pos = a[:3] + (b[:3] - a[:3]) * mj[:, None]
    qa, qb = a[3:], b[3:] if np.dot(a[3:], b[3:]) >= 0 else -b[3:]
    r = quat.error(qb, qa)
    q = quat.multiply(quat.exp(0.5 * r[None, :] * mj[:, None]), qa)
    return np.hstack([pos, q])


def demo(obj_xy: tuple[float, float], obj_yaw: float, goal_xy: tuple[float, float], *,
         seed: int, name: str = 'd', rate: float = 100.0, task: str = 'stick_grasp',
         home: np.ndarray = HOME, grasp_rel: np.ndarray = GRASP_REL,
         place_rel: np.ndarray = PLACE_REL, height: float = 0.75, with_object: bool = True,
         annotations: dict | None = None) -> Demonstration:
    """One demonstration; ``annotations`` (default: the true poses) become its
    ``parameters``, as a recording request's typed parameters would."""
    rng = np.random.default_rng(seed)
    obj = np.concatenate([[obj_xy[0], obj_xy[1], height], yaw_quat(obj_yaw)])
    goal = np.concatenate([[goal_xy[0], goal_xy[1], height], yaw_quat(0.0)])
    grasp = compose(obj, grasp_rel)
    lifted = grasp.copy()
    lifted[:3] += LIFT
    place = compose(goal, place_rel)
    retreat = place.copy()
    retreat[:3] += RETREAT
    keys = [home, grasp, lifted, place, retreat]
    durations = rng.uniform(0.8, 1.2, 4) * np.array([1.5, 0.8, 1.5, 0.8])
    parts, phases, grip = [], [], []
    for i in range(4):
        n = int(round(durations[i] * rate))
        seg = min_jerk(keys[i], keys[i + 1], n + 1)[:-1] if i < 3 else \
            min_jerk(keys[i], keys[i + 1], n)
        parts.append(seg)
        phases.append(np.full(len(seg), i))
        closed = i in (1, 2)
        grip.append(np.full(len(seg), 0.0 if closed else 0.08))
    poses = np.vstack(parts)
    features = np.column_stack([poses, np.concatenate(grip)])
    names = NAMES
    phase = np.concatenate(phases)
    if with_object:
        held = (phase == 1) | (phase == 2)
        k_grasp = int(np.argmax(held))
        k_release = int(len(held) - np.argmax(held[::-1]))
        inv = inverse(compose(inverse(obj), poses[k_grasp]))   # the hand in the object frame
        o = np.tile(obj, (len(poses), 1))
        o[held] = compose(poses[held], inv)
        released = o[k_release - 1].copy()
        settle = int(round(0.1 * rate))
        for k in range(k_release, len(poses)):
            s = min(1.0, (k - k_release + 1) / settle)
            o[k, :3] = (1 - s) * released[:3] + s * goal[:3]
            o[k, 3:] = goal[3:] if s >= 1.0 else released[3:]
        features = np.column_stack([features, o])
        names = NAMES + OBJECT_NAMES
    t = np.arange(len(poses)) / rate
    params = ({'object_pose': obj.tolist(), 'goal_pose': goal.tolist()} if annotations is None
              else annotations)
    return Demonstration(name=name, task=task, robot='default', t=t, features=features,
                         feature_names=names, phases=phase, phase_names=PHASES,
                         parameters=params)


def grid_demos(n: int = 9, task: str = 'stick_grasp', *, obj_base: tuple[float, float] = (
        0.45, -0.2), goal_base: tuple[float, float] = (0.45, 0.15), step: float = 0.05,
        yaw_step: float = 0.2, **kwargs: object) -> list[Demonstration]:
    out = []
    for k in range(n):
        i, j = divmod(k, 3)
        out.append(demo((obj_base[0] + step * i, obj_base[1] + step * j), yaw_step * (j - 1),
                        (goal_base[0] + step * j, goal_base[1] + step * i), seed=k,
                        name=f'demo_{k}', task=task, **kwargs))  # type: ignore[arg-type]
    return out


def write_bag(path: object, d: Demonstration, *, start_ns: int = 5_000_000_000,
              parameters: dict | None = None) -> object:
    """``d`` as a demonstration bag: the right hand's pose and gripper, the object's pose
    (when ``d`` has it) and the ground-truth phases; ``parameters`` (default ``d``'s) as the
    metadata annotations."""
    from pathlib import Path

    from lfd_ros.io import bags
    cls = bags.message_class
    hdr, stamp = cls('std_msgs/msg/Header'), cls('builtin_interfaces/msg/Time')
    ps, pose_c = cls('geometry_msgs/msg/PoseStamped'), cls('geometry_msgs/msg/Pose')
    pt, qt = cls('geometry_msgs/msg/Point'), cls('geometry_msgs/msg/Quaternion')
    gr, ph = cls('lfd_msgs/msg/GripperState'), cls('lfd_msgs/msg/DemoPhase')
    has_obj = d.has('object/position_x')

    def pose_msg(h: object, v: np.ndarray) -> object:
        return ps(header=h, pose=pose_c(position=pt(x=v[0], y=v[1], z=v[2]),
                                        orientation=qt(w=v[3], x=v[4], y=v[5], z=v[6])))

    def messages():  # type: ignore[no-untyped-def]
        hand = np.column_stack([d.column(n) for n in NAMES[:7]])
        obj = np.column_stack([d.column(n) for n in OBJECT_NAMES]) if has_obj else None
        opening = d.column('right_hand/gripper_opening')
        phase = -1
        for i, t in enumerate(d.t):
            ns = start_ns + int(round(t * 1e9))
            h = hdr(stamp=stamp(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                    frame_id='world')
            if d.phases is not None and int(d.phases[i]) != phase:
                phase = int(d.phases[i])
                yield ('/lfd/demo_phase', 'lfd_msgs/msg/DemoPhase', ns,
                       ph(header=h, demo_id=d.name, index=phase, phase=d.phase_names[phase]))
            yield '/lfd/right_hand/pose', 'geometry_msgs/msg/PoseStamped', ns, pose_msg(
                h, hand[i])
            closed = opening[i] < 0.04
            yield ('/lfd/right_hand/gripper', 'lfd_msgs/msg/GripperState', ns,
                   gr(header=h, hand='right', opening=float(opening[i]),
                      command=1.0 if closed else 0.0, in_contact=bool(closed),
                      grip_force=10.0 if closed else 0.0))
            if obj is not None:
                yield '/lfd/object/pose', 'geometry_msgs/msg/PoseStamped', ns, pose_msg(
                    h, obj[i])

    meta = {'task': d.task, 'demo_id': d.name, 'robot': d.robot,
            'parameters': d.parameters if parameters is None else parameters,
            'outcome': {'success': True, 'message': 'synthetic'}, 'notes': 'synthetic'}
    return bags.write_bag(Path(str(path)), messages(), metadata=meta)
