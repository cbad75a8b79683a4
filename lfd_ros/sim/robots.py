"""Robot configs: which joints form each arm, the grippers, end-effector sites, sensors, PD gains.

One small YAML per robot in ``lfd_ros/sim/robots/`` (``default``, ``jvrc1``). The default robot is
the upper-body humanoid shipped in ``lfd_ros/sim/models/``; JVRC1 is read from its own directory
(``JVRC1_DIR``, or ``../shared/robots/jvrc_mj_description`` beside the repository), never copied.

When a config adds sites to a model it does not own (``extra_sites``: JVRC1's grasp sites), the
model is re-emitted once, with the sites and absolute asset paths, as a derived MJCF in the
temporary directory (``<tmp>/lfd_ros_models/``, named by a hash of its inputs);
:attr:`RobotConfig.mjcf_path` is that file, so that the simulation and every Pinocchio model read
from ``mjcf_path`` see the same frames. :attr:`RobotConfig.source_mjcf_path` is the original.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lfd_ros.core.limits import JointLimit, override_position_limits, parse_urdf_limits
from lfd_ros.sim.errors import RobotConfigError, RobotConfigValueError

SIM_DIR = Path(__file__).resolve().parent
ROBOTS_DIR = SIM_DIR / 'robots'
REPO_ROOT = SIM_DIR.parent.parent


def jvrc1_dir() -> Path | None:
    """The JVRC1 model directory (``JVRC1_DIR`` or ../shared/robots/...), or None if absent."""
    env = os.environ.get('JVRC1_DIR')
    candidates = ([Path(env)] if env else []) + [
        REPO_ROOT.parent / 'shared' / 'robots' / 'jvrc_mj_description']
    for cand in candidates:
        if (cand / 'xml' / 'jvrc1.xml').is_file():
            return cand.resolve()
    return None


def available_robots() -> list[str]:
    return sorted(p.stem for p in ROBOTS_DIR.glob('*.yaml'))


@dataclass(frozen=True)
class Gripper:
    """One actuated gripper joint; command 0 -> ``open``, 1 -> ``closed`` joint position."""

    joint: str
    open: float
    closed: float
    fingers: tuple[str, ...]
    opening_bodies: tuple[str, str]
    opening_offset: float = 0.0

    def target(self, command: float) -> float:
        c = float(np.clip(command, 0.0, 1.0))
        return self.open + c * (self.closed - self.open)


@dataclass(frozen=True)
class WrenchSensor:
    force: str
    torque: str
    site: str


@dataclass(frozen=True)
class Imu:
    site: str
    gyro: str
    accelerometer: str


@dataclass(frozen=True)
class ExtraSite:
    name: str
    body: str
    pos: tuple[float, float, float]


@dataclass(frozen=True)
class RobotConfig:
    """Everything the simulation needs to know about a robot beyond its MJCF.

    ``arms`` maps a hand (``right``/``left``) to its arm joints (shoulder to wrist),
    ``gripper_joint`` to its gripper joint, ``ee_site`` to the site the hand is steered by
    (between the fingers).
    ``gains`` maps each joint to ``(kp, kd)``; ``home`` holds initial joint positions.
    """

    name: str
    mjcf_path: Path
    base_body: str
    base_pose: tuple[float, ...]
    floating: bool
    arms: dict[str, list[str]]
    grippers: dict[str, Gripper]
    ee_site: dict[str, str]
    grasp_hand: str
    wrench_sensors: dict[str, WrenchSensor]
    imu: Imu | None
    gains: dict[str, tuple[float, float]]
    default_gain: tuple[float, float] | None
    home: dict[str, float]
    extra_sites: tuple[ExtraSite, ...] = ()
    scene: dict[str, Any] = field(default_factory=dict)
    gains_file: Path | None = None
    source_mjcf_path: Path | None = None
    #: the robot's URDF (its description: published on /robot_description, limits), if any
    urdf_path: Path | None = None
    #: which of the URDF's limits apply to the simulated model ('position', 'velocity', 'effort')
    limit_kinds: tuple[str, ...] = ('position', 'velocity', 'effort')
    #: joint ranges replacing the URDF's (the config's ``urdf.range_overrides``)
    range_overrides: dict[str, tuple[float, float]] = field(default_factory=dict)
    #: the config's ``safety`` section (workspace box, max hand speed: lfd_ros.core.safety)
    safety: dict[str, Any] = field(default_factory=dict)

    @property
    def gripper_joint(self) -> dict[str, str]:
        return {hand: g.joint for hand, g in self.grippers.items()}

    @property
    def hands(self) -> tuple[str, ...]:
        return tuple(self.arms)

    def gain(self, joint: str) -> tuple[float, float]:
        """``(kp, kd)`` of ``joint``; RobotConfigError if the config gives none."""
        if joint in self.gains:
            return self.gains[joint]
        if self.default_gain is not None:
            return self.default_gain
        msg = f'robot {self.name!r} has no PD gains for joint {joint!r}'
        raise RobotConfigError(msg)

    def joint_limits(self) -> dict[str, JointLimit]:
        """The URDF's joint limits (empty when the robot has no URDF)."""
        text = self.robot_description()
        return {} if text is None else parse_urdf_limits(text)

    def robot_description(self) -> str | None:
        """The URDF text (what ``/robot_description`` carries), or None without a URDF.

        The config's ``range_overrides`` are applied, so that it describes the simulated robot.
        """
        if self.urdf_path is None:
            return None
        return override_position_limits(self.urdf_path.read_text(), self.range_overrides)

    def with_gains_from_model(self, joint_names: list[str]) -> RobotConfig:
        """Resolve a ``gains.file`` (one ``kp kd`` row per joint, model order) on the model."""
        if self.gains_file is None:
            return self
        rows = _read_gains_file(self.gains_file)
        if len(rows) != len(joint_names):
            msg = (f'{self.gains_file} has {len(rows)} "kp kd" rows, the model has '
                   f'{len(joint_names)} joints (besides the free joint)')
            raise RobotConfigError(msg)
        gains = dict(zip(joint_names, rows, strict=True))
        gains.update(self.gains)
        return _replace(self, gains=gains, gains_file=None)


