"""The parameters of ``lfd_monitor``."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.health import parse_rate_topics
from lfd_ros.nodes.params import POSITIVE, NodeParams, ParameterError, Range, param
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
                                                                    'rate /diagnostics and '
                                                                    '/lfd/health report',
                                         check=_rate_entries,
                                         expect="'/topic=expected_hz' entries (rate > 0)")
    rate_window: float = param(1.0, 'length of a rate check window: the monitor subscribes to '
                                    'each rate topic this long (at least 3 periods of its '
                                    'expected rate)', unit='s', range=Range(0.0, 60.0,
                                                                            low_open=True))
    rate_check_period: float = param(10.0, 'a rate check window opens this often; in between '
                                           'the monitor holds no subscription to the rate '
                                           'topics (their publishers may stop computing them)',
                                     unit='s', range=POSITIVE)

    def check(self) -> None:
        """A window fits in the check period."""
        if self.rate_window >= self.rate_check_period:
            msg = (f"parameter 'rate_window': expected less than rate_check_period "
                   f'({self.rate_check_period:g} s), got {self.rate_window:g}')
            raise ParameterError(msg)
