"""The sensory filter on a live stream: the offline filter, run with a fixed lag.

The offline filter (:meth:`SegmenterConfig.make_filter`, events from :func:`sensory_events`)
looks a little into the future: a hand's stop is known once it has rested, a stop and the next
start pair into one pause, nearby changepoints merge. Online, :class:`OnlineSensoryFilter`
keeps the recent sensory samples (gripper opening, grip force, hand velocity) and the
detector's changepoints, re-runs that same filter every ``every_s`` seconds over the last
``window_s`` seconds, and makes final the changepoints at least ``lag_s`` seconds old: the
filter's decisions over the past, ``lag_s`` late. A changepoint, once final, is never taken
back; a later one must lie ``min_segment_s`` after it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

from lfd_ros.core.bocpd.errors import InputShapeError
from lfd_ros.core.bocpd.segmentation import SegmenterConfig, sensory_events
from lfd_ros.core.demo import Demonstration

SENSORY_SUFFIXES = ('/gripper_opening', '/grip_force', '/linear_velocity_x',
                    '/linear_velocity_y', '/linear_velocity_z')


def sensory_feature_names(hands: Sequence[str]) -> tuple[str, ...]:
    """The features the live filter reads, per hand (``right`` -> ``right_hand/...``)."""
    return tuple(f'{h}_hand{s}' for h in hands for s in SENSORY_SUFFIXES)


class OnlineSensoryFilter:
    """Final, filtered changepoints of a live stream, ``lag_s`` seconds late (see module doc).

    Args:
        config: the segmentation configuration (its filter settings are used).
        rate: samples per second.
        names: the names of the sensory columns :meth:`update` receives.
        lag_s: how old a changepoint must be to become final.
        every_s: how often the filter runs.
        window_s: how much of the past it sees (bounds the cost per run).

    Raises:
        InputShapeError: ``lag_s`` does not exceed the config's ``min_segment_s``.
    """

    def __init__(self, config: SegmenterConfig, rate: float, names: Sequence[str], *,
                 lag_s: float = 1.5, every_s: float = 0.25, window_s: float = 60.0) -> None:
        if lag_s <= config.min_segment_s:
            msg = f'lag_s ({lag_s}) must exceed min_segment_s ({config.min_segment_s})'
            raise InputShapeError(msg)
        self.config = config
        self.rate = float(rate)
        self.names = tuple(names)
        self.lag = int(round(lag_s * rate))
        self.every = max(1, int(round(every_s * rate)))
        self.window = max(self.lag * 2, int(round(window_s * rate)))
        self.min_segment = max(1, int(round(config.min_segment_s * rate)))
        self.filter = config.make_filter(rate)
        self.reset()

    def reset(self) -> None:
        """A new demonstration."""
        self.rows_: deque[np.ndarray] = deque(maxlen=self.window)
        self.detections_: list[int] = []
        self.final_: list[int] = []
        self.n_samples_ = 0

    def update(self, sensory: np.ndarray, detections: Iterable[int] = ()) -> list[int]:
        """Add one sample's sensory values and the detector's new changepoints (indices).

        Returns the changepoints that became final with this sample (sample indices).

        Raises:
            InputShapeError: ``row`` has not one value per sensory feature.
        """
        row = np.asarray(sensory, dtype=float).reshape(-1)
        if row.shape[0] != len(self.names):
            msg = f'sensory sample has {row.shape[0]} values, the filter expects {len(self.names)}'
            raise InputShapeError(msg)
        self.rows_.append(row)
        self.n_samples_ += 1
        self.detections_ += [int(d) for d in detections]
        if self.n_samples_ % self.every:
            return []
        return self._run()

    def flush(self) -> list[int]:
        """The end of the stream: everything still pending becomes final."""
        return self._run(final=True)

    def _run(self, *, final: bool = False) -> list[int]:
        n = self.n_samples_
        start = n - len(self.rows_)                       # index of the oldest row kept
        if len(self.rows_) < 2:
            return []
        x = np.array(self.rows_)
        demo = Demonstration(name='live', task='', robot='', t=np.arange(len(x)) / self.rate,
                             features=x, feature_names=self.names)
        events = sensory_events(demo, motion=self.config.motion)
        dets = [d - start for d in self.detections_ if d >= start]
        # the stream goes on past `n`: no end trimming of the recent part by the filter
        cps = self.filter.filter(dets, events, len(x) + (0 if final else self.min_segment))
        horizon = n if final else n - self.lag
        out = []
        last = self.final_[-1] if self.final_ else None
        for c in (c + start for c in cps):
            if c >= horizon or c < self.min_segment:
                continue
            if last is not None and c < last + self.min_segment:
                continue
            out.append(c)
            last = c
        self.final_ += out
        return out
