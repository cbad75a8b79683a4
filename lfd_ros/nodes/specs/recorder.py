"""The parameters of ``recorder``."""

from __future__ import annotations

import re
from dataclasses import dataclass

from lfd_ros.nodes.params import NON_NEGATIVE, POSITIVE, NodeParams, Range, param


def _regex(text: str) -> bool:
    try:
        re.compile(text)
    except re.error:
        return False
    return True


@dataclass(frozen=True)
class RecorderParams(NodeParams):
    """Records demonstrations to rosbag2 (MCAP); by default every topic the sim bridge
    publishes plus the demonstrator's phase and outcome."""

    bag_root: str = param('bags', 'where the bags go (bags/<task>/<name>)')
    topics: tuple[str, ...] = param([''], "topics to record ([''] and no topic_regex: the "
                                          'default regex)')
    topic_regex: str = param('', "a Python regex of topics to record ('': the default "
                                 'regex unless topics are listed)',
                             check=_regex, expect='a valid Python regular expression')
    compress: bool = param(False, 'zstd-compress the MCAP chunks')
    depth: int = param(2000, 'depth of each subscription queue (2 s of a 1 kHz topic)',
                       range=Range(1))
    flush_period: float = param(0.5, "the writer's flush period", unit='s',
                                range=Range(0.0, 1.0, low_open=True))
    status_period: float = param(0.5, 'period of /lfd/recorder/status', unit='s',
                                 range=POSITIVE)
    take_period: float = param(0.05, 'period of the sweep that takes the queued messages '
                                     '(each wake of the executor costs ~1 ms of Python)',
                               unit='s', range=Range(0.0, 0.5, low_open=True))
    match_timeout: float = param(5.0, 'a start fails when a topic is still unmatched after '
                                      'this long', unit='s', range=POSITIVE)
    first_message_wait: float = param(0.5, "a matched topic's wait for its first message "
                                           'before the start replies', unit='s',
                                      range=NON_NEGATIVE)
    stop_timeout: float = param(5.0, 'a stop waits at most this long for streams still '
                                     'behind', unit='s', range=NON_NEGATIVE)
    min_free_mb: int = param(50, 'free disk space a recording needs', unit='MiB',
                             range=Range(0))
    robot: str = param('', "the robot stored in each bag's metadata (a request's own wins)")
    perceive_parameters: bool = param(True, 'after each stop, store the task parameters '
                                            'perceived from object_topics in the metadata')
    object_topics: tuple[str, ...] = param(['/lfd/object/pose'],
                                           'PoseStamped topics of the objects (perception)')
