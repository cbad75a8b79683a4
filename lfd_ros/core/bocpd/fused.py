r"""The run-length recursion of :mod:`.recursion` for a universe of two-regressor NIG models,
every hypothesis of every model in one set of arrays.

The universe of :func:`~lfd_ros.core.bocpd.series.segment_series` (constant mean, AR(1) and
linear trend) is one model family: per feature :math:`j`, the Bayesian regression
:math:`y_j = \beta_{j,0} + \beta_{j,1} u_j + \varepsilon_j` on the regressors
:math:`z_j = (1, u_j)`, with :math:`u_j = 0` for the constant mean
(:class:`~lfd_ros.core.bocpd.models.BayesianVAR`, ``lags=0``; the slope stays at its prior and
is never used), :math:`u_j = y_{t-1,j}` for AR(1) (``lags=1``, ``cross_lags=False``) and
:math:`u_j = c / s` for the trend (:class:`~lfd_ros.core.bocpd.models.LinearTrend`, :math:`c`
samples since the run started). Rather than one set of arrays per model and a few dozen numpy
calls per model per sample, all the hypotheses (a row each: run start, model) live in one set of
``(d, rows)`` arrays, feature-major so that every reduction over the features runs along
contiguous rows, and a sample costs about forty numpy calls whatever the size of the universe.

With :math:`V = \begin{pmatrix} v_{00} & v_{01} \\ v_{01} & v_{11}\end{pmatrix}` and
:math:`m = (m_0, m_1)` per row and feature, :math:`Vz = (v_{00} + v_{01} u, v_{01} + v_{11} u)`,
:math:`s = z^\top V z`, the residual :math:`e = y - m^\top z`, :math:`B = 2b` and
:math:`a = a_0 + c/2`, the log predictive of the regression models (Student-t with :math:`2a`
degrees of freedom, :func:`~lfd_ros.core.bocpd.models.regression.student_t_logpdf`) is

.. math::

    \log\pi = d\,(\log\Gamma(a + \tfrac12) - \log\Gamma(a) - \tfrac12\log\pi)
        - \tfrac12 \Big(\Lambda + \log \prod_j (1 + s_j)\Big)
        - (a + \tfrac12) \log \prod_j \rho_j,
    \qquad \rho_j = 1 + \frac{e_j^2}{B_j (1 + s_j)},\quad \Lambda = \sum_j \log B_j,

(two logarithms per row instead of two per row and feature; the terms in :math:`a` come from
tables indexed by the row's count, one per model), and the recursive least-squares update
(Eqs. (3.7)-(3.10) of Zellner 1971) is :math:`g = Vz/(1 + s)`, :math:`m \leftarrow m + g e`,
:math:`V \leftarrow V - g (Vz)^\top`, :math:`B \leftarrow B \rho_j` (that is,
:math:`b \leftarrow b + e^2 / (2(1+s))`), :math:`\Lambda \leftarrow \Lambda + \log\prod_j\rho_j`.
If a product overflows (features far from the prior scale), the sums of logarithms are used.

The recursion (joint, normalization, Viterbi MAP path, pruning, online detections) is that of
:class:`~lfd_ros.core.bocpd.recursion.RunLengthRecursion`; only the storage differs: rows are
ordered by start, then model; after each pruning the arrays are rebuilt contiguous with room
for the births of the next ``prune_every + 1`` samples, that room holding the priors of the
models in turn (model ``c % k`` at column ``n + c``). Every step processes the whole arrays
(a contiguous numpy call costs a fraction of a strided one); a column is *born* when its run
starts, and the update leaves the unborn ones at their prior (their gain is zero).
The results equal the per-model recursion's up to rounding (and the order in
which exact ties are broken).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.special import gammaln

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.hazards import ConstantHazard
from lfd_ros.core.bocpd.models.base import ObservationModel
from lfd_ros.core.bocpd.models.regression import BayesianVAR
from lfd_ros.core.bocpd.models.trend import LinearTrend
from lfd_ros.core.bocpd.recursion import Detection, check_pruning

_sum = np.add.reduce
_prod = np.multiply.reduce


def fusable(models: Sequence[ObservationModel]) -> bool:
    """True when every model is a constant mean, an AR(1) per output or a linear trend."""
    for m in models:
        if type(m) is BayesianVAR:
            if not m.intercept or m.cross_lags or m.lags > 1:
                return False
        elif type(m) is not LinearTrend:
            return False
    return bool(models)


def _check_arguments(models: Sequence[ObservationModel], threshold: float | None,
                     max_run_length: int | None, max_hypotheses: int | None) -> None:
    """Refuse what the fused recursion cannot run (HyperparameterError)."""
    if not fusable(models):
        msg = ('the fused recursion takes constant-mean, AR(1) and linear-trend models '
               f'only, got {[type(m).__name__ for m in models]}')
        raise HyperparameterError(msg)
    check_pruning(threshold, max_run_length, max_hypotheses)


class FusedRegressionRecursion:
    """:class:`~lfd_ros.core.bocpd.recursion.RunLengthRecursion` for a :func:`fusable`
    universe, all hypotheses in one set of arrays (see the module docstring).

    Raises:
        HyperparameterError: a model other than constant-mean, AR(1) or linear-trend; a pruning
            threshold outside [0, 1); ``max_hypotheses`` or ``min_delay`` below 1.
    """

    # the hypotheses' arrays, one column per hypothesis (set by _rebuild)
    w: np.ndarray
    b: np.ndarray
    vl: np.ndarray
    tidx: np.ndarray
    born: np.ndarray
    start: np.ndarray
    lv: np.ndarray

    def __init__(self, models: Sequence[ObservationModel], model_names: Sequence[str],
                 log_prior: np.ndarray, hazard: ConstantHazard, *, n_features: int,
                 threshold: float | None, max_run_length: int | None,
                 max_hypotheses: int | None, min_delay: int, grace: int = 20,
                 prune_every: int = 8) -> None:
        _check_arguments(models, threshold, max_run_length, max_hypotheses)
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
        self.d = d = int(n_features)
        self.k = k = len(self.models)
        self.hard_cap = (max_hypotheses + prune_every) if max_hypotheses else 1 << 62
        self._model_priors(d, k)
        # new hypotheses: log H + log q(m) (first sample: log q(m)), minus the log(1 - H)
        # that the predictive tables carry for the growth of the older ones
        self._c_new = self.log_h + self.log_q - self.log_1mh
        self._c_first = self.log_q - self.log_1mh
        # the prior of each model as one column of every state array
        self._pw = np.zeros((2, 3, d, k))
        self._pw[0, 0] = self._v00.T
        self._pw[1, 1] = self._v11.T
        self._pl = np.log(self._b2).sum(axis=1)
        self._logs = _prod if d <= 8 else None      # products over <= 8 features (overflow
        #                                             checked), else sums of logarithms
        self.tlen = 0
        self._tables(1024)
        self.xp = np.zeros((d, 2))          # regressor factors: (last sample, 1)
        self.xp[:, 1] = 1.0
        self.nl = 0                         # live hypotheses (columns 0..nl-1)
        self.cap = 0
        self._rebuild(np.zeros(0, dtype=np.intp))
        self.t = 0
        self.bp_start: list[int] = []
        self.bp_model: list[int] = []
        self.log_evidence = 0.0
        self.last_detected = 0
        self.vbest = 0.0
        self.map_start = 0
        self.map_model = 0
        self.map_prob = 1.0

    def _model_priors(self, d: int, k: int) -> None:
        """Per model: prior V diagonal, B = 2 b0, a0, slope increment per sample, AR flag."""
        self._v00 = np.empty((k, d))
        self._v11 = np.empty((k, d))
        self._b2 = np.empty((k, d))
        self._a0 = np.empty(k)
        self._inc = np.zeros(k)
        self._ar = np.zeros(k)
        for j, m in enumerate(self.models):
            m.initialize(d, 2)                  # validates the hyperparameters
            pr = m.prior()
            v_prior = pr['v']                   # (d, k_j, k_j)
            self._v00[j] = v_prior[:, 0, 0]
            self._v11[j] = v_prior[:, 1, 1] if v_prior.shape[-1] > 1 else 1.0
            self._b2[j] = 2.0 * pr['b']
            self._a0[j] = float(pr['a'])
            if isinstance(m, LinearTrend):
                self._inc[j] = 1.0 / m.time_scale
            elif isinstance(m, BayesianVAR) and m.lags == 1:  # fusable: VAR or trend
                self._ar[j] = 1.0

    # --- storage ----------------------------------------------------------------------------
    def _tables(self, length: int) -> None:
        """Per model and count c (column ``j * length + c``): the coefficients of the log
        predictive on (Lambda, log prod(1 + s), log prod(B (1 + s) + e^2), 1), that is
        (a, a, -(a + 1/2), Student-t constant + log(1 - H)), then the AR flag and c / s."""
        c = np.arange(length, dtype=float)
        a = self._a0[:, None] + 0.5 * c[None, :]                 # (k, length)
        tab = np.empty((6, self.k, length))
        tab[0] = a
        tab[1] = a
        tab[2] = -(a + 0.5)
        tab[3] = (self.d * (gammaln(a + 0.5) - gammaln(a) - 0.5 * math.log(math.pi))
                  + self.log_1mh)
        tab[4] = self._ar[:, None]
        tab[5] = self._inc[:, None] * c[None, :]
        self.tab = tab.reshape(6, -1)
        old = self.tlen
        self.tlen = length
        if old and self.cap:                                    # re-index the rows' counts
            self.tidx += (self.tidx // old) * (length - old)

    def _rebuild(self, idx: np.ndarray) -> None:
        """New contiguous arrays: columns ``idx`` of the live ones, then room for the births of
        the next ``prune_every + 1`` samples holding the priors of the models in turn."""
        m = len(idx)
        k = self.k
        cap = m + (self.prune_every + 2) * k
        cols = np.arange(cap - m) % k
        w = np.empty((2, 3, self.d, cap))
        b = np.empty((self.d, cap))
        vl = np.ones((4, cap))
        tidx = np.empty(cap, dtype=np.intp)
        born = np.zeros(cap)
        start = np.zeros(cap, dtype=np.intp)
        lv = np.full((2, cap), -np.inf)
        w[..., m:] = self._pw[..., cols]
        b[:, m:] = self._b2.T[:, cols]
        vl[0, m:] = self._pl[cols]
        tidx[m:] = cols * self.tlen
        if m:
            w[..., :m] = self.w[..., idx]
            b[:, :m] = self.b[:, idx]
            vl[0, :m] = self.vl[0, idx]
            tidx[:m] = self.tidx[idx]
            born[:m] = 1.0
            start[:m] = self.start[idx]
            lv[:, :m] = self.lv[:, idx]
        self.w, self.b, self.vl, self.tidx, self.born = w, b, vl, tidx, born
        self.start, self.lv = start, lv
        self.logp, self.vit = lv[0], lv[1]
        self.cap = cap
        self.nl = m

    @property
    def mid(self) -> np.ndarray:
        """Model index of every column."""
        return self.tidx // self.tlen

    # --- one sample -------------------------------------------------------------------------
    def _log_predictive(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """Log predictive (plus log(1 - H)) of every column, and what the update reuses.

        Every array is processed whole (contiguous); the columns not yet born hold a prior,
        their predictive is not used and :meth:`_update` leaves them unchanged."""
        g = self.tab.take(self.tidx, axis=1)                     # (6, cap) per-column terms
        u = self.xp @ g[4:6]                                     # (d, cap) slope regressor
        w = self.w
        tmp = w[1] * u                                           # (3, d, cap)
        tmp += w[0]                                              # V z (2 rows), prediction
        tmp[2] -= x[:, None]                                     # -e
        buf = np.empty((2, self.d, self.cap))
        one_s = buf[0]
        np.multiply(tmp[1], u, out=one_s)
        one_s += tmp[0]
        one_s += 1.0                                             # 1 + s
        q = buf[1]
        np.multiply(self.b, one_s, out=q)                        # B (1 + s)
        e2 = np.square(tmp[2])
        q += e2                                                  # B (1 + s) + e^2
        vl = self.vl
        logs = vl[1:3]
        if self._logs is not None:
            with np.errstate(over='ignore'):
                _prod(buf, axis=1, out=logs)
            if logs.max() == math.inf:                           # overflow: sums of logs
                _sum(np.log(buf), axis=1, out=logs)
            else:
                np.log(logs, out=logs)
        else:
            _sum(np.log(buf), axis=1, out=logs)
        lp = g[:4]
        lp *= vl
        return _sum(lp, axis=0), tmp, one_s, e2

    def _update(self, n1: int, tmp: np.ndarray, one_s: np.ndarray, e2: np.ndarray) -> None:
        """The born columns absorb the sample (recursive least squares)."""
        r = np.divide(self.born, one_s)                          # 1 / (1 + s), 0 if unborn
        g = tmp[:2] * r                                          # gain (2, d, cap)
        self.w -= g[:, None] * tmp[None]
        e2 *= r
        self.b += e2                                             # B + e^2 / (1 + s)
        vl = self.vl
        np.subtract(vl[2, :n1], vl[1, :n1], out=vl[0, :n1])      # Lambda = log prod B
        self.tidx[:n1] += 1

    def step(self, x: np.ndarray) -> Detection | None:
        """Absorb one finite sample; return the online detection it triggers, if any."""
        t = self.t
        n = self.nl
        n1 = n + self.k
        if n1 > self.cap:
            self._rebuild(np.arange(n))
        if t and t - int(self.start[0]) >= self.tlen - 1:
            self._tables(2 * self.tlen)
        self.born[n:n1] = 1.0
        self.start[n:n1] = t
        lv = self.lv
        if t:
            lv[0, n:n1] = self._c_new
            lv[1, n:n1] = self._c_new + self.vbest
        else:
            lv[:, :n1] = self._c_first
        lp, tmp, one_s, e2 = self._log_predictive(x)
        lv2 = lv[:, :n1]
        lv2 += lp[:n1]
        i, iv = lv2.argmax(axis=1).tolist()
        lj = lv[0, :n1]
        top = lj[i]
        ev = top + math.log(_sum(np.exp(lj - top)))
        self.log_evidence += ev
        self.vbest = float(lv[1, iv])
        tidx = self.tidx
        tl = self.tlen
        self.bp_start.append(int(self.start[iv]))
        self.bp_model.append(int(tidx[iv]) // tl)
        self.map_model = int(tidx[i]) // tl
        lj -= ev
        self._update(n1, tmp, one_s, e2)
        self.xp[:, 0] = x
        self.nl = n1
        self.t = t1 = t + 1
        self.map_start = ms = int(self.start[i])
        self.map_prob = math.exp(top - ev)
        if t1 % self.prune_every == 0 or n1 > self.hard_cap:
            self._prune(i, iv)
        if ms <= self.last_detected + 2 * self.min_delay or t - ms < self.min_delay:
            return None
        return self._detect()

    def _prune(self, mi: int, vi: int) -> None:
        """Drop hypotheses as :meth:`RunLengthRecursion._prune` does (threshold unless younger
        than ``grace``, run length, the ``max_hypotheses`` most probable; MAP and Viterbi
        kept), then rebuild the arrays with room for the next births."""
        t1 = self.t
        n = self.nl
        self.vit[:n] -= self.vbest                  # re-reference the Viterbi values to M_t
        self.vbest = 0.0
        lj = self.logp[:n]
        start = self.start[:n]
        keep = None
        if self.log_thr > -math.inf:
            low = lj < self.log_thr
            if low.any():
                keep = ~low
                keep |= start > t1 - 1 - self.grace
        if self.max_run_length is not None and t1 - start[0] > self.max_run_length:
            rl_ok = (t1 - start) <= self.max_run_length
            keep = rl_ok if keep is None else keep & rl_ok
        if keep is not None:
            keep[mi] = True
            keep[vi] = True
        total = n if keep is None else int(keep.sum())
        if self.max_hypotheses is not None and total > self.max_hypotheses:
            allp = lj if keep is None else np.where(keep, lj, -np.inf)
            chosen = np.zeros(n, dtype=bool)
            chosen[np.argpartition(allp, n - self.max_hypotheses)
                   [n - self.max_hypotheses:]] = True
            chosen &= allp > -np.inf
            chosen[mi] = True
            chosen[vi] = True
            keep = chosen
        self._rebuild(np.arange(n) if keep is None else np.flatnonzero(keep))

    def _detect(self) -> Detection | None:
        s = self.map_start
        self.last_detected = s
        n = self.nl
        sel = self.start[:n] >= s
        prob = float(np.exp(self.logp[:n][sel]).sum())
        return Detection(index=s, detected_at=self.t - 1, delay=self.t - 1 - s,
                         probability=min(prob, 1.0), model=self.names[self.map_model],
                         run_length=self.t - s)

    # --- introspection ----------------------------------------------------------------------
    @property
    def n_hypotheses(self) -> int:
        """Live run-length hypotheses, all models together."""
        return self.nl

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
        n = self.nl
        return self.t - self.start[:n], np.exp(self.logp[:n]), self.mid[:n]


__all__ = ['FusedRegressionRecursion', 'fusable']
