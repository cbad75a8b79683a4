"""Bags -> :class:`~lfd_ros.core.demo.Demonstration` objects.

A demonstration bag holds the robot's topics (see :mod:`lfd_ros.topics`), the ground-truth phases
(``/lfd/demo_phase``, scripted demonstrations only: for scoring) and, in its metadata
(``custom_data['lfd']``), the task, demo id, robot, the recording request's task parameters
(annotations only: learning perceives the parameters from the object pose topics,
:mod:`lfd_ros.core.skills.task_parameters`) and outcome. The feature extraction itself is
:mod:`lfd_ros.core.features`; when the bag lacks the Cartesian hand signals they are computed from
the joints by forward kinematics, if the robot's model is available
(:mod:`lfd_ros.core.kinematics`, :mod:`lfd_ros.sim.robots`).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from lfd_ros.core.demo import Demonstration, check_consistent
from lfd_ros.core.errors import CoreError, DemoError
from lfd_ros.core.features import (
    DEFAULT_RATE,
    StreamCollector,
    cartesian_features,
    is_feature_topic,
    resample,
)
from lfd_ros.io import demo_cache
from lfd_ros.io.bags import bag_info, custom_data, find_bags, read_bag
from lfd_ros.io.errors import BagError

log = logging.getLogger(__name__)
AUTO = 'auto'
#: topics that may be left out of a recording in which they ended early: a hand's pose and
#: twist (read from the joints instead), the wrenches and the IMU; any other topic (joints,
#: grippers, object poses: the task parameters come from them) cuts the time base to its end
LEAVABLE = re.compile(r'/lfd/\w+_hand/(?:pose|twist)|/lfd/wrench/\w+|/lfd/imu')
#: a hand's Cartesian signals (recomputed from the joints when their topic ended early)
HAND_SIGNAL = re.compile(r'/lfd/(\w+)_hand/(?:pose|twist)')


def robot_kinematics(robot: str) -> tuple[Any, list[str]] | None:
    """``(Kinematics, hands)`` of a robot by name, or None when the model or modules are absent."""
    try:
        from lfd_ros.core.kinematics import Kinematics
        from lfd_ros.sim.robots import load_robot
    except ImportError:
        return None
    try:
        config = load_robot(robot or 'default')
        kin = Kinematics.from_mjcf(str(config.mjcf_path), ee_frames=dict(config.ee_site),
                                   base_pose=list(config.base_pose))
    except Exception as err:  # a missing model must not stop loading the measured features
        log.warning('no kinematics for robot %r: %s', robot, err)
        return None
    return kin, list(config.ee_site)


def load_demonstration(bag_path: str | Path, *, rate: float = DEFAULT_RATE,
                       kinematics: Any = AUTO, hands: Sequence[str] | None = None
                       ) -> Demonstration:
    """Read one demonstration bag into features on a ``rate`` Hz time base.

    Args:
        bag_path: the bag directory.
        rate: base rate (Hz) of the resampled features.
        kinematics: used to add the hand poses and twists when the bag has none: ``'auto'``
            (the robot's model, if available), None (never), or a
            :class:`~lfd_ros.core.kinematics.Kinematics`-like object (then ``hands`` names
            its end effectors).
        hands: the hands for ``kinematics`` (default: ``right``, ``left``).

    Raises:
        BagError: the bag cannot be read.
        DemoError: it holds no usable features, or NaN values.
    """
    path = Path(bag_path)
    meta = custom_data(path)
    wanted, fk_hands = _feature_topics(path, meta, kinematics)
    robot = str(meta.get('robot') or 'unknown')
    key = (demo_cache.cache_key(path, [f'rate={rate!r}', f'kinematics={kinematics}',
                                       f'hands={list(hands or ())}', f'robot={robot}',
                                       f'topics={sorted(wanted)}'])
           if kinematics is None or isinstance(kinematics, str) else None)
    cached = demo_cache.load(key)
    if cached is None:
        t, x, names_, phases, phase_names = _read_features(path, wanted, rate, robot,
                                                           kinematics, hands, fk_hands)
        demo_cache.store(key, (t, x, names_, phases, phase_names))
    else:
        t, x, names_, phases, phase_names = cached
    names = list(names_)
    bad = ~np.isfinite(x)
    if bad.any():
        cols = sorted({names[j] for j in np.flatnonzero(bad.any(axis=0))})
        msg = f'bag {path}: NaN/inf values in {len(cols)} feature(s): {cols[:6]}'
        raise DemoError(msg)
    params = meta.get('parameters') or {}
    outcome = meta.get('outcome') or {}
    return Demonstration(
        name=str(meta.get('demo_id') or path.name), task=str(meta.get('task') or
                                                              path.parent.name),
        robot=robot, t=t, features=x, feature_names=tuple(names),
        phases=phases, phase_names=phase_names,
        parameters=dict(params) if isinstance(params, dict) else {},
        outcome=dict(outcome) if isinstance(outcome, dict) else {}, source=str(path))


def _feature_topics(path: Path, meta: dict[str, Any],
                    kinematics: Any) -> tuple[list[str], list[str]]:
    """The feature topics of the bag read, and the hands whose pose and twist come from the
    joints (forward kinematics) instead."""
    wanted = [t for t, (msgtype, _) in bag_info(path).topics.items()
              if is_feature_topic(t, msgtype)]
    # a topic the recorder stopped on before it caught up (``incomplete_end``) would cut the
    # whole demonstration at its last message (the features' common time base): a hand's pose
    # and twist are read from the joints instead (forward kinematics, below); a wrench or the
    # IMU is left out of this demonstration
    late = [str(t) for t in (meta.get('incomplete_end') or [])
            if str(t) in wanted and LEAVABLE.fullmatch(str(t))]
    fk_hands = sorted({hm.group(1) for t in late if (hm := HAND_SIGNAL.fullmatch(t))})
    drop = set(late) | {f'/lfd/{h}_hand/{k}' for h in fk_hands for k in ('pose', 'twist')}
    if drop and kinematics is None and fk_hands:
        drop = {t for t in drop if not HAND_SIGNAL.fullmatch(t)}
    if drop:
        log.warning('bag %s: %s ended before the recording did; left out%s', path,
                    ', '.join(sorted(drop)), f' (the {", ".join(fk_hands)} hand from the '
                    'joints)' if fk_hands else '')
        wanted = [t for t in wanted if t not in drop]
    return wanted, fk_hands


def _read_features(path: Path, wanted: list[str], rate: float, robot: str, kinematics: Any,
                   hands: Sequence[str] | None, fk_hands: list[str]
                   ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray | None,
                              tuple[str, ...]]:
    """Decode the ``wanted`` topics of the bag at ``path`` onto the ``rate`` Hz time base,
    with the hands' Cartesian signals from the joints where needed (``load_demonstration``).

    Raises:
        DemoError: no usable features, or forward kinematics failed.
    """
    collector = StreamCollector()
    try:
        for m in read_bag(path, topics=wanted):
            collector.add(m.topic, m.msgtype, m.timestamp, m.data)
        series = resample(collector, rate=rate)
    except CoreError as err:
        msg = f'bag {path}: {err}'
        raise DemoError(msg) from None
    names = list(series.feature_names)
    x = series.features
    has_cartesian = any(n.endswith('_hand/position_x') for n in names)
    has_joints = any(n.startswith('joint/') and n.endswith('/position') for n in names)
    if (not has_cartesian or fk_hands) and has_joints and kinematics is not None:
        kin_hands: tuple[Any, list[str]] | None
        if kinematics == AUTO:
            kin_hands = robot_kinematics(robot)
        else:
            kin_hands = (kinematics, list(hands or ('right', 'left')))
        if kin_hands is not None:
            kin, kin_list = kin_hands
            kin_list = [h for h in kin_list if f'{h}_hand/position_x' not in names]
            try:
                extra_names, extra = cartesian_features(series.t, names, x, kin, kin_list)
            except Exception as err:
                msg = f'bag {path}: forward kinematics failed: {err}'
                raise DemoError(msg) from None
            names += extra_names
            x = np.hstack([x, extra])
    return series.t, x, tuple(names), series.phases, series.phase_names


def task_bags(folder_or_paths: str | Path | Sequence[str | Path]) -> list[Path]:
    """The bag directories of a task folder, or the given bag paths.

    Raises:
        BagError: no bag (no metadata.yaml) below the folder or among the paths.
    """
    if isinstance(folder_or_paths, (str, Path)):
        bags = find_bags(folder_or_paths)
        if not bags:
            msg = f'{folder_or_paths} holds no bags (no metadata.yaml below it)'
            raise BagError(msg)
        return bags
    return [Path(p) for p in folder_or_paths]


def load_task(folder_or_paths: str | Path | Sequence[str | Path], *,
              rate: float = DEFAULT_RATE, kinematics: Any = AUTO) -> list[Demonstration]:
    """Every demonstration of one task (a folder of bags or a list of bag paths).

    Raises :class:`DemoError` when the demonstrations mix tasks or robots, or lack features
    (topics) the others have.
    """
    bags = task_bags(folder_or_paths)
    if not bags:
        msg = 'no demonstration bags given'
        raise DemoError(msg)
    demos = [load_demonstration(b, rate=rate, kinematics=kinematics) for b in bags]
    tasks = sorted({d.task for d in demos})
    if len(tasks) > 1:
        by = {t: [d.name for d in demos if d.task == t] for t in tasks}
        msg = f'the bags hold demonstrations of different tasks: {by}'
        raise DemoError(msg)
    if any(custom_data(b).get('incomplete_end') for b in bags):
        demos = common_features(demos)
    check_consistent(demos)
    return demos


def common_features(demos: Sequence[Demonstration]) -> list[Demonstration]:
    """The demonstrations with only the features every one of them has (a topic left out of
    one recording, because it ended early, is left out of all: the others' copies of it
    would not be comparable), in the first demonstration's order."""
    common = set(demos[0].feature_names).intersection(*(d.feature_names for d in demos[1:]))
    names = tuple(n for n in demos[0].feature_names if n in common)
    out = []
    for d in demos:
        if d.feature_names == names:
            out.append(d)
            continue
        if len(d.feature_names) > len(names):
            log.warning('demonstration %r: %d feature(s) left out (not in every '
                        'demonstration)', d.name, len(d.feature_names) - len(names))
        where = {n: j for j, n in enumerate(d.feature_names)}
        out.append(replace(d, features=d.features[:, [where[n] for n in names]],
                           feature_names=names))
    return out
