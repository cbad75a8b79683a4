"""The parameters of ``lfd_monitor``."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.health import parse_rate_topics
from lfd_ros.nodes.params import POSITIVE, NodeParams, param
from lfd_ros.topics import CLOCK, JOINT_STATES

#: the simulated robot's sensor streams (sim_bridge's defaults); a real robot sets its own
DEFAULT_RATE_TOPICS = (f'{JOINT_STATES}=500', f'{CLOCK}=100')


def _rate_entries(entries: tuple[str, ...]) -> bool:
    """Every entry parses (a HealthError, a ValueError, names the bad one)."""
    parse_rate_topics(list(entries))
    return True


@dataclass(frozen=True)
class MonitorParams(NodeParams):
    """The health and version service of the graph, and /diagnostics."""

    expected_nodes: tuple[str, ...] = param([''], "nodes reported as errors while not running "
                                                  "(['']: none)")
    period: float = param(1.0, 'period of /lfd/graph_status and /diagnostics', unit='s',
                          range=POSITIVE)
    rate_topics: tuple[str, ...] = param(list(DEFAULT_RATE_TOPICS), 'sensor topics whose '
                                                                    'rate /diagnostics reports',
                                         check=_rate_entries,
                                         expect="'/topic=expected_hz' entries (rate > 0)")
