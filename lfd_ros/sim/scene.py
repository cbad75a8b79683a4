"""The stick-grasp scene, composed in code around any robot MJCF (MjSpec): table, stick, goal.

The robot file is read as it is (JVRC1 is never copied or edited on disk); the base is welded to
the world (its free joint removed, the base body placed at the config's pose) or left floating,
extra sites from the robot config are added, and the scene is attached: a floor, a static table,
an upright box-section stick on a free joint with friction tuned for a physical two-finger grasp,
and a mocap place target (visual only) that a reset can move without recompiling.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from lfd_ros.sim.errors import SceneError
from lfd_ros.sim.robots import RobotConfig

STICK_BODY = 'stick'
STICK_JOINT = 'stick_free'
STICK_GEOM = 'stick'
GOAL_BODY = 'goal'
TABLE_GEOM = 'table'


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion ``[w, x, y, z]`` of a rotation by ``yaw`` (rad) about the world z axis."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def quat_yaw(quat: Sequence[float] | np.ndarray) -> float:
    """Yaw (rad) of a quaternion ``[w, x, y, z]`` (rotation about z of its x axis)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass(frozen=True)
class SceneConfig:
    """Table, stick and place target. Poses are ``[x, y, z, qw, qx, qy, qz]`` in the world."""

    table_height: float = 1.0
    table_center: tuple[float, float] = (0.45, -0.05)
    table_half_size: tuple[float, float] = (0.3, 0.45)
    stick_half_size: tuple[float, float, float] = (0.02, 0.02, 0.10)
    stick_mass: float = 0.15
    stick_friction: tuple[float, float, float] = (1.2, 0.02, 0.001)
    object_pose: tuple[float, ...] | None = None
    goal_pose: tuple[float, ...] | None = None
    #: contact priority of the object's geom: > 0 makes its friction the one of its contacts
    #: (MuJoCo otherwise takes the larger of the two geoms'), e.g. a box sliding on the table
    object_priority: int = 0
    #: the object's contact time constant and damping ratio (MuJoCo solref): stiff for the
    #: stick's grasp, softer for a pushed box so that the pushing finger does not chatter
    object_solref: tuple[float, float] = (0.004, 1.0)
    #: the place target drawn: ``'footprint'`` (the object's outline) or ``'line'`` (a goal
    #: line through the goal pose along its x axis, ``goal_line_length`` long)
    goal_marker: str = 'footprint'
    goal_line_length: float = 0.16

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SceneConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            msg = f'unknown scene settings {unknown}; valid: {sorted(names)}'
            raise SceneError(msg)
        conv: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                                for k, v in values.items()}
        return replace(cls(), **conv)

    @property
    def rest_z(self) -> float:
        """Height of the stick's centre when it stands on the table."""
        return self.table_height + self.stick_half_size[2]

    def rest_pose(self, x: float, y: float, yaw: float) -> tuple[float, ...]:
        """Pose of the stick standing on the table at ``(x, y)`` with ``yaw``."""
        return (float(x), float(y), self.rest_z, *yaw_quat(yaw))

    def object(self) -> tuple[float, ...]:
        return self.object_pose or self.rest_pose(0.35, -0.24, 0.0)

    def goal(self) -> tuple[float, ...]:
        return self.goal_pose or self.rest_pose(0.35, -0.10, 0.0)

    def check_pose(self, pose: Sequence[float] | np.ndarray, what: str) -> tuple[float, ...]:
        """Validate a pose on the table; returns it with a unit quaternion."""
        arr = np.asarray(pose, dtype=float)
        if arr.shape != (7,) or not np.all(np.isfinite(arr)):
            msg = f'{what} must be 7 finite values [x, y, z, qw, qx, qy, qz], got {list(pose)}'
            raise SceneError(msg)
        n = float(np.linalg.norm(arr[3:]))
        if n < 1e-6:
            msg = f'{what} has a zero quaternion'
            raise SceneError(msg)
        arr[3:] /= n
        cx, cy = self.table_center
        hx, hy = self.table_half_size
        if abs(arr[0] - cx) > hx or abs(arr[1] - cy) > hy:
            msg = (f'{what} ({arr[0]:.3f}, {arr[1]:.3f}) is off the table '
                   f'(x in [{cx - hx:.2f}, {cx + hx:.2f}], y in [{cy - hy:.2f}, {cy + hy:.2f}])')
            raise SceneError(msg)
        return tuple(float(v) for v in arr)


def scene_config(robot: RobotConfig, **overrides: Any) -> SceneConfig:
    """The scene of ``robot``'s config, with ``overrides``."""
    return SceneConfig.from_dict({**robot.scene, **overrides})


