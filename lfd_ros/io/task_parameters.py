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

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from lfd_ros.core.skills.task_parameters import DEFAULT_OBJECT_TOPICS, perceive
from lfd_ros.errors import LfdError
from lfd_ros.io.bags import update_custom_data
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


def annotate_bag(bag_path: str | Path, object_topics: Sequence[str] = DEFAULT_OBJECT_TOPICS,
                 *, tolerance: float = 0.01) -> list[str]:
    """Store the perceived task parameters in the bag's metadata, beside the annotations.

    Writes ``perceived_parameters`` and ``parameter_warnings`` into ``custom_data['lfd']``, or
    ``perception_error`` when nothing can be perceived (no object pose topic, no object moved);
    returns the warnings (the error as one line). Learning perceives the parameters again.
    """
    try:
        params, warnings = perceive_bag(bag_path, object_topics, tolerance=tolerance)
    except LfdError as err:
        update_custom_data(bag_path, perception_error=str(err))
        return [str(err)]
    update_custom_data(bag_path, perceived_parameters=params, parameter_warnings=warnings)
    return warnings


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m lfd_ros.io.task_parameters BAG [--object-topic T ...]`` (the recorder runs
    it after each stop, in its own process): prints one warning a line; exit 1 on an
    unreadable bag."""
    parser = argparse.ArgumentParser(description=annotate_bag.__doc__)
    parser.add_argument('bag')
    parser.add_argument('--object-topic', action='append', dest='topics')
    parser.add_argument('--tolerance', type=float, default=0.01)
    args = parser.parse_args(argv)
    try:
        for line in annotate_bag(args.bag, args.topics or DEFAULT_OBJECT_TOPICS,
                                 tolerance=args.tolerance):
            print(f'{args.bag}: {line}')
    except LfdError as err:
        print(f'task_parameters: error: {err}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
