r"""BOCPD (Adams & MacKay 2007) as an estimator: ``fit(signal)``, ``predict()``, ``update(x)``.

The recursion is in :mod:`lfd_ros.core.bocpd.recursion`; this module handles the input (shape
checks, non-finite samples skipped and counted, the empirical-Bayes warm-up) and maps accepted
samples back to stream indices. A changepoint is the index of the first sample of a new segment
(0 is never reported), as in TCPDBench (:mod:`lfd_ros.core.metrics`).

References
----------
.. [1] R. P. Adams and D. J. C. MacKay, "Bayesian online changepoint detection",
   arXiv:0710.3742, 2007.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Self

import numpy as np

from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.hazards import make_hazard
from lfd_ros.core.bocpd.models import BayesianVAR, ObservationModel, make_model
from lfd_ros.core.bocpd.recursion import Detection, RunLengthRecursion


class SegmentSpan(NamedTuple):
    """A segment ``[start, end)`` of the stream (stream indices) and its most probable model."""

    start: int
    end: int
    model: str


def model_label(model: ObservationModel) -> str:
    """Display name of a model instance (``ar(2)`` for a BVAR with 2 lags)."""
    if isinstance(model, BayesianVAR):
        return model.name_with_order
    return model.name


class _RunLengthDetector:
    """Input handling shared by :class:`BOCPD` and :class:`~.bocpdms.BOCPDMS`."""

    def __init__(self, *, hazard: str, lam: float, threshold: float | None,
                 max_run_length: int | None, max_hypotheses: int | None, min_delay: int,
                 grace: int, empirical_bayes: bool, n_init: int) -> None:
        self.hazard = hazard
        self.lam = lam
        self.threshold = threshold
        self.max_run_length = max_run_length
        self.max_hypotheses = max_hypotheses
        self.min_delay = min_delay
        self.grace = grace
        self.empirical_bayes = empirical_bayes
        self.n_init = n_init
        make_hazard(hazard, lam=lam)            # validate early
        if n_init < 2:
            msg = f'n_init must be >= 2, got {n_init}'
            raise HyperparameterError(msg)
        self.reset()

    # --- to provide --------------------------------------------------------------------------
    def _build_models(self) -> tuple[list[ObservationModel], list[str], np.ndarray]:
        raise NotImplementedError

    # --- state -------------------------------------------------------------------------------
    def reset(self) -> Self:
        """Forget everything (a new stream); hyperparameters stay."""
        self.n_features_: int | None = None
        self.n_samples_ = 0              # samples offered (including skipped ones)
        self.n_skipped_ = 0              # non-finite samples skipped
        self.detections_: list[Detection] = []
        self._rec: RunLengthRecursion | None = None
        self._index: list[int] = []      # stream index of each accepted sample
        self._warmup: list[tuple[int, np.ndarray]] = []
        return self

    def _recursion_type(self, models: list[ObservationModel]) -> type[RunLengthRecursion]:
        """The recursion that runs ``models`` (the per-model one by default)."""
        return RunLengthRecursion

    def _start(self, n_features: int) -> None:
        models, names, log_q = self._build_models()
        hz = make_hazard(self.hazard, lam=self.lam)
        self._rec = self._recursion_type(models)(
            models, names, log_q, hz, n_features=n_features, threshold=self.threshold,
            max_run_length=self.max_run_length, max_hypotheses=self.max_hypotheses,
            min_delay=self.min_delay, grace=self.grace)

    def _check(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1) if np.ndim(x) <= 1 else np.asarray(x)
        if x.ndim != 1:
            msg = f'a sample must be a 1-D vector of features, got shape {np.shape(x)}'
            raise InputShapeError(msg)
        if self.n_features_ is None:
            if x.shape[0] < 1:
                msg = 'a sample must have at least one feature, got 0'
                raise InputShapeError(msg)
            self.n_features_ = int(x.shape[0])
        elif x.shape[0] != self.n_features_:
            msg = (f'sample {self.n_samples_} has {x.shape[0]} features, '
                   f'the stream has {self.n_features_}')
            raise InputShapeError(msg)
        return x

    # --- online ------------------------------------------------------------------------------
    def update(self, x: np.ndarray | Sequence[float]) -> list[Detection]:
        """Absorb one sample (``n_features`` values); return the detections it triggers.

        Non-finite samples are skipped and counted in ``n_skipped_``. With
        ``empirical_bayes``, the first ``n_init`` finite samples are buffered, set the prior,
        and are then processed (so detections start after the warm-up).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 1 or x.shape[0] != self.n_features_:
            x = self._check(x)
        idx = self.n_samples_
        self.n_samples_ += 1
        if not math.isfinite(x.sum()):
            self.n_skipped_ += 1
            return []
        if self._rec is None:
            if self.empirical_bayes:
                self._warmup.append((idx, x.copy()))
                if len(self._warmup) < self.n_init:
                    return []
                return self._flush_warmup()
            self._start(len(x))
        return self._step(idx, x)

    def _flush_warmup(self) -> list[Detection]:
        data = np.array([w[1] for w in self._warmup])
        self._prepare_prior(data)
        self._start(data.shape[1])
        out: list[Detection] = []
        for i, xi in self._warmup:
            out.extend(self._step(i, xi))
        self._warmup = []
        return out

    def _prepare_prior(self, data: np.ndarray) -> None:
        self._eb_data = data

    def _step(self, idx: int, x: np.ndarray) -> list[Detection]:
        assert self._rec is not None
        self._index.append(idx)
        det = self._rec.step(x)
        if det is None:
            return []
        ix = self._index
        det = det._replace(index=ix[det.index], detected_at=ix[det.detected_at],
                           delay=ix[det.detected_at] - ix[det.index])
        self.detections_.append(det)
        return [det]

    # --- offline -----------------------------------------------------------------------------
    def fit(self, signal: np.ndarray) -> Self:
        """Run over a whole ``(n_samples, n_features)`` (or 1-D) signal from a fresh state."""
        sig = np.asarray(signal, dtype=float)
        if sig.ndim == 1:
            sig = sig[:, None]
        if sig.ndim != 2 or sig.shape[1] < 1:
            msg = f'signal must be (n_samples, n_features), got shape {np.shape(signal)}'
            raise InputShapeError(msg)
        self.reset()
        if sig.shape[0] == 0:
            msg = 'signal is empty (0 samples)'
            raise InputShapeError(msg)
        for row in sig:
            self.update(row)
        if self._rec is None and self._warmup:      # fewer finite samples than n_init
            self._flush_warmup()
        return self

    def _require(self) -> RunLengthRecursion:
        if self._rec is None:
            msg = 'no finite sample processed yet: call fit(signal) or update(x) first'
            raise InputShapeError(msg)
        return self._rec

    def segments(self) -> list[SegmentSpan]:
        """The MAP segmentation (Fearnhead & Liu) as stream-index spans with their model."""
        rec = self._require()
        ix = self._index
        spans = []
        for s, e, m in rec.map_segments():
            start = 0 if s == 0 else ix[s]
            end = self.n_samples_ if e == len(ix) else ix[e]
            spans.append(SegmentSpan(start, end, m))
        return spans

    def predict(self) -> list[int]:
        """Changepoints of the MAP segmentation: first sample of every segment but the first."""
        return [s.start for s in self.segments()[1:]]

    def online_changepoints(self) -> list[int]:
        """Changepoints detected causally so far (``detections_``' indices)."""
        return [d.index for d in self.detections_]

    # --- introspection -----------------------------------------------------------------------
    @property
    def n_hypotheses_(self) -> int:
        """Live run-length hypotheses (all models)."""
        return 0 if self._rec is None else self._rec.n_hypotheses

    @property
    def log_evidence_(self) -> float:
        """:math:`\\log p(x_{1:t})` of the accepted samples (up to pruning)."""
        return 0.0 if self._rec is None else self._rec.log_evidence

    @property
    def map_run_length_(self) -> int:
        rec = self._require()
        return rec.t - rec.map_start

    def run_length_posterior(self) -> tuple[np.ndarray, np.ndarray]:
        """``(run_lengths, probabilities)`` of the live hypotheses (summed over models)."""
        rl, pr, _ = self._require().run_length_posterior()
        out = np.zeros(int(rl.max()) + 1)
        np.add.at(out, rl, pr)
        nz = np.flatnonzero(out)
        return nz, out[nz]


