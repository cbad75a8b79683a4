"""Stick-grasp demonstration bags from the synthetic demonstrations (segmenter tests)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.io import bags
from lfd_ros.sim.synthetic_demos import synthetic_stick_grasp

NS = 1_000_000_000


def _header(t_ns: int) -> Any:
    header = bags.message_class('std_msgs/msg/Header')
    time = bags.message_class('builtin_interfaces/msg/Time')
    return header(stamp=time(sec=t_ns // NS, nanosec=t_ns % NS), frame_id='world')


def demo_messages(demo: Demonstration, start_ns: int = 3 * NS
                  ) -> Iterator[tuple[str, str, int, Any]]:
    """Right-hand pose, twist and gripper messages (and the phases) of a synthetic demo."""
    c = bags.message_class
    vec, quat, pt = (c('geometry_msgs/msg/Vector3'), c('geometry_msgs/msg/Quaternion'),
                     c('geometry_msgs/msg/Point'))
    pos = np.column_stack([demo.column(f'right_hand/position_{a}') for a in 'xyz'])
    vel = np.column_stack([demo.column(f'right_hand/linear_velocity_{a}') for a in 'xyz'])
    opening = demo.column('right_hand/gripper_opening')
    force = demo.column('right_hand/grip_force')
    phase = -1
    for i, t in enumerate(demo.t):
        t_ns = start_ns + round(float(t) * NS)
        assert demo.phases is not None
        k = int(demo.phases[i])
        if k != phase:
            phase = k
            yield ('/lfd/demo_phase', 'lfd_msgs/msg/DemoPhase', t_ns,
                   c('lfd_msgs/msg/DemoPhase')(header=_header(t_ns), demo_id=demo.name,
                                               index=k, phase=demo.phase_names[k]))
        yield ('/lfd/right_hand/pose', 'geometry_msgs/msg/PoseStamped', t_ns,
               c('geometry_msgs/msg/PoseStamped')(
                   header=_header(t_ns),
                   pose=c('geometry_msgs/msg/Pose')(
                       position=pt(x=pos[i, 0], y=pos[i, 1], z=pos[i, 2]),
                       orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0))))
        yield ('/lfd/right_hand/twist', 'geometry_msgs/msg/TwistStamped', t_ns,
               c('geometry_msgs/msg/TwistStamped')(
                   header=_header(t_ns),
                   twist=c('geometry_msgs/msg/Twist')(
                       linear=vec(x=vel[i, 0], y=vel[i, 1], z=vel[i, 2]),
                       angular=vec(x=0.0, y=0.0, z=0.0))))
        yield ('/lfd/right_hand/gripper', 'lfd_msgs/msg/GripperState', t_ns,
               c('lfd_msgs/msg/GripperState')(header=_header(t_ns), hand='right',
                                              opening=float(opening[i]), command=0.0,
                                              in_contact=bool(force[i] > 1.0),
                                              grip_force=float(force[i])))


def write_stick_grasp_bag(path: Path, seed: int = 0) -> tuple[Path, Demonstration]:
    demo = synthetic_stick_grasp(np.random.default_rng(seed), name=f'demo_{seed}')
    meta = {'task': 'stick_grasp', 'demo_id': demo.name, 'robot': 'synthetic',
            'parameters': demo.parameters, 'outcome': demo.outcome, 'notes': 'synthetic'}
    return bags.write_bag(path, demo_messages(demo), metadata=meta), demo
