r"""Piecewise linear trend: Bayesian linear regression on the time since the segment started.

Each feature :math:`j` of a segment that started :math:`c` samples ago is
:math:`y_{t,j} = \beta_{j,0} + \beta_{j,1}\, c / s + \varepsilon_{t,j}`,
:math:`\varepsilon_{t,j} \sim N(0, \sigma_j^2)`, with the conjugate Normal-Inverse-Gamma prior
:math:`\beta_j \mid \sigma_j^2 \sim N(0, \sigma_j^2 V_0)`, :math:`V_0 = \mathrm{diag}(1/\lambda_0,
1/\lambda_1)`, :math:`\sigma_j^2 \sim IG(a_0, b_0)`; ``time_scale`` :math:`s` makes the slope a
change per :math:`s` samples. The regressor :math:`z = (1, c/s)` differs from one run-length
hypothesis to the next (each has its own :math:`c`); otherwise the predictive and the update are
those of :class:`~lfd_ros.core.bocpd.models.regression.BayesianVAR` (Student-t with
:math:`2a` degrees of freedom, recursive least squares, Eqs. (3.7)-(3.10) of Zellner 1971).

A changepoint of this model is a change of level or of slope: an economic series that grows
steadily is one segment, and a series whose growth stops is two.
"""

from __future__ import annotations

import numpy as np

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.models.base import ObservationModel
from lfd_ros.core.bocpd.models.normal import _positive
from lfd_ros.core.bocpd.models.regression import student_t_logpdf


class LinearTrend(ObservationModel):
    r"""Level and slope per feature and segment, NIG prior (see the module docstring).

    Args:
        time_scale: :math:`s`, samples per unit of the slope regressor.
        level_precision: :math:`\lambda_0`, prior precision of the level.
        slope_precision: :math:`\lambda_1`, prior precision of the slope.
        a0: prior shape of each noise variance.
        b0: prior scale of each noise variance (scalar or one per feature).
    """

    name = 'trend'

    def __init__(self, *, time_scale: float = 100.0, level_precision: float = 1.0,
                 slope_precision: float = 1.0, a0: float = 1.0,
                 b0: float | np.ndarray = 0.1) -> None:
        super().__init__()
        self.time_scale = _positive('time_scale', time_scale)
        self.level_precision = _positive('level_precision', level_precision)
        self.slope_precision = _positive('slope_precision', slope_precision)
        self.a0 = _positive('a0', a0)
        self.b0 = b0

    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        d = n_features
        b0 = np.broadcast_to(np.asarray(self.b0, dtype=float), (d,)).copy()
        if not (np.all(b0 > 0) and np.all(np.isfinite(b0))):
            msg = f'{self.name}: b0 must be positive, got {b0}'
            raise HyperparameterError(msg)
        v0 = np.diag([1.0 / self.level_precision, 1.0 / self.slope_precision])
        return {'v': np.broadcast_to(v0, (d, 2, 2)).copy(), 'm': np.zeros((d, 2)),
                'a': np.asarray(self.a0), 'b': b0, 'count': np.zeros((), dtype=np.intp)}

    def log_predictive(self, x: np.ndarray, n: int) -> np.ndarray:
        r = self._rows
        v = r['v'][:n]                                           # (n, d, 2, 2)
        tt = r['count'][:n] / self.time_scale                    # (n,)
        # V z with z = (1, tt): columns combine without building z
        vz = v[..., 0] + v[..., 1] * tt[:, None, None]           # (n, d, 2)
        s = vz[..., 0] + vz[..., 1] * tt[:, None]                # (n, d)
        m = r['m'][:n]
        e = x - (m[..., 0] + m[..., 1] * tt[:, None])            # (n, d)
        one_s = 1.0 + s
        lp = student_t_logpdf(r['a'][:n], r['b'][:n], one_s, e, self.n_features_)
        self._cache = (vz, one_s, e)
        return lp

    def update(self, x: np.ndarray, n: int) -> None:
        vz, one_s, e = self._cache
        r = self._rows
        g = vz / one_s[:, :, None]                               # (n, d, 2)
        r['m'][:n] += g * e[:, :, None]
        r['v'][:n] -= g[:, :, :, None] * vz[:, :, None, :]
        r['a'][:n] += 0.5
        r['b'][:n] += e * e / (2.0 * one_s)
        r['count'][:n] += 1


__all__ = ['LinearTrend']
