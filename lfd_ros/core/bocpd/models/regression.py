r"""Bayesian linear regression / vector autoregression with a Normal-Inverse-Gamma prior.

The BVAR-NIG family of BOCPDMS (Sec. 3 of [1]_): each output :math:`j` of
:math:`y_t \in \mathbb{R}^d` is :math:`y_{t,j} = \beta_j^\top z_t + \varepsilon_{t,j}`,
:math:`\varepsilon_{t,j} \sim N(0, \sigma_j^2)`, with regressors
:math:`z_t = (1, y_{t-1}, \dots, y_{t-p})` (intercept and ``lags`` lags of every output, the
last ``p`` accepted samples of the stream) shared by all outputs, and the conjugate prior
:math:`\beta_j \mid \sigma_j^2 \sim N(0, \sigma_j^2 V_0)`,
:math:`\sigma_j^2 \sim IG(a_0, b_{0})`, :math:`V_0 = I/\lambda_0`. With
:math:`s = z^\top V z` and the prediction error :math:`e_j = y_j - m_j^\top z`, the predictive is
the Student-t

.. math::

    \pi(y_j \mid \cdot) = t_{2a}\Big(y_j \,\Big|\, m_j^\top z, \frac{b_j}{a}(1 + s)\Big),

and the posterior update is recursive least squares (Eqs. (3.7)-(3.10) of [2]_):

.. math::

    g = \frac{V z}{1 + s},\quad m_j \leftarrow m_j + g\,e_j,\quad
    V \leftarrow V - g (V z)^\top,\quad a \leftarrow a + \tfrac12,\quad
    b_j \leftarrow b_j + \frac{e_j^2}{2(1 + s)}.

``lags=0`` is a piecewise-constant mean with unknown variance. With ``cross_lags=False`` (the
default) each output regresses on its own lags only,
:math:`z_{t,j} = (1, y_{t-1,j}, \dots, y_{t-p,j})`, with its own :math:`V_j` (independent AR(p)
processes: :math:`d(1+p)` coefficients per segment instead of :math:`d(1+pd)`, so a new segment
is learned from few samples); ``cross_lags=True`` is the full VAR(p).

References
----------
.. [1] J. Knoblauch and T. Damoulas, "Spatio-temporal Bayesian on-line changepoint detection
   with model selection", ICML 2018.
.. [2] A. Zellner, "An Introduction to Bayesian Inference in Econometrics", Wiley, 1971.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.models.base import ObservationModel
from lfd_ros.core.bocpd.models.normal import _positive

_sum = np.add.reduce


def student_t_logpdf(a: np.ndarray, b: np.ndarray, one_s: np.ndarray, e: np.ndarray,
                     n_features: int) -> np.ndarray:
    r"""Log predictive density of the normal-inverse-gamma regression, summed over features.

    Per feature, a Student-t with :math:`2a` degrees of freedom, scale
    :math:`b (1 + s) / a` and residual :math:`e`:

    .. math::

        \log p = \log\Gamma(a + \tfrac12) - \log\Gamma(a) - \tfrac12 \log(2\pi b (1 + s))
                 - (a + \tfrac12) \log\left(1 + \frac{e^2}{2 b (1 + s)}\right)

    ``a`` (n,), ``b``, ``one_s`` (= 1 + s) and ``e`` (n, d); returns (n,).
    """
    q = 2.0 * b * one_s
    lp: np.ndarray = (n_features * (gammaln(a + 0.5) - gammaln(a) - 0.5 * math.log(math.pi))
                      - 0.5 * _sum(np.log(q), axis=1)
                      - (a + 0.5) * _sum(np.log1p(e * e / q), axis=1))
    return lp


class BayesianVAR(ObservationModel):
    r"""AR(p)/VAR(p) regression per output, NIG prior (BVAR-NIG of [1]_).

    Args:
        lags: the order :math:`p` (0: intercept only).
        prior_precision: :math:`\lambda_0`, the prior precision of the coefficients.
        a0: prior shape of each noise variance.
        b0: prior scale of each noise variance (scalar or one per feature); the prior expects
            a noise variance near :math:`b_0/a_0`.
        intercept: include the constant regressor.
        cross_lags: regress every output on the lags of all outputs (VAR) instead of its own.

    Raises:
        HyperparameterError: ``lags`` is not an integer >= 0, or 0 without an intercept.
    """

    name = 'bvar'

    def __init__(self, *, lags: int = 1, prior_precision: float = 1.0, a0: float = 1.0,
                 b0: float | np.ndarray = 0.1, intercept: bool = True,
                 cross_lags: bool = False) -> None:
        super().__init__()
        if lags < 0 or int(lags) != lags:
            msg = f'lags must be an integer >= 0, got {lags}'
            raise HyperparameterError(msg)
        self.lags = int(lags)
        self.prior_precision = _positive('prior_precision', prior_precision)
        self.a0 = _positive('a0', a0)
        self.b0 = b0
        self.intercept = bool(intercept)
        self.cross_lags = bool(cross_lags)
        if not self.intercept and self.lags == 0:
            msg = 'a regression without intercept needs lags >= 1'
            raise HyperparameterError(msg)

    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        d = n_features
        off = int(self.intercept)
        b0 = np.broadcast_to(np.asarray(self.b0, dtype=float), (d,)).copy()
        if not (np.all(b0 > 0) and np.all(np.isfinite(b0))):
            msg = f'{self.name}: b0 must be positive, got {b0}'
            raise HyperparameterError(msg)
        if self.cross_lags:
            k = off + self.lags * d
            self._z = np.zeros(k)
            v0 = np.eye(k) / self.prior_precision
            m0 = np.zeros((k, d))
        else:
            k = off + self.lags
            self._z = np.zeros((d, k))                  # row j: regressors of output j
            v0 = np.broadcast_to(np.eye(k) / self.prior_precision, (d, k, k)).copy()
            m0 = np.zeros((d, k))
        if self.intercept:
            self._z[..., 0] = 1.0
        return {'v': v0, 'm': m0, 'a': np.asarray(self.a0), 'b': b0}

    @property
    def name_with_order(self) -> str:
        return f'ar({self.lags})' if self.lags else 'mean'

    def empirical_prior(self, data: np.ndarray) -> None:
        r""":math:`b_0 = a_0 \cdot` the variance of the samples' first differences (noise)."""
        data = np.asarray(data, dtype=float)
        if len(data) > 2:
            var = np.diff(data, axis=0).var(axis=0) / 2.0 if self.lags else data.var(axis=0)
        else:
            var = np.ones(data.shape[1])
        self.b0 = self.a0 * np.maximum(var, 1e-6)

    def log_predictive(self, x: np.ndarray, n: int) -> np.ndarray:
        r = self._rows
        z = self._z
        v = r['v'][:n]
        if self.cross_lags:
            vz = v @ z                                           # (n, k)
            s = vz @ z                                           # (n,)
            e = x - np.einsum('rkd,k->rd', r['m'][:n], z)        # (n, d)
            one_s = (1.0 + s)[:, None]
        else:
            vz = np.einsum('rdij,dj->rdi', v, z)                 # (n, d, k)
            s = np.einsum('rdi,di->rd', vz, z)                   # (n, d)
            e = x - np.einsum('rdi,di->rd', r['m'][:n], z)       # (n, d)
            one_s = 1.0 + s
        lp = student_t_logpdf(r['a'][:n], r['b'][:n], one_s, e, self.n_features_)
        self._cache = (vz, one_s, e)
        return lp

    def update(self, x: np.ndarray, n: int) -> None:
        vz, one_s, e = self._cache
        r = self._rows
        if self.cross_lags:
            g = vz / one_s
            r['m'][:n] += g[:, :, None] * e[:, None, :]
            r['v'][:n] -= g[:, :, None] * vz[:, None, :]
        else:
            g = vz / one_s[:, :, None]                           # (n, d, k)
            r['m'][:n] += g * e[:, :, None]
            r['v'][:n] -= g[:, :, :, None] * vz[:, :, None, :]
        r['a'][:n] += 0.5
        r['b'][:n] += e * e / (2.0 * one_s)

    def observe(self, x: np.ndarray) -> None:
        """Shift ``x`` into the lag part of the regressors."""
        if not self.lags:
            return
        off = int(self.intercept)
        z = self._z
        if self.cross_lags:
            d = self.n_features_
            z[off + d:] = z[off:-d].copy()
            z[off:off + d] = x
        else:
            z[:, off + 1:] = z[:, off:-1].copy()
            z[:, off] = x
