"""The demonstration data model: every feature of one demonstration on a common time base.

A :class:`Demonstration` is what the rest of the pipeline (scoring, segmentation, skill learning)
consumes. It is built from a bag by :func:`lfd_ros.io.demos.load_demonstration`, or directly from
arrays (synthetic data, tests).

Feature names follow one scheme (see :mod:`lfd_ros.core.features`)::

    joint/<J>/position|velocity|effort
    wrench/<sensor>/force_x|force_y|force_z|torque_x|torque_y|torque_z
    imu/orientation_w|x|y|z, imu/angular_velocity_x|y|z, imu/linear_acceleration_x|y|z
    <hand>_hand/position_x|y|z, <hand>_hand/orientation_w|x|y|z (sign-continuous quaternion)
    <hand>_hand/linear_velocity_x|y|z, <hand>_hand/angular_velocity_x|y|z
    <hand>_hand/gripper_opening, <hand>_hand/grip_force
    object/position_x|y|z, object/orientation_w|x|y|z
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lfd_ros.core.errors import DemoError, MissingFeatureError


@dataclass(frozen=True)
class Demonstration:
    """One demonstration: ``n_samples`` rows of ``n_features`` named features.

    Attributes:
        name: the demonstration's id (``demo_id`` of the bag, or the bag's name).
        task: the task it demonstrates.
        robot: the robot that performed it.
        t: ``(n_samples,)`` seconds from the start, on the common time base.
        features: ``(n_samples, n_features)`` feature values.
        feature_names: ``n_features`` names.
        phases: ``(n_samples,)`` ground-truth phase index per sample, or None.
        phase_names: name of each phase index.
        parameters: task parameters (``object_pose``, ``goal_pose`` as 7-lists x y z qw qx qy qz).
        outcome: the demonstration's outcome (``success``, ``message``...).
        source: where it was read from (a bag path), or ``''``.
    """

    name: str
    task: str
    robot: str
    t: np.ndarray
    features: np.ndarray
    feature_names: tuple[str, ...]
    phases: np.ndarray | None = None
    phase_names: tuple[str, ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    outcome: dict[str, Any] = field(default_factory=dict)
    source: str = ''

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        x = np.asarray(self.features, dtype=float)
        names = tuple(str(n) for n in self.feature_names)
        object.__setattr__(self, 't', t)
        object.__setattr__(self, 'features', x)
        object.__setattr__(self, 'feature_names', names)
        if t.ndim != 1:
            msg = f'demonstration {self.name!r}: t must be 1-D, got shape {t.shape}'
            raise DemoError(msg)
        if x.ndim != 2 or x.shape[0] != t.shape[0]:
            msg = (f'demonstration {self.name!r}: features must be (n_samples={t.shape[0]}, '
                   f'n_features), got shape {x.shape}')
            raise DemoError(msg)
        if x.shape[1] != len(names):
            msg = (f'demonstration {self.name!r}: {x.shape[1]} feature columns but '
                   f'{len(names)} feature names')
            raise DemoError(msg)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            msg = f'demonstration {self.name!r}: duplicate feature names {dup}'
            raise DemoError(msg)
        if self.phases is not None:
            ph = np.asarray(self.phases, dtype=int)
            if ph.shape != t.shape:
                msg = (f'demonstration {self.name!r}: phases has shape {ph.shape}, '
                       f'expected {t.shape}')
                raise DemoError(msg)
            object.__setattr__(self, 'phases', ph)
        object.__setattr__(self, 'phase_names', tuple(str(p) for p in self.phase_names))
        object.__setattr__(self, '_index', {n: i for i, n in enumerate(names)})

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_features(self) -> int:
        return len(self.feature_names)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.n_samples else 0.0

    @property
    def rate(self) -> float:
        """Sampling rate (Hz) of the common time base (0 with fewer than two samples)."""
        if self.n_samples < 2:
            return 0.0
        return float((self.n_samples - 1) / (self.t[-1] - self.t[0]))

    def index(self, name: str) -> int:
        """Column of a feature.

        Raises:
            MissingFeatureError: no feature ``name`` (a ``KeyError`` too); the message names
                close matches.
        """
        try:
            return int(self._index[name])  # type: ignore[attr-defined]
        except KeyError:
            prefix = name.split('/')[0]
            close = [n for n in self.feature_names if n.startswith(prefix)][:8]
            msg = (f'demonstration {self.name!r} has no feature {name!r}'
                   + (f' (similar: {close})' if close else ''))
            raise MissingFeatureError(msg) from None

    def column(self, name: str) -> np.ndarray:
        """The ``(n_samples,)`` values of one feature."""
        return self.features[:, self.index(name)]

    def has(self, name: str) -> bool:
        return name in self._index  # type: ignore[attr-defined]

    def select(self, names: Iterable[str]) -> Demonstration:
        """The same demonstration with only ``names`` (in that order) as features."""
        names = tuple(names)
        idx = [self.index(n) for n in names]
        return replace(self, features=self.features[:, idx], feature_names=names)

    def with_features(self, features: np.ndarray,
                      feature_names: Sequence[str] | None = None) -> Demonstration:
        """The same demonstration with other feature values (same time base)."""
        return replace(self, features=features,
                       feature_names=tuple(feature_names or self.feature_names))

    def phase_of(self, i: int) -> str | None:
        """Name of the ground-truth phase of sample ``i`` (None without phases)."""
        if self.phases is None:
            return None
        k = int(self.phases[i])
        return self.phase_names[k] if 0 <= k < len(self.phase_names) else str(k)

    def phase_boundaries(self) -> list[int]:
        """Sample indices where the ground-truth phase changes (empty without phases)."""
        if self.phases is None or self.n_samples < 2:
            return []
        return [int(i) for i in np.flatnonzero(np.diff(self.phases) != 0) + 1]


def check_consistent(demos: Sequence[Demonstration], *, min_demos: int = 1) -> None:
    """Raise :class:`DemoError` unless ``demos`` are one task's, one robot's, same features.

    The messages name the offending demonstration and the missing features.

    Raises:
        DemoError: fewer than ``min_demos`` demonstrations, demonstrations of different robots,
            different feature sets, or NaN/inf values (each message names the demonstration).
    """
    if len(demos) < min_demos:
        msg = (f'{len(demos)} demonstration(s) given, at least {min_demos} needed'
               + (' (scoring compares demonstrations pairwise)' if min_demos >= 2 else ''))
        raise DemoError(msg)
    if not demos:
        return
    robots = sorted({d.robot for d in demos})
    if len(robots) > 1:
        by = {r: [d.name for d in demos if d.robot == r] for r in robots}
        msg = f'demonstrations come from different robots: {by}'
        raise DemoError(msg)
    ref = demos[0]
    ref_set = set(ref.feature_names)
    for d in demos[1:]:
        names = set(d.feature_names)
        if names != ref_set:
            missing = sorted(ref_set - names)
            extra = sorted(names - ref_set)
            parts = []
            if missing:
                parts.append(f'lacks {len(missing)} feature(s) of {ref.name!r}: {missing[:6]}'
                             + (' ...' if len(missing) > 6 else ''))
            if extra:
                parts.append(f'has {len(extra)} feature(s) {ref.name!r} lacks: {extra[:6]}'
                             + (' ...' if len(extra) > 6 else ''))
            msg = f'demonstration {d.name!r} ' + '; '.join(parts) + ' (missing topics?)'
            raise DemoError(msg)
    for d in demos:
        bad = ~np.isfinite(d.features)
        if bad.any():
            cols = sorted({d.feature_names[j] for j in np.flatnonzero(bad.any(axis=0))})
            msg = (f'demonstration {d.name!r} has NaN/inf values in {len(cols)} feature(s): '
                   f'{cols[:6]}')
            raise DemoError(msg)


def common_features(demos: Sequence[Demonstration]) -> tuple[str, ...]:
    """Feature names present in every demonstration, in the first one's order."""
    if not demos:
        return ()
    shared = set(demos[0].feature_names)
    for d in demos[1:]:
        shared &= set(d.feature_names)
    return tuple(n for n in demos[0].feature_names if n in shared)
