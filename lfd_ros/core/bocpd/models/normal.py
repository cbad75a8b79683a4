r"""Gaussian observation models with Normal-Gamma priors on each dimension.

For one dimension with prior :math:`\mu \mid \tau \sim N(\mu_0, (\kappa_0\tau)^{-1})`,
:math:`\tau \sim \mathrm{Ga}(\alpha_0, \beta_0)`, after a run of :math:`n` samples
(Eqs. (85)-(89) of [1]_)

.. math::

    \kappa_n = \kappa_0 + n,\quad \alpha_n = \alpha_0 + n/2,\quad
    \mu_{n} = \frac{\kappa_{n-1}\mu_{n-1} + x_n}{\kappa_n},\quad
    \beta_{n} = \beta_{n-1} + \frac{\kappa_{n-1} (x_n - \mu_{n-1})^2}{2\kappa_n},

and the predictive density is a Student-t (Eq. (100) of [1]_)

.. math::

    \pi(x \mid \cdot) = t_{2\alpha_n}\Big(x \,\Big|\, \mu_n,
        \frac{\beta_n (\kappa_n + 1)}{\alpha_n \kappa_n}\Big).

:class:`IndependentNormalGamma` multiplies that over independent dimensions;
:class:`NormalGamma` is its univariate case. The counts :math:`n` of the rows index tables of
every term that depends on :math:`n` only, so a step costs a handful of ``(rows, d)`` array
operations.

References
----------
.. [1] K. P. Murphy, "Conjugate Bayesian analysis of the Gaussian distribution", 2007.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError
from lfd_ros.core.bocpd.models.base import ObservationModel

_sum = np.add.reduce


def _positive(name: str, value: float) -> float:
    if not (value > 0 and math.isfinite(value)):
        msg = f'{name} must be a positive finite number, got {value}'
        raise HyperparameterError(msg)
    return float(value)


class IndependentNormalGamma(ObservationModel):
    r"""Independent dimensions, each Gaussian with unknown mean and precision (Normal-Gamma).

    Args:
        mean0: prior mean :math:`\mu_0` (scalar or one per feature).
        kappa0: prior pseudo-count of the mean :math:`\kappa_0`.
        alpha0: prior shape :math:`\alpha_0` of the precision.
        beta0: prior rate :math:`\beta_0` (scalar or one per feature); the prior expects a
            variance of about :math:`\beta_0/\alpha_0` within a segment.
    """

    name = 'independent'

    def __init__(self, *, mean0: float | np.ndarray = 0.0, kappa0: float = 0.1,
                 alpha0: float = 1.0, beta0: float | np.ndarray = 0.1) -> None:
        super().__init__()
        self.mean0 = mean0
        self.kappa0 = _positive('kappa0', kappa0)
        self.alpha0 = _positive('alpha0', alpha0)
        self.beta0 = beta0
        self._table_len = 0

    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        mean0 = np.broadcast_to(np.asarray(self.mean0, dtype=float), (n_features,)).copy()
        beta0 = np.broadcast_to(np.asarray(self.beta0, dtype=float), (n_features,)).copy()
        if not (np.all(beta0 > 0) and np.all(np.isfinite(beta0)) and np.all(np.isfinite(mean0))):
            msg = f'{self.name}: beta0 must be positive and mean0 finite, got {beta0}, {mean0}'
            raise HyperparameterError(msg)
        self._build_tables(1024, n_features)
        return {'mu': mean0, 'beta': beta0, 'lbeta': np.asarray(np.log(beta0).sum()),
                'count': np.zeros((), dtype=np.intp)}

    def _build_tables(self, length: int, n_features: int) -> None:
        n = np.arange(length, dtype=float)
        kappa = self.kappa0 + n
        alpha = self.alpha0 + 0.5 * n
        fq = 2.0 * (kappa + 1.0) / kappa            # nu * sigma^2 = beta * fq
        tab = np.empty((length, 6))
        tab[:, 0] = n_features * (gammaln(alpha + 0.5) - gammaln(alpha)
                                  - 0.5 * math.log(math.pi) - 0.5 * np.log(fq))
        tab[:, 1] = alpha + 0.5
        tab[:, 2] = 1.0 / fq
        tab[:, 3] = 1.0 / (kappa + 1.0)             # mean gain
        tab[:, 4] = kappa / (2.0 * (kappa + 1.0))   # beta gain (= 1 / fq)
        tab[:, 5] = alpha                           # alpha + 1/2 - 1/2
        self._tab = tab
        self._table_len = length

    def empirical_prior(self, data: np.ndarray) -> None:
        """Prior mean = the samples' mean; :math:`\\beta_0 = \\alpha_0 \\cdot` their variance."""
        data = np.asarray(data, dtype=float)
        self.mean0 = data.mean(axis=0)
        var = data.var(axis=0) if len(data) > 1 else np.ones(data.shape[1])
        self.beta0 = self.alpha0 * np.maximum(var, 1e-6)

    def log_predictive(self, x: np.ndarray, n: int) -> np.ndarray:
        r"""Sum over dimensions of the Student-t log densities.

        Since :math:`1/(\nu\sigma^2) \cdot \beta = \kappa/(2(\kappa+1))` is also the gain of
        :math:`\beta`, :math:`\log(1 + \delta^2/(\nu\sigma^2)) = \log\beta' - \log\beta` with
        :math:`\beta'` the updated rate: one logarithm serves the density and the update.
        """
        r = self._rows
        cnt = r['count'][:n]
        if cnt[0] >= self._table_len - 1:
            self._build_tables(2 * self._table_len, self.n_features_)
        tab = self._tab[cnt]
        diff = x - r['mu'][:n]
        w = diff * diff
        w *= tab[:, 4:5]
        w += r['beta'][:n]                          # the updated beta
        lnew = _sum(np.log(w), axis=1)
        lp: np.ndarray = tab[:, 0] + tab[:, 5] * r['lbeta'][:n] - tab[:, 1] * lnew
        self._cache = (tab, diff, w, lnew)
        return lp

    def update(self, x: np.ndarray, n: int) -> None:
        tab, diff, w, lnew = self._cache
        r = self._rows
        diff *= tab[:, 3:4]
        r['mu'][:n] += diff
        r['beta'][:n] = w
        r['lbeta'][:n] = lnew
        r['count'][:n] += 1


class NormalGamma(IndependentNormalGamma):
    """Univariate Gaussian with a Normal-Gamma prior (one feature only)."""

    name = 'normal'

    def _check_features(self, n_features: int) -> None:
        if n_features != 1:
            msg = (f'model {self.name!r} is univariate, the signal has {n_features} features '
                   "(use 'independent' or 'niw')")
            raise InputShapeError(msg)
