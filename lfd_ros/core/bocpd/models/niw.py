r"""Multivariate Gaussian with full covariance and a Normal-Inverse-Wishart prior.

Prior :math:`\Sigma \sim IW(\Psi_0, \nu_0)`,
:math:`\mu \mid \Sigma \sim N(\mu_0, \Sigma/\kappa_0)`.
After :math:`n` samples (Eqs. (250)-(254) of [1]_, written recursively)

.. math::

    \kappa_n = \kappa_{n-1} + 1,\quad \nu_n = \nu_{n-1} + 1,\quad
    \mu_n = \frac{\kappa_{n-1}\mu_{n-1} + x_n}{\kappa_n},\quad
    \Psi_n = \Psi_{n-1} + \frac{\kappa_{n-1}}{\kappa_n}\,\delta\delta^\top,\;
    \delta = x_n - \mu_{n-1},

and the predictive is a multivariate Student-t (Eq. (258) of [1]_)

.. math::

    \pi(x \mid \cdot) = t_{\nu_n - d + 1}\Big(x \,\Big|\, \mu_n,
        \frac{\Psi_n(\kappa_n + 1)}{\kappa_n(\nu_n - d + 1)}\Big).

Each row keeps :math:`\Psi_n^{-1}` and :math:`\log|\Psi_n|`, updated by the Sherman-Morrison
formula and the matrix determinant lemma; the quadratic form
:math:`\delta^\top \Psi^{-1} \delta` is shared by the predictive and the update, so a step costs
:math:`O(R d^2)`.

References
----------
.. [1] K. P. Murphy, "Conjugate Bayesian analysis of the Gaussian distribution", 2007.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.models.base import ObservationModel
from lfd_ros.core.bocpd.models.normal import _positive


class NormalInverseWishart(ObservationModel):
    r"""Full-covariance Gaussian (Normal-Inverse-Wishart prior).

    Args:
        mean0: prior mean :math:`\mu_0` (scalar or one per feature).
        kappa0: pseudo-count of the mean.
        nu0: degrees of freedom; ``None`` means :math:`d + 1` (the weakest proper choice).
        psi0: prior scale :math:`\Psi_0`: a scalar (times the identity), a vector (diagonal) or
            a ``(d, d)`` SPD matrix; the prior expects a covariance near
            :math:`\Psi_0/(\nu_0 - d - 1)`.
    """

    name = 'niw'

    def __init__(self, *, mean0: float | np.ndarray = 0.0, kappa0: float = 0.1,
                 nu0: float | None = None, psi0: float | np.ndarray = 0.1) -> None:
        super().__init__()
        self.mean0 = mean0
        self.kappa0 = _positive('kappa0', kappa0)
        self.nu0 = nu0
        self.psi0 = psi0

    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        d = n_features
        nu0 = float(d + 1) if self.nu0 is None else float(self.nu0)
        if not nu0 > d - 1:
            msg = f'{self.name}: nu0 must be > n_features - 1 = {d - 1}, got {nu0}'
            raise HyperparameterError(msg)
        psi = np.asarray(self.psi0, dtype=float)
        if psi.ndim == 0:
            psi = psi * np.eye(d)
        elif psi.ndim == 1:
            psi = np.diag(np.broadcast_to(psi, (d,)))
        if psi.shape != (d, d):
            msg = f'{self.name}: psi0 must be (d, d) = ({d}, {d}), got {psi.shape}'
            raise HyperparameterError(msg)
        try:
            chol = np.linalg.cholesky(psi)
        except np.linalg.LinAlgError:
            msg = f'{self.name}: psi0 is not symmetric positive definite'
            raise HyperparameterError(msg) from None
        mean0 = np.broadcast_to(np.asarray(self.mean0, dtype=float), (d,)).copy()
        return {'mu': mean0, 'kappa': np.asarray(self.kappa0), 'nu': np.asarray(nu0),
                'pinv': np.linalg.inv(psi), 'logdet': np.asarray(2 * np.log(np.diag(chol)).sum())}

    def empirical_prior(self, data: np.ndarray) -> None:
        """Prior mean = the samples' mean; :math:`\\Psi_0` = their diagonal covariance."""
        data = np.asarray(data, dtype=float)
        d = data.shape[1]
        nu0 = float(d + 1) if self.nu0 is None else float(self.nu0)
        var = data.var(axis=0) if len(data) > 1 else np.ones(d)
        self.mean0 = data.mean(axis=0)
        self.psi0 = np.maximum(var, 1e-6) * max(nu0 - d - 1, 1.0)

    def log_predictive(self, x: np.ndarray, n: int) -> np.ndarray:
        r = self._rows
        d = self.n_features_
        kappa, nu = r['kappa'][:n], r['nu'][:n]
        diff = x - r['mu'][:n]
        pd = np.einsum('rij,rj->ri', r['pinv'][:n], diff)
        quad = np.einsum('ri,ri->r', pd, diff)               # delta' Psi^-1 delta
        dof = nu - d + 1.0
        ck = kappa / (kappa + 1.0)
        lp: np.ndarray = (gammaln(0.5 * (dof + d)) - gammaln(0.5 * dof) - 0.5 * d * np.log(math.pi)
                          + 0.5 * d * np.log(ck) - 0.5 * r['logdet'][:n]
                          - 0.5 * (dof + d) * np.log1p(ck * quad))
        self._cache = (diff, pd, quad, kappa.copy())
        return lp

    def update(self, x: np.ndarray, n: int) -> None:
        diff, pd, quad, kappa = self._cache
        r = self._rows
        c = kappa / (kappa + 1.0)                            # Psi += c delta delta'
        denom = 1.0 + c * quad
        r['pinv'][:n] -= (c / denom)[:, None, None] * pd[:, :, None] * pd[:, None, :]
        r['logdet'][:n] += np.log(denom)
        r['mu'][:n] += diff / (kappa + 1.0)[:, None]
        r['kappa'][:n] += 1.0
        r['nu'][:n] += 1.0
