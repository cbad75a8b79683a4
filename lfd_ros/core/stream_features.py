"""Which features a selection may name on the robot in use.

A selection scored on demonstrations names the features that were recorded then; the live
segmenter can only use the features the robot in use streams. Joint features are named by that
robot's joints (``joint/<joint>/position``) and the IMU is its own: these are *robot-specific*.
The hands' poses, twists and grippers, the wrenches at the hands and the object's pose are
named by hand and object (:mod:`lfd_ros.topics`): these are *task-space* features, the same on
every robot — what a selection scored on another robot's demonstrations can carry over.

A joint of the same name on another robot is not the same feature: the default humanoid reuses
JVRC1's arm joint names, but another arm (link lengths, base height, hand) moves them
differently for the same hand path, and their grippers differ in joint and range. So the
candidates for a selection scored on another robot's demonstrations are the task-space features
the robot in use streams (:func:`selection_candidates`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

#: name prefixes of the features that belong to one robot (its joints, its IMU)
ROBOT_SPECIFIC_PREFIXES = ('joint/', 'imu/')


def is_task_space(name: str) -> bool:
    """Whether feature ``name`` is named by hand or object, not by a robot's own parts."""
    return not name.startswith(ROBOT_SPECIFIC_PREFIXES)


def selection_candidates(available: Iterable[str], *, same_robot: bool) -> tuple[str, ...]:
    """The features a selection scored on sample demonstrations may name on the robot in use:
    those it streams (``available``), and of them only the task-space ones unless the samples
    were recorded on this same robot (``same_robot``)."""
    return tuple(n for n in available if same_robot or is_task_space(n))


def absent_features(features: Sequence[str], available: Iterable[str]) -> tuple[str, ...]:
    """The ``features`` (in their order) that are not among the ``available`` ones."""
    have = set(available)
    return tuple(f for f in features if f not in have)


def absent_warning(features: Sequence[str], available: Iterable[str], what: str) -> str:
    """A warning line when ``what`` (e.g. 'the selection') names features absent from the
    stream: the stream's rows need every one, so the live segmenter would get none. ``''``
    when every feature is there."""
    absent = absent_features(features, available)
    if not absent:
        return ''
    return (f'WARNING: {what} names {len(absent)} of its {len(features)} feature(s) that the '
            f'robot in use does not stream: {", ".join(absent)} -- the live segmenter gets '
            'no rows from a selection with an absent feature')


def samples_robot(robots: Sequence[str]) -> str:
    """The robot the sample demonstrations were recorded on (their metadata's ``robot``): the
    one name all give, ``''`` when unknown or mixed."""
    names = set(robots)
    return robots[0] if robots and len(names) == 1 and robots[0] else ''