def _replace(cfg: RobotConfig, **changes: Any) -> RobotConfig:
    from dataclasses import replace
    return replace(cfg, **changes)


def _read_gains_file(path: Path) -> list[tuple[float, float]]:
    rows: list[tuple[float, float]] = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        parts = line.split('#', 1)[0].split()
        if not parts:
            continue
        if len(parts) != 2:
            msg = f'{path}:{n}: expected "kp kd", got {line!r}'
            raise RobotConfigError(msg)
        rows.append((float(parts[0]), float(parts[1])))
    return rows


def load_robot(name: str = 'default', *, jvrc1_dir: str | Path | None = None,
               floating: bool | None = None) -> RobotConfig:
    """Load the robot config ``name`` (a name in ``lfd_ros/sim/robots`` or a YAML path).

    ``jvrc1_dir`` overrides where external models (JVRC1) are found; ``floating`` overrides the
    config's base mode (False: the pelvis welded to the world).
    """
    path = Path(name)
    if path.suffix not in ('.yaml', '.yml'):
        path = ROBOTS_DIR / f'{name}.yaml'
    if not path.is_file():
        msg = f'unknown robot {name!r}; valid robots: {", ".join(available_robots())}'
        raise RobotConfigError(msg)
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        msg = f'{path}: not valid YAML: {err}'
        raise RobotConfigError(msg) from None
    try:
        return _parse(raw, path, jvrc1_dir, floating)
    except (KeyError, TypeError, ValueError) as err:
        msg = f'{path}: bad robot config: {err!r}'
        raise RobotConfigError(msg) from None


