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

``lags=0`` is a piecewise-constant mean with unknown variance.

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


class BayesianVAR(ObservationModel):
    r"""AR(p)/VAR(p) regression per output, NIG prior (BVAR-NIG of [1]_).

    Args:
        lags: the order :math:`p` (0: intercept only).
        prior_precision: :math:`\lambda_0`, the prior precision of the coefficients.
        a0: prior shape of each noise variance.
        b0: prior scale of each noise variance (scalar or one per feature); the prior expects
            a noise variance near :math:`b_0/a_0`.
        intercept: include the constant regressor.
    """

    name = 'bvar'

    def __init__(self, *, lags: int = 1, prior_precision: float = 1.0, a0: float = 1.0,
                 b0: float | np.ndarray = 0.1, intercept: bool = True) -> None:
        super().__init__()
        if lags < 0 or int(lags) != lags:
            msg = f'lags must be an integer >= 0, got {lags}'
            raise HyperparameterError(msg)
        self.lags = int(lags)
        self.prior_precision = _positive('prior_precision', prior_precision)
        self.a0 = _positive('a0', a0)
        self.b0 = b0
        self.intercept = bool(intercept)
        if not self.intercept and self.lags == 0:
            msg = 'a regression without intercept needs lags >= 1'
            raise HyperparameterError(msg)

    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        d = n_features
        k = int(self.intercept) + self.lags * d
        b0 = np.broadcast_to(np.asarray(self.b0, dtype=float), (d,)).copy()
        if not (np.all(b0 > 0) and np.all(np.isfinite(b0))):
            msg = f'{self.name}: b0 must be positive, got {b0}'
            raise HyperparameterError(msg)
        self._z = np.zeros(k)
        if self.intercept:
            self._z[0] = 1.0
        return {'v': np.eye(k) / self.prior_precision, 'm': np.zeros((k, d)),
                'a': np.asarray(self.a0), 'b': b0}

    @property
    def name_with_order(self) -> str:
        return f'ar({self.lags})' if self.lags else 'mean'

    def empirical_prior(self, data: np.ndarray) -> None:
        r""":math:`b_0 = a_0 \cdot` the variance of the samples' first differences (noise scale)."""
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
        vz = v @ z                                               # (n, k)
        s = vz @ z                                               # (n,)
        e = x - np.einsum('rkd,k->rd', r['m'][:n], z)            # (n, d)
        a = r['a'][:n]
        b = r['b'][:n]
        one_s = 1.0 + s
        q = 2.0 * b * one_s[:, None]
        lp = (self.n_features_ * (gammaln(a + 0.5) - gammaln(a) - 0.5 * math.log(math.pi))
              - 0.5 * np.log(q).sum(axis=1)
              - (a + 0.5) * np.log1p(e * e / q).sum(axis=1))
        self._cache = (vz, one_s, e)
        return lp

    def update(self, x: np.ndarray, n: int) -> None:
        vz, one_s, e = self._cache
        r = self._rows
        g = vz / one_s[:, None]
        r['m'][:n] += g[:, :, None] * e[:, None, :]
        r['v'][:n] -= g[:, :, None] * vz[:, None, :]
        r['a'][:n] += 0.5
        r['b'][:n] += e * e / (2.0 * one_s[:, None])

    def observe(self, x: np.ndarray) -> None:
        """Shift ``x`` into the lag part of the regressors."""
        if self.lags:
            d = self.n_features_
            off = int(self.intercept)
            z = self._z
            z[off + d:] = z[off:-d].copy()
            z[off:off + d] = x
