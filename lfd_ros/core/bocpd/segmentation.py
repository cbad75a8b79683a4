r"""Segmenting a demonstration: preprocessing, a detector, sensory filtering, and scoring.

One configuration (:class:`SegmenterConfig`) drives the offline path
(:func:`segment_signal`, :func:`segment_demonstration`: the MAP segmentation) and the online
one (:class:`OnlineSegmenter`: causal detections, sample by sample), so a live stream and a bag
are segmented by the same code. Ground truth, when the demonstration has phases, is scored with
the TCPDBench metrics of :mod:`lfd_ros.core.metrics` (F1 with a margin in seconds, covering).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lfd_ros.core.bocpd.bocpdms import BOCPDMS
from lfd_ros.core.bocpd.detector import BOCPD, SegmentSpan, _RunLengthDetector
from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.models import BayesianVAR, make_model
from lfd_ros.core.bocpd.recursion import Detection
from lfd_ros.core.demo import Demonstration
from lfd_ros.core.metrics import covering, f_measure
from lfd_ros.core.preprocess import Preprocessor, RunningNormalizer, zscore
from lfd_ros.core.sensory import (
    SensoryEvent,
    SensoryFilter,
    contact_events,
    continuation,
    gripper_events,
    motion_events,
    pair_pauses,
)

DETECTORS = ('bocpd', 'bocpdms')


@dataclass(frozen=True)
class SegmenterConfig:
    r"""Everything that defines a segmentation run (documented defaults).

    Attributes:
        detector: ``'bocpdms'`` (model universe ``ar_orders``) or ``'bocpd'`` (``model``).
        model: observation model of ``'bocpd'`` (a name of the model registry).
        model_params: its hyperparameters.
        ar_orders: the BOCPDMS universe: one BVAR-NIG model per order (0: mean only).
        b0: prior noise scale of the BOCPDMS models: a number, or ``'robust'`` (offline: per
            feature, from the median absolute first difference of the whole signal,
            :math:`b_0 = a_0 (1.4826\,\mathrm{MAD}(\Delta x)/\sqrt 2)^2`; online: 1e-3).
        lam_s: expected segment duration in seconds (hazard ``1 / (lam_s * rate)``).
        preprocess: ``'zscore'`` (offline; ``'running'`` online), ``'running'`` or ``'raw'``.
        diff: difference every feature first.
        diff_positions: difference the position features (names with ``position``) of a
            demonstration: they become velocities, so the AR models see each movement's
            profile instead of a smooth ramp.
        threshold, max_hypotheses, min_delay: pruning and online detection (see ``BOCPD``).
        empirical_bayes: priors from the first ``n_init`` samples.
        sensory: filter with gripper and contact events when the features allow it.
        sensory_only: features ending so feed the sensory events only, not the detector
            (when ``sensory`` is on and other features remain).
        snap_s: move changepoints within this many seconds onto a sensory event.
        min_segment_s: minimum segment duration in seconds.
        motion: end-effector motion events (the hand starts, stops, pauses) join the gripper
            and contact events (:func:`sensory_events`).
        confirm: keep only detector changepoints that an event supports (the sensory filter's
            ``require_confirmation``).
        add_motion: motion events mark phase changes even where the detector missed them
            (like the gripper's ``gripper_close`` and ``gripper_opened``, always added).
    """

    detector: str = 'bocpdms'
    model: str = 'independent'
    model_params: dict[str, Any] = field(default_factory=dict)
    ar_orders: tuple[int, ...] = (1, 2, 3)
    b0: float | str = 'robust'
    lam_s: float = 1.5
    preprocess: str = 'zscore'
    diff: bool = False
    diff_positions: bool = True
    threshold: float | None = 1e-4
    max_hypotheses: int | None = 200
    min_delay: int = 5
    empirical_bayes: bool = False
    n_init: int = 20
    sensory: bool = True
    sensory_only: tuple[str, ...] = ('/gripper_opening', '/grip_force')
    snap_s: float = 0.3
    min_segment_s: float = 0.5
    motion: bool = True
    confirm: bool = True
    add_motion: bool = True

    def __post_init__(self) -> None:
        if self.detector not in DETECTORS:
            msg = f'unknown detector {self.detector!r}; valid: {list(DETECTORS)}'
            raise HyperparameterError(msg)
        if self.detector == 'bocpd':
            make_model(self.model, **self.model_params)
        Preprocessor(mode=self.preprocess)

    def with_(self, **changes: Any) -> SegmenterConfig:
        return replace(self, **changes)

    def make_filter(self, rate: float) -> SensoryFilter:
        """The sensory filter of this configuration at ``rate`` Hz."""
        adds = ['gripper_close', 'gripper_opened']
        if self.add_motion:
            adds += ['motion_start', 'motion_stop', 'motion_pause']
        return SensoryFilter(snap=int(round(self.snap_s * rate)),
                             min_segment=max(1, int(round(self.min_segment_s * rate))),
                             require_confirmation=self.confirm, add_kinds=adds)

    def make_detector(self, rate: float, *, noise: np.ndarray | None = None
                      ) -> _RunLengthDetector:
        lam = max(self.lam_s * rate, 2.0)
        common: dict[str, Any] = {
            'lam': lam, 'threshold': self.threshold, 'max_hypotheses': self.max_hypotheses,
            'min_delay': self.min_delay, 'empirical_bayes': self.empirical_bayes,
            'n_init': self.n_init}
        if self.detector == 'bocpd':
            return BOCPD(model=self.model, model_params=self.model_params, **common)
        if isinstance(self.b0, str):
            b0: float | np.ndarray = 1e-3 if noise is None else noise
        else:
            b0 = self.b0
        models = [BayesianVAR(lags=p, b0=b0) for p in self.ar_orders]
        return BOCPDMS(models=models, **common)


@dataclass(frozen=True)
class SegmentationResult:
    """The outcome of :func:`segment_demonstration` (indices are samples of the demo)."""

    changepoints: list[int]
    segments: list[SegmentSpan]
    detector_changepoints: list[int]
    events: list[SensoryEvent]
    features: tuple[str, ...]
    n_samples: int
    n_skipped: int
    ground_truth: list[int] | None = None
    f1: float | None = None
    covering: float | None = None


def sensory_events(demo: Demonstration, *, contact_onset: float = 2.0,
                   motion: bool = True, max_pause_s: float = 0.8,
                   max_continuation: float = 0.9) -> list[SensoryEvent]:
    """Gripper, contact and (``motion``) end-effector motion events of a demonstration.

    Gripper events come from ``*/gripper_opening``, contact events from ``*/grip_force``,
    motion events (:func:`~lfd_ros.core.sensory.motion_events`) from each
    ``<effector>/linear_velocity_{x,y,z}`` triple, or the rate-scaled difference of
    ``<effector>/position_{x,y,z}`` when the velocity is not recorded. A rest of at most
    ``max_pause_s`` between two movements is one ``motion_pause``
    (:func:`~lfd_ros.core.sensory.pair_pauses`), dropped when the hand carries on along the
    same path through it (:func:`~lfd_ros.core.sensory.continuation` above
    ``max_continuation``: a hesitation, not a new movement).
    """
    base: list[SensoryEvent] = []
    rate = demo.rate or 100.0
    effectors: set[str] = set()
    for name in demo.feature_names:
        if name.endswith('/gripper_opening'):
            base += gripper_events(demo.column(name))
        elif name.endswith('/grip_force'):
            base += contact_events(demo.column(name), onset=contact_onset)
        elif name.endswith(('/linear_velocity_x', '/position_x')) and motion:
            effectors.add(name.rsplit('/', 1)[0])
    base = sorted(set(base))
    events = list(base)
    for eff in sorted(effectors):
        if all(demo.has(f'{eff}/linear_velocity_{a}') for a in 'xyz'):
            v = np.column_stack([demo.column(f'{eff}/linear_velocity_{a}') for a in 'xyz'])
        elif all(demo.has(f'{eff}/position_{a}') for a in 'xyz') and eff.endswith('_hand'):
            pos = np.column_stack([demo.column(f'{eff}/position_{a}') for a in 'xyz'])
            v = np.vstack([np.zeros((1, 3)), np.diff(pos, axis=0) * rate])
        else:
            continue
        paired = pair_pauses([*base, *motion_events(v, rate)], int(round(max_pause_s * rate)))
        events += [e for e in paired if e.kind.startswith('motion_') and not (
            e.kind == 'motion_pause' and continuation(v, e.index, rate) > max_continuation)]
    return sorted(set(events))


def robust_noise(x: np.ndarray, *, floor: float = 1e-6) -> np.ndarray:
    """Per-feature one-step noise variance from the median absolute first difference."""
    d = np.diff(x, axis=0)
    d = np.where(np.isfinite(d), d, np.nan)
    if d.shape[0] == 0:
        return np.full(x.shape[1], 1e-3)
    with np.errstate(all='ignore'):
        mad = np.nanmedian(np.abs(d - np.nanmedian(d, axis=0)), axis=0)
    var = (1.4826 * np.nan_to_num(mad)) ** 2 / 2.0
    result: np.ndarray = np.maximum(var, floor)
    return result


def diff_mask(names: Sequence[str], config: SegmenterConfig) -> np.ndarray | bool:
    """Which features to difference: all (``diff``), the positions, or none."""
    if config.diff:
        return True
    if config.diff_positions and config.preprocess != 'raw':
        return np.array(['position' in n for n in names])
    return False


def segment_signal(x: np.ndarray, *, rate: float = 100.0,
                   config: SegmenterConfig | None = None,
                   diff: np.ndarray | bool | None = None) -> tuple[list[int], list[SegmentSpan],
                                                                   _RunLengthDetector]:
    """MAP changepoints and segments of a plain ``(n_samples, n_features)`` signal.

    ``diff`` (a bool or one per feature) overrides ``config.diff``.

    Raises:
        InputShapeError: ``x`` is not a non-empty (n_samples, n_features) array (a ``ValueError``
            too).
    """
    cfg = config or SegmenterConfig()
    sig = np.asarray(x, dtype=float)
    if sig.ndim == 1:
        sig = sig[:, None]
    if sig.ndim != 2 or sig.shape[0] == 0 or sig.shape[1] == 0:
        msg = f'signal must be a non-empty (n_samples, n_features) array, got {sig.shape}'
        raise InputShapeError(msg)
    mask = cfg.diff if diff is None else diff
    pre = Preprocessor(mode=cfg.preprocess, diff=mask).transform(sig)
    det = cfg.make_detector(rate, noise=robust_noise(pre)).fit(pre)
    return det.predict(), det.segments(), det


def _label_segments(cps: Sequence[int], spans: Sequence[SegmentSpan],
                    n: int) -> list[SegmentSpan]:
    """Segments of the filtered changepoints, each with the model covering most of it."""
    bounds = [0, *cps, n]
    out = []
    for s, e in zip(bounds[:-1], bounds[1:], strict=False):
        best, model = -1, ''
        for sp in spans:
            ov = min(e, sp.end) - max(s, sp.start)
            if ov > best:
                best, model = ov, sp.model
        out.append(SegmentSpan(s, e, model))
    return out


def segment_demonstration(demo: Demonstration, *, features: Sequence[str] | None = None,
                          config: SegmenterConfig | None = None,
                          margin_s: float = 0.25) -> SegmentationResult:
    """Segment ``demo`` on ``features`` (default: all) and score it against its phases.

    Raises:
        InputShapeError: the demonstration has no samples, or lacks a requested feature.
    """
    cfg = config or SegmenterConfig()
    if demo.n_samples == 0:
        msg = f'demonstration {demo.name!r} has no samples'
        raise InputShapeError(msg)
    names = tuple(features) if features else demo.feature_names
    missing = [f for f in names if not demo.has(f)]
    if missing:
        msg = f'demonstration {demo.name!r} has no feature(s) {missing[:5]}'
        raise InputShapeError(msg)
    rate = demo.rate or 100.0
    det_names = names
    if cfg.sensory:
        cont = tuple(f for f in names if not f.endswith(cfg.sensory_only))
        det_names = cont or names
    sub = demo.select(det_names)
    cps, spans, det = segment_signal(sub.features, rate=rate, config=cfg,
                                     diff=diff_mask(det_names, cfg))
    events: list[SensoryEvent] = []
    final = list(cps)
    if cfg.sensory:
        events = sensory_events(demo, motion=cfg.motion)
        final = cfg.make_filter(rate).filter(cps, events, demo.n_samples)
    segs = _label_segments(final, spans, demo.n_samples)
    truth = demo.phase_boundaries() if demo.phases is not None else None
    f1 = cov = None
    if truth is not None:
        margin = int(round(margin_s * rate))
        f1 = f_measure({'truth': truth}, final, margin=margin)
        cov = covering({'truth': truth}, final, demo.n_samples)
    return SegmentationResult(changepoints=final, segments=segs, detector_changepoints=cps,
                              events=events, features=names, n_samples=demo.n_samples,
                              n_skipped=det.n_skipped_, ground_truth=truth, f1=f1,
                              covering=cov)


class OnlineSegmenter:
    """Causal segmentation of a live stream: preprocessing and detector sample by sample.

    :meth:`update` returns the detections of that sample and, for each, the segment it
    closes ``(start, end)``. Unless ``preprocess='raw'``, the first ``warmup`` finite samples
    are held back: their mean and standard deviation scale the stream (``'zscore'``: fixed
    from then on; ``'running'``: updated with every sample, Welford), and their robust noise
    level sets the BOCPDMS prior (``b0='robust'``). The detector then sees them, and the
    stream, in order: indices are unchanged, only the first detections wait for the warm-up.
    """

    def __init__(self, config: SegmenterConfig | None = None, *, rate: float = 100.0,
                 n_features: int | None = None, feature_names: Sequence[str] | None = None,
                 warmup: int = 20) -> None:
        self.config = config or SegmenterConfig()
        self.rate = rate
        self.n_features = n_features
        self.feature_names = tuple(feature_names) if feature_names else None
        self.warmup = warmup
        self.reset()

    def reset(self) -> None:
        cfg = self.config
        mask = diff_mask(self.feature_names, cfg) if self.feature_names else cfg.diff
        self.pre_ = Preprocessor(mode='raw', diff=mask)
        self.run_ = RunningNormalizer(warmup=0)
        self.buffer_: list[np.ndarray] | None = []
        self.mean_: np.ndarray | None = None
        self.std_: np.ndarray | None = None
        self.detector_: _RunLengthDetector | None = None
        self.segment_start_ = 0
        self.n_samples_ = 0

    def update(self, x: np.ndarray) -> list[tuple[Detection, tuple[int, int]]]:
        """Feed one sample; the detections it completes, each with the span it closes.

        Raises:
            InputShapeError: the sample's feature count differs from the segmenter's.
        """
        v = np.asarray(x, dtype=float).reshape(-1)
        if self.n_features is not None and v.shape[0] != self.n_features:
            msg = f'sample has {v.shape[0]} features, the segmenter expects {self.n_features}'
            raise InputShapeError(msg)
        self.n_samples_ += 1
        v = self.pre_.update(v)
        if self.buffer_ is not None:
            self.buffer_.append(v)
            finite = [b for b in self.buffer_ if np.isfinite(b).all()]
            if len(finite) < self.warmup:
                return []
            fin = np.array(finite)
            if self.config.preprocess == 'raw':
                self.mean_, self.std_ = np.zeros(fin.shape[1]), np.ones(fin.shape[1])
            else:
                _, self.mean_, self.std_ = zscore(fin)
            for b in finite:
                self.run_.update(b)
            rows = [(b - self.mean_) / self.std_ for b in self.buffer_]
            self.detector_ = self.config.make_detector(
                self.rate, noise=robust_noise((fin - self.mean_) / self.std_))
            self.buffer_ = None
            return self._feed(rows)
        assert self.mean_ is not None and self.std_ is not None
        if self.config.preprocess == 'running':
            return self._feed([self.run_.update(v)])
        return self._feed([(v - self.mean_) / self.std_])

    def _feed(self, rows: list[np.ndarray]) -> list[tuple[Detection, tuple[int, int]]]:
        assert self.detector_ is not None
        out = []
        for row in rows:
            for d in self.detector_.update(row):
                out.append((d, (self.segment_start_, d.index)))
                self.segment_start_ = d.index
        return out

    @property
    def n_skipped_(self) -> int:
        return 0 if self.detector_ is None else self.detector_.n_skipped_