def _model_paths(raw: dict[str, Any], ext_dir: str | Path | None
                 ) -> tuple[Path, Path, Path | None, dict[str, tuple[float, float]]] | None:
    """``(mjcf, base_dir, urdf_path, range_overrides)`` of a config; None when an external
    model is missing and the config names a ``fallback`` robot.

    Raises:
        RobotConfigError: the external model directory is missing (no fallback).
    """
    urdf_path: Path | None = None
    overrides: dict[str, tuple[float, float]] = {}
    if raw.get('external'):
        base_dir = Path(ext_dir) if ext_dir is not None else jvrc1_dir()
        if base_dir is None or not (base_dir / raw['mjcf']).is_file():
            if raw.get('fallback') and ext_dir is None:
                return None
            msg = (f'robot {raw["name"]!r} needs its model directory: set JVRC1_DIR or the '
                   f'jvrc1_dir parameter (looked for {raw["mjcf"]} in {base_dir})')
            raise RobotConfigError(msg)
        mjcf = (Path(base_dir) / raw['mjcf']).resolve()
    elif 'urdf' in raw:
        from lfd_ros.sim.urdf_model import UrdfSource, build_mjcf
        src = UrdfSource.from_dict(raw['urdf'], wrench_sensors=raw.get('wrench_sensors', {}),
                                   imu=raw.get('imu'))
        urdf_path = src.urdf_path()
        overrides = dict(src.range_overrides)
        mjcf = build_mjcf(src, name=str(raw['name']))
        base_dir = mjcf.parent
    else:
        base_dir = SIM_DIR
        mjcf = (Path(base_dir) / raw['mjcf']).resolve()
    if 'limits' in raw:          # a URDF giving limits to a model that is not built from it
        from lfd_ros.sim.urdf_model import UrdfSource
        lim = raw['limits']
        try:
            urdf_path = UrdfSource(package=str(lim['package']), urdf=str(lim['urdf']),
                                   root_link='').urdf_path()
        except RobotConfigError:
            urdf_path = None     # the package is optional here: the model's own limits stay
    return mjcf, Path(base_dir), urdf_path, overrides


def _limit_kinds(raw: dict[str, Any]) -> tuple[str, ...]:
    """The URDF limit kinds a config uses.

    Raises:
        RobotConfigValueError: an unknown kind.
    """
    kinds = tuple(raw.get('limits', {}).get('kinds', ('position', 'velocity', 'effort')))
    bad_kinds = sorted(set(kinds) - {'position', 'velocity', 'effort'})
    if bad_kinds:
        msg = f'limits.kinds {bad_kinds} unknown; valid: position, velocity, effort'
        raise RobotConfigValueError(msg)
    return kinds


def _gains(raw: dict[str, Any], base_dir: Path
           ) -> tuple[dict[str, tuple[float, float]], tuple[float, float] | None, Path | None]:
    """``(per-joint gains, default gain, gains file)`` of a config.

    Raises:
        RobotConfigError: the gains file named does not exist.
    """
    gains_raw = raw.get('gains', {})
    gains = {j: (float(v[0]), float(v[1])) for j, v in gains_raw.get('joints', {}).items()}
    default_gain = gains_raw.get('default')
    gains_file = base_dir / gains_raw['file'] if 'file' in gains_raw else None
    if gains_file is not None and not gains_file.is_file():
        msg = f'robot {raw["name"]!r}: gains file {gains_file} does not exist'
        raise RobotConfigError(msg)
    default = (float(default_gain[0]), float(default_gain[1])) if default_gain else None
    return gains, default, gains_file


