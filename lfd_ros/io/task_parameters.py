"""Perceived task parameters of a recorded bag (for the recorder, at stop, and for tools).

:func:`perceive_bag` reads one demonstration bag and returns the task parameters perceived from
its object pose topics (:mod:`lfd_ros.core.skills.task_parameters`: ``object_pose`` = the
object's pose before it was grasped, ``goal_pose`` = its pose when released, ``<p>_pose`` /
``<p>_goal_pose`` for every further object) and the warnings about the bag's annotated
``parameters`` (the StartRecording request's, in the metadata) farther than ``tolerance`` from
them. Meant for the recorder to store beside the annotations, e.g. as ``perceived_parameters``
and ``parameter_warnings`` in ``custom_data['lfd']``; learning perceives the parameters again
from the poses, so nothing downstream trusts a stored value.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from lfd_ros.core.skills.task_parameters import DEFAULT_OBJECT_TOPICS, perceive
from lfd_ros.io.demos import load_demonstration


def perceive_bag(bag_path: str | Path, object_topics: Sequence[str] = DEFAULT_OBJECT_TOPICS,
                 *, tolerance: float = 0.01, rate: float = 100.0
                 ) -> tuple[dict[str, list[float]], list[str]]:
    """``(parameters, warnings)`` of one bag.

    Raises:
        BagError, DemoError: the bag cannot be read or holds no usable features.
        TaskParameterError: it has no object pose topic, or no object moved (the message names
            the bag).
    """
    demo = load_demonstration(bag_path, rate=rate)
    [p] = perceive([demo], object_topics=object_topics, tolerance=tolerance)
    return p.parameters(), list(p.warnings)