class BOCPD(_RunLengthDetector):
    r"""Bayesian online changepoint detection with one observation model.

    Args:
        model: name in :data:`~lfd_ros.core.bocpd.models.MODELS` or a model instance.
        model_params: hyperparameters of the named model (see its class).
        hazard: name in :data:`~lfd_ros.core.bocpd.hazards.HAZARDS`.
        lam: expected segment length (samples) of the constant hazard, :math:`H = 1/\lambda`.
        threshold: prune hypotheses whose posterior probability is below it (None: never).
        max_run_length: prune runs longer than this (None: unbounded).
        max_hypotheses: keep at most this many hypotheses, the most probable (None: all).
        grace: hypotheses younger than ``grace`` samples are not pruned by ``threshold``.
        min_delay: an online detection is issued once the MAP run started at the candidate
            changepoint has lasted ``min_delay`` more samples.
        empirical_bayes: set the prior from the first ``n_init`` samples (the model's
            ``empirical_prior``) instead of the documented defaults.
        n_init: warm-up length for ``empirical_bayes``.
    """

    def __init__(self, *, model: str | ObservationModel = 'independent',
                 model_params: Mapping[str, Any] | None = None, hazard: str = 'constant',
                 lam: float = 250.0, threshold: float | None = 1e-4,
                 max_run_length: int | None = None, max_hypotheses: int | None = 200,
                 min_delay: int = 5, grace: int = 30, empirical_bayes: bool = False,
                 n_init: int = 20) -> None:
        self.model = model
        self.model_params = dict(model_params or {})
        if isinstance(model, str):
            make_model(model, **self.model_params)      # validate early
        super().__init__(hazard=hazard, lam=lam, threshold=threshold,
                         max_run_length=max_run_length, max_hypotheses=max_hypotheses,
                         min_delay=min_delay, grace=grace, empirical_bayes=empirical_bayes,
                         n_init=n_init)

    def _build_models(self) -> tuple[list[ObservationModel], list[str], np.ndarray]:
        if isinstance(self.model, str):
            mdl = make_model(self.model, **self.model_params)
        else:
            mdl = self.model
        data = getattr(self, '_eb_data', None)
        if self.empirical_bayes and data is not None:
            mdl.empirical_prior(data)
        return [mdl], [model_label(mdl)], np.zeros(1)