def _parse(raw: dict[str, Any], path: Path, ext_dir: str | Path | None,
           floating: bool | None) -> RobotConfig:
    paths = _model_paths(raw, ext_dir)
    if paths is None:   # no model directory: the robot built from its description package
        return load_robot(str(raw['fallback']), floating=floating)
    mjcf, base_dir, urdf_path, overrides = paths
    kinds = _limit_kinds(raw)
    if not mjcf.is_file():
        msg = f'robot {raw["name"]!r}: model file {mjcf} does not exist'
        raise RobotConfigError(msg)
    base = raw['base']
    grippers = {
        hand: Gripper(joint=g['joint'], open=float(g['open']), closed=float(g['closed']),
                      fingers=tuple(g['fingers']),
                      opening_bodies=tuple(g['opening_bodies']),
                      opening_offset=float(g.get('opening_offset', 0.0)))
        for hand, g in raw['grippers'].items()}
    gains, default_gain, gains_file = _gains(raw, base_dir)
    imu = raw.get('imu')
    extra = tuple(ExtraSite(s['name'], s['body'],
                            tuple(float(v) for v in s['pos']))  # type: ignore[arg-type]  # x y z
                  for s in raw.get('extra_sites', []))
    cfg = RobotConfig(
        name=str(raw['name']),
        mjcf_path=_derived_mjcf(mjcf, extra) if extra else mjcf,
        source_mjcf_path=mjcf,
        base_body=str(base['body']),
        base_pose=tuple(float(v) for v in base['pose']),
        floating=bool(base.get('floating', False)) if floating is None else bool(floating),
        arms={h: list(j) for h, j in raw['arms'].items()},
        grippers=grippers,
        ee_site=dict(raw['ee_site']),
        grasp_hand=str(raw.get('grasp_hand', 'right')),
        wrench_sensors={n: WrenchSensor(**s) for n, s in raw.get('wrench_sensors', {}).items()},
        imu=Imu(**imu) if imu else None,
        gains=gains,
        default_gain=default_gain,
        home={j: float(v) for j, v in raw.get('home', {}).items()},
        extra_sites=extra,
        scene=dict(raw.get('scene', {})),
        gains_file=gains_file,
        urdf_path=urdf_path,
        limit_kinds=kinds,
        range_overrides=overrides,
        safety=dict(raw.get('safety') or {}),
    )
    if len(cfg.base_pose) != 7:
        msg = f'base.pose must be [x, y, z, qw, qx, qy, qz], got {list(cfg.base_pose)}'
        raise RobotConfigValueError(msg)
    if cfg.grasp_hand not in cfg.arms:
        msg = f'grasp_hand {cfg.grasp_hand!r} is not one of the arms {list(cfg.arms)}'
        raise RobotConfigValueError(msg)
    return cfg


def _derived_mjcf(source: Path, sites: tuple[ExtraSite, ...]) -> Path:
    """``source`` with ``sites`` added and absolute asset paths, written once to a temp dir."""
    import hashlib
    import tempfile

    import mujoco

    key = hashlib.sha256(source.read_bytes() + repr((str(source), sites)).encode()).hexdigest()
    out_dir = Path(tempfile.gettempdir()) / 'lfd_ros_models'
    out = out_dir / f'{source.stem}_{key[:16]}.xml'
    if out.is_file():
        return out
    try:
        spec = mujoco.MjSpec.from_file(str(source))
        for attr in ('meshdir', 'texturedir'):
            setattr(spec, attr, str((source.parent / (getattr(spec, attr) or '')).resolve()))
        for site in sites:
            body = spec.body(site.body)
            if body is None:
                msg = f'{source.name}: extra site {site.name!r} names unknown body {site.body!r}'
                raise RobotConfigError(msg)
            body.add_site(name=site.name, pos=list(site.pos), size=[0.008, 0.008, 0.008],
                          group=3)
        spec.compile()
        xml = spec.to_xml()
    except RobotConfigError:
        raise
    except Exception as err:  # mujoco parse / compile errors
        msg = f'cannot prepare the model {source}: {err}'
        raise RobotConfigError(msg) from None
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f'.{os.getpid()}.tmp')
    tmp.write_text(xml)
    tmp.replace(out)
    return out
