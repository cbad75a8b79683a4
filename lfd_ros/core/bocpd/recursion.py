r"""The run-length recursion shared by BOCPD and BOCPDMS, in log space, with pruning.

Notation (also used by :mod:`lfd_ros.core.bocpd`): :math:`x_t` the sample at (accepted) index
:math:`t`; :math:`r_t \ge 1` the number of samples of the current segment *including*
:math:`x_t` (so :math:`r_t = 1` means a changepoint at :math:`t`: a new segment starts with
:math:`x_t`); :math:`m_t` the observation model of the current segment (BOCPDMS);
:math:`\pi_m^{(r)}(x_t)` the predictive density of model :math:`m` given the run's last
:math:`r` samples, :math:`\pi_m^{(0)}` its prior predictive; :math:`H` the hazard and
:math:`q(m)` the model prior. The joint of Eqs. (3)-(4) of [1]_, extended to a model universe
as in Eq. (4) of [2]_, is

.. math::

    p(r_t = r + 1, m, x_{1:t}) &= p(r_{t-1} = r, m, x_{1:t-1})\,(1 - H)\,\pi_m^{(r)}(x_t),\\
    p(r_t = 1, m, x_{1:t}) &= q(m)\,H\,\pi_m^{(0)}(x_t) \sum_{r', m'} p(r_{t-1}=r', m', x_{1:t-1}),

normalized every step (so the sum is 1 and the change-point mass is
:math:`\log H + \log q(m) + \log\pi_m^{(0)}(x_t)`). Here the new segment's first sample is
scored under the prior, the "change before :math:`x_t`" convention of [2]_.

The MAP segmentation is the online Viterbi recursion of Fearnhead and Liu (Sec. 3 of [3]_):
with :math:`M_t` the log probability of the best segmentation of :math:`x_{1:t}`,

.. math::

    V_t(s, m) &= V_{t-1}(s, m) + \log(1 - H) + \log\pi_m^{(t-s)}(x_t), \quad s < t,\\
    V_t(t, m) &= M_{t-1} + \log H + \log q(m) + \log\pi_m^{(0)}(x_t),\qquad
    M_t = \max_{s, m} V_t(s, m),

keeping one back-pointer (start, model) per sample.

Online (causal) detections: at sample :math:`t`, with :math:`s` the start of the MAP
hypothesis, a changepoint at :math:`s` is reported once :math:`t - s \ge` ``min_delay`` and
:math:`s` is more than ``2 min_delay`` samples after the last one reported (the MAP start
wavering by a sample or two is the same change). Pruning removes hypotheses whose posterior
falls below ``threshold`` (unless younger than ``grace`` samples: a young run's posterior is
still volatile, and the MAP path may need it later), runs longer than ``max_run_length``,
and all but the
``max_hypotheses`` most probable, every ``prune_every`` samples (the bounds hold within
``prune_every`` hypotheses); the MAP and the Viterbi-best hypotheses are never pruned.

References
----------
.. [1] R. P. Adams and D. J. C. MacKay, "Bayesian online changepoint detection",
   arXiv:0710.3742, 2007.
.. [2] J. Knoblauch and T. Damoulas, "Spatio-temporal Bayesian on-line changepoint detection
   with model selection", ICML 2018.
.. [3] P. Fearnhead and Z. Liu, "On-line inference for multiple changepoint problems",
   JRSS B 69(4), 2007.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.hazards import ConstantHazard
from lfd_ros.core.bocpd.models.base import ObservationModel

_sum = np.add.reduce


class Detection(NamedTuple):
    """A causal (online) changepoint detection.

    ``index``: first sample of the new segment; ``detected_at``: the sample at which it was
    detected; ``delay``: ``detected_at - index`` (samples); ``probability``: posterior
    probability, at detection, that a segment started at or after ``index``; ``model``: most
    probable model of the new segment; ``run_length``: MAP run length at detection.
    """

    index: int  # type: ignore[assignment]  # a field named like tuple.index
    detected_at: int
    delay: int
    probability: float
    model: str
    run_length: int


def check_pruning(threshold: float | None, max_run_length: int | None,
                  max_hypotheses: int | None) -> None:
    """Refuse pruning settings no recursion can run.

    Raises:
        HyperparameterError: ``threshold`` outside [0, 1), or a bound below 1.
    """
    if threshold is not None and not 0.0 <= threshold < 1.0:
        msg = f'pruning threshold must be in [0, 1), got {threshold}'
        raise HyperparameterError(msg)
    for name, v in (('max_run_length', max_run_length), ('max_hypotheses', max_hypotheses)):
        if v is not None and v < 1:
            msg = f'{name} must be >= 1 or None, got {v}'
            raise HyperparameterError(msg)


class RunLengthRecursion:
    """State of the recursion over accepted samples (see the module docstring).

    Raises:
        HyperparameterError: a pruning ``threshold`` outside [0, 1), or ``max_hypotheses`` /
            ``min_delay`` below 1.
    """

    def __init__(self, models: Sequence[ObservationModel], model_names: Sequence[str],
                 log_prior: np.ndarray, hazard: ConstantHazard, *, n_features: int,
                 threshold: float | None, max_run_length: int | None,
                 max_hypotheses: int | None, min_delay: int, grace: int = 20,
                 prune_every: int = 8) -> None:
        check_pruning(threshold, max_run_length, max_hypotheses)
        self.models = list(models)
        self.names = list(model_names)
        self.log_q = np.asarray(log_prior, dtype=float)
        self.log_h = hazard.log_h
        self.log_1mh = hazard.log_1mh
        self.log_thr = math.log(threshold) if threshold else -math.inf
        self.max_run_length = max_run_length
        self.max_hypotheses = max_hypotheses
        self.min_delay = int(min_delay)
        self.grace = int(grace)
        self.prune_every = int(prune_every)
        # pruning runs every ``prune_every`` samples, or at once past the hypothesis budget
        self.hard_cap = (max_hypotheses + prune_every) if max_hypotheses else 1 << 62
        cap = (max_hypotheses + prune_every + 2) if max_hypotheses else 64
        if max_run_length:
            cap = min(cap, max_run_length + prune_every + 2)
        for mdl in self.models:
            mdl.initialize(n_features, cap)
        k = len(self.models)
        self.cap = [cap] * k
        self.n = [0] * k
        # row 0: log posterior of each hypothesis; row 1: its Viterbi value (one array, so that
        # both recursions cost one numpy call per step)
        self.lv = [np.full((2, cap), -np.inf) for _ in range(k)]
        self.logp = [a[0] for a in self.lv]
        self.vit = [a[1] for a in self.lv]
        self.start = [np.zeros(cap, dtype=np.intp) for _ in range(k)]
        self.t = 0                      # accepted samples so far
        self.bp_start: list[int] = []   # Viterbi back-pointers, one per accepted sample
        self.bp_model: list[int] = []
        self.log_evidence = 0.0
        self.last_detected = 0
        self.vbest = 0.0
        self.map_start = 0
        self.map_model = 0
        self.map_prob = 1.0

    def _ensure(self, j: int, size: int) -> None:
        self.models[j].ensure_capacity(size)
        if size <= self.cap[j]:
            return
        new = max(size, 2 * self.cap[j])
        a = np.full((2, new), -np.inf)
        a[:, :self.cap[j]] = self.lv[j]
        self.lv[j], self.logp[j], self.vit[j] = a, a[0], a[1]
        s = np.zeros(new, dtype=np.intp)
        s[:self.cap[j]] = self.start[j]
        self.start[j] = s
        self.cap[j] = new

    def step(self, x: np.ndarray) -> Detection | None:
        """Absorb one finite sample; return the online detection it triggers, if any."""
        if len(self.models) == 1 and self.t:
            return self._step_single(x)
        t = self.t
        first = t == 0
        k = len(self.models)
        top = -np.inf
        mt = mi = vj = vi = 0
        vtop = -np.inf
        for j in range(k):
            mdl = self.models[j]
            n = self.n[j]
            if n + 2 > self.cap[j]:
                self._ensure(j, n + 2)
            lp = mdl.log_predictive(x, n + 1)
            lv = self.lv[j]
            if first:
                lv[:, 0] = self.log_q[j] + lp[0]
            else:
                grow = lp[:n]
                grow += self.log_1mh
                lv[:, :n] += grow
                lv[0, n] = self.log_h + self.log_q[j] + lp[n]
                lv[1, n] = self.vbest + lv[0, n]
            self.start[j][n] = t
            i, iv = lv[:, :n + 1].argmax(axis=1).tolist()
            if lv[0, i] > top:
                top, mt, mi = lv[0, i], j, i
            if lv[1, iv] > vtop:
                vtop, vj, vi = lv[1, iv], j, iv
        # normalize the posterior (Eq. (1) of [1]_: divide by the evidence p(x_t | x_{1:t-1}))
        if k == 1:
            tot = float(_sum(np.exp(self.logp[0][:self.n[0] + 1] - top)))
        else:
            tot = sum(float(np.exp(self.logp[j][:self.n[j] + 1] - top).sum()) for j in range(k))
        ev = top + math.log(tot)
        self.log_evidence += ev
        self.vbest = float(vtop)            # M_t; the Viterbi values are shifted by it only
        self.bp_start.append(int(self.start[vj][vi]))   # when pruning (no drift in between)
        self.bp_model.append(vj)
        for j in range(k):
            mdl = self.models[j]
            n = self.n[j] + 1
            self.logp[j][:n] -= ev
            mdl.update(x, n)
            mdl.observe(x)                  # row n already holds the prior
            self.n[j] = n
        self.t = t + 1
        self.map_start = int(self.start[mt][mi])
        self.map_model = mt
        self.map_prob = math.exp(top - ev)
        if self.t % self.prune_every == 0 or sum(self.n) > self.hard_cap:
            self._prune(mt, mi, vj, vi)
        if (self.map_start <= self.last_detected + 2 * self.min_delay
                or t - self.map_start < self.min_delay):
            return None
        return self._detect()

    def _step_single(self, x: np.ndarray) -> Detection | None:
        """:meth:`step` for one model after the first sample (the same recursion, fewer calls)."""
        t = self.t
        n = self.n[0]
        if n + 2 > self.cap[0]:
            self._ensure(0, n + 2)
        mdl = self.models[0]
        lp = mdl.log_predictive(x, n + 1)
        lv = self.lv[0]
        grow = lp[:n]
        grow += self.log_1mh
        lv[:, :n] += grow
        new = self.log_h + self.log_q[0] + lp[n]
        lv[0, n] = new
        lv[1, n] = self.vbest + new
        start = self.start[0]
        start[n] = t
        n1 = n + 1
        i, iv = lv[:, :n1].argmax(axis=1).tolist()
        lj = lv[0]
        top = lj[i]
        ev = top + math.log(_sum(np.exp(lj[:n1] - top)))
        self.log_evidence += ev
        self.vbest = float(lv[1, iv])
        self.bp_start.append(int(start[iv]))
        self.bp_model.append(0)
        lj[:n1] -= ev
        mdl.update(x, n1)
        mdl.observe(x)
        self.n[0] = n1
        self.t = t1 = t + 1
        ms = self.map_start = int(start[i])
        self.map_prob = math.exp(top - ev)
        if t1 % self.prune_every == 0 or n1 > self.hard_cap:
            self._prune(0, i, 0, iv)
        if ms <= self.last_detected + 2 * self.min_delay or t - ms < self.min_delay:
            return None
        return self._detect()

    def _prune(self, mt: int, mi: int, vj: int, vi: int) -> None:
        t1 = self.t
        for j in range(len(self.models)):          # re-reference the Viterbi values to M_t
            self.vit[j][:self.n[j]] -= self.vbest
        self.vbest = 0.0
        drops = []
        total = 0
        for j in range(len(self.models)):
            n = self.n[j]
            lj = self.logp[j][:n]
            keep = None
            if self.log_thr > -math.inf:
                low = lj < self.log_thr
                if low.any():
                    keep = ~low
                    keep |= self.start[j][:n] > t1 - 1 - self.grace
            if self.max_run_length is not None and t1 - self.start[j][0] > self.max_run_length:
                rl_ok = (t1 - self.start[j][:n]) <= self.max_run_length
                keep = rl_ok if keep is None else keep & rl_ok
            if keep is not None:
                if j == mt:
                    keep[mi] = True
                if j == vj:
                    keep[vi] = True
            drops.append(keep)
            total += n if keep is None else int(keep.sum())
        if self.max_hypotheses is not None and total > self.max_hypotheses:
            parts = []
            for j, keep in enumerate(drops):
                lj = self.logp[j][:self.n[j]]
                parts.append(lj if keep is None else np.where(keep, lj, -np.inf))
            allp = np.concatenate(parts)
            offs = np.cumsum([0] + self.n)
            chosen = np.zeros(len(allp), dtype=bool)
            chosen[np.argpartition(allp, len(allp) - self.max_hypotheses)
                   [len(allp) - self.max_hypotheses:]] = True
            chosen &= allp > -np.inf
            chosen[offs[mt] + mi] = True
            chosen[offs[vj] + vi] = True
            drops = [chosen[offs[j]:offs[j + 1]] for j in range(len(self.models))]
        for j, keep in enumerate(drops):
            if keep is None or keep.all():
                continue
            idx = np.flatnonzero(keep)
            m = len(idx)
            self.lv[j][:, :m] = self.lv[j][:, idx]
            self.start[j][:m] = self.start[j][idx]
            self.lv[j][:, m:self.n[j] + 1] = -np.inf
            self.models[j].compress(idx, self.n[j])
            self.n[j] = m

    def _detect(self) -> Detection | None:
        s = self.map_start
        self.last_detected = s
        prob = 0.0
        for j in range(len(self.models)):
            n = self.n[j]
            sel = self.start[j][:n] >= s
            if sel.any():
                prob += float(np.exp(self.logp[j][:n][sel]).sum())
        return Detection(index=s, detected_at=self.t - 1, delay=self.t - 1 - s,
                         probability=min(prob, 1.0), model=self.names[self.map_model],
                         run_length=self.t - s)

    @property
    def n_hypotheses(self) -> int:
        """Live run-length hypotheses, all models together."""
        return int(sum(self.n))

    def map_segments(self) -> list[tuple[int, int, str]]:
        """The MAP segmentation so far: ``(start, end_exclusive, model)`` in accepted indices."""
        segs = []
        k = self.t - 1
        while k >= 0:
            s = self.bp_start[k]
            segs.append((s, k + 1, self.names[self.bp_model[k]]))
            k = s - 1
        return segs[::-1]

    def run_length_posterior(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(run_lengths, probabilities, model_index)`` of the live hypotheses."""
        rl, pr, mi = [], [], []
        for j in range(len(self.models)):
            n = self.n[j]
            rl.append(self.t - self.start[j][:n])
            pr.append(np.exp(self.logp[j][:n]))
            mi.append(np.full(n, j))
        return np.concatenate(rl), np.concatenate(pr), np.concatenate(mi)
