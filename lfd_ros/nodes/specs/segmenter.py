"""The parameters of ``segmenter``.

The detector's own (``detector`` ... ``min_delay``) are fields of
:class:`lfd_ros.core.bocpd.segmentation.SegmenterConfig`, which documents them; the defaults
here are that config's (a test keeps them equal).
"""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.nodes.params import POSITIVE, NodeParams, ParameterError, Range, param

#: ``lfd_ros.core.bocpd.segmentation.DETECTORS``, ``lfd_ros.core.preprocess.MODES`` and the
#: keys of ``lfd_ros.core.bocpd.models.MODELS`` (a test keeps them equal)
DETECTORS = ('bocpd', 'bocpdms')
PREPROCESS = ('raw', 'zscore', 'running')
MODELS = ('normal', 'independent', 'niw', 'bvar', 'trend')
#: ``SegmenterConfig.min_segment_s``, the minimum segment duration (a test keeps them equal)
MIN_SEGMENT_S = 0.5


@dataclass(frozen=True)
class SegmenterParams(NodeParams):
    """Online BOCPD / BOCPDMS on the live stream; offline on a bag (``/lfd/segment_bag``)."""

    features: tuple[str, ...] = param([''], "the features (['']: the feature scorer's "
                                            'selection, else every feature of the topics)')
    detector: str = param('bocpdms', 'BOCPDMS (a universe of AR models) or BOCPD (one model)',
                          choices=DETECTORS)
    model: str = param('independent', "BOCPD's observation model", choices=MODELS)
    preprocess: str = param('zscore', 'normalization of the features', choices=PREPROCESS)
    diff: bool = param(False, 'difference every feature first')
    diff_positions: bool = param(True, 'difference the position features (velocities)')
    lam_s: float = param(1.5, 'expected segment duration (the hazard)', unit='s',
                         range=POSITIVE)
    rate: float = param(100.0, 'feature rate of the time base', unit='Hz', range=POSITIVE)
    min_delay: int = param(5, 'samples a detection waits for (online)', range=Range(0))
    hands: tuple[str, ...] = param(['right', 'left'], 'the hands whose topics are subscribed')
    wrench_sensors: tuple[str, ...] = param(['right_hand', 'left_hand'],
                                            'the force/torque sensors whose topics are '
                                            'subscribed')
    bag_roots: tuple[str, ...] = param(['bags'], '/lfd/segment_bag reads bags inside these '
                                                 'folders')
    sensory_filter: bool = param(True, 'the live sensory filter (gripper, contact and motion '
                                       'events) makes changepoints final')
    filter_lag_s: float = param(1.5, "the sensory filter's lag (more than the minimum "
                                     'segment duration)', unit='s', range=POSITIVE)
    follow_recorder: bool = param(True, "the recorder's status bounds the demonstrations "
                                        '(false: one stream until a reset)')
    throttled: bool = param(True, "subscribe each sensor topic's throttled copy "
                                  '<topic>_throttle where one is published (sim_bridge, '
                                  'topic_tools throttle; its rate must be at least `rate`)')
    take_period: float = param(0.05, 'period of the sweep that takes the queued messages '
                                     '(each wake of the executor costs ~1 ms of Python)',
                               unit='s', range=Range(0.0, 0.5, low_open=True))

    def check(self) -> None:
        """The sensory filter's lag must exceed the minimum segment duration."""
        if self.sensory_filter and self.filter_lag_s <= MIN_SEGMENT_S:
            msg = (f"parameter 'filter_lag_s': expected more than the minimum segment duration "
                   f'({MIN_SEGMENT_S} s) while sensory_filter is on, got {self.filter_lag_s}')
            raise ParameterError(msg)