def robot_spec(robot: RobotConfig) -> mujoco.MjSpec:
    """The robot's MjSpec with its base mode applied and its extra sites added."""
    path = Path(robot.mjcf_path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as err:  # mujoco raises ValueError with the parser's message
        msg = f'cannot read robot model {path}: {err}'
        raise SceneError(msg) from None
    # absolute asset directories, so that the spec compiles and saves from anywhere
    for attr in ('meshdir', 'texturedir'):
        value = getattr(spec, attr) or ''
        setattr(spec, attr, str((path.parent / value).resolve()))
    try:
        base = spec.body(robot.base_body)
    except Exception:
        base = None
    if base is None:
        msg = f'robot {robot.name!r}: base body {robot.base_body!r} is not in {path.name}'
        raise SceneError(msg)
    free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
    for j in free:
        spec.delete(j)
    pose = robot.base_pose
    base.pos = list(pose[:3])
    base.quat = list(pose[3:])
    if robot.floating:
        base.add_freejoint(name='root')
    existing = {x.name for x in spec.sites}
    for site in robot.extra_sites:
        if site.name in existing:      # already in the derived model (robots._derived_mjcf)
            continue
        body = spec.body(site.body)
        if body is None:
            msg = (f'robot {robot.name!r}: extra site {site.name!r} names unknown body '
                   f'{site.body!r}')
            raise SceneError(msg)
        body.add_site(name=site.name, pos=list(site.pos), size=[0.008, 0.008, 0.008],
                      group=3)
    return spec


def robot_xml(robot: RobotConfig) -> str:
    """MJCF text of the robot alone, as simulated (base mode, extra sites) — for Pinocchio."""
    spec = robot_spec(robot)
    spec.compile()
    result: str = spec.to_xml()
    return result


def build_spec(robot: RobotConfig, scene: SceneConfig) -> mujoco.MjSpec:
    """The robot plus the scene, ready to compile."""
    spec = robot_spec(robot)
    # contact settings for a physical grasp: elliptic friction cones, high impedance ratio
    spec.option.timestep = 0.001
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    world = spec.worldbody
    world.add_light(pos=[0.5, 0, 3.0], dir=[0, 0, -1])
    world.add_geom(name='floor', type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                   rgba=[0.3, 0.35, 0.4, 1], contype=1, conaffinity=1)
    cx, cy = scene.table_center
    hx, hy = scene.table_half_size
    th = 0.02
    table = world.add_body(name='table', pos=[cx, cy, scene.table_height - th])
    table.add_geom(name=TABLE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, th],
                   rgba=[0.55, 0.4, 0.25, 1], friction=[0.8, 0.005, 0.0001],
                   contype=1, conaffinity=3)
    leg_h = (scene.table_height - 2 * th) / 2
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        table.add_geom(name=f'table_leg{i}', type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[0.02, 0.02, leg_h], pos=[sx * (hx - 0.03), sy * (hy - 0.03),
                                                     -th - leg_h],
                       rgba=[0.45, 0.3, 0.2, 1], contype=0, conaffinity=0)
    obj = scene.object()
    stick = world.add_body(name=STICK_BODY, pos=list(obj[:3]), quat=list(obj[3:]))
    stick.add_freejoint(name=STICK_JOINT)
    stick.add_geom(name=STICK_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=list(scene.stick_half_size), mass=scene.stick_mass,
                   friction=list(scene.stick_friction), condim=4,
                   solref=list(scene.object_solref), solimp=[0.95, 0.99, 0.001, 0.5, 2.0],
                   rgba=[0.9, 0.75, 0.1, 1], contype=1, conaffinity=3,
                   priority=int(scene.object_priority))
    stick.add_site(name='stick_center', size=[0.005, 0.005, 0.005])
    goal = scene.goal()
    target = world.add_body(name=GOAL_BODY, pos=list(goal[:3]), quat=list(goal[3:]), mocap=True)
    hs = scene.stick_half_size
    if scene.goal_marker == 'line':
        size = [scene.goal_line_length / 2, 0.003, 0.001]
    elif scene.goal_marker == 'footprint':
        size = [hs[0] + 0.01, hs[1] + 0.01, 0.001]
    else:
        msg = f"goal_marker must be 'footprint' or 'line', got {scene.goal_marker!r}"
        raise SceneError(msg)
    target.add_geom(name='goal_marker', type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=size, pos=[0, 0, -hs[2] + 0.001],
                    rgba=[0.1, 0.8, 0.2, 0.4], contype=0, conaffinity=0)
    target.add_site(name='goal', size=[0.005, 0.005, 0.005])
    return spec


def build_model(robot: RobotConfig, scene: SceneConfig) -> mujoco.MjModel:
    """Compile the robot and the scene into one MjModel."""
    spec = build_spec(robot, scene)
    try:
        return spec.compile()
    except Exception as err:
        msg = f'cannot compile the scene for robot {robot.name!r}: {err}'
        raise SceneError(msg) from None
