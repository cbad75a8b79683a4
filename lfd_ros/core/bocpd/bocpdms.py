r"""BOCPDMS (Knoblauch & Damoulas 2018): BOCPD over a universe of observation models.

Each model :math:`m` of the universe carries its own run-length distribution; a new segment
draws its model from the prior :math:`q(m)` (Eq. (4) of [1]_, the recursion in
:mod:`lfd_ros.core.bocpd.recursion`). The MAP segmentation assigns each segment its most
probable model; :meth:`BOCPDMS.model_posterior` gives :math:`p(m_t \mid x_{1:t})`.

Default universe: AR(1), AR(2), AR(3) (:class:`~lfd_ros.core.bocpd.models.BayesianVAR` with
``lags`` 1..3, each with its default NIG prior: coefficient precision 1, :math:`a_0 = 1`,
:math:`b_0 = 0.1`, suited to z-scored signals), a uniform model prior, :math:`\lambda = 250`.
``empirical_bayes=True`` sets every model's prior from the first ``n_init`` samples instead
(the models' ``empirical_prior``), a cheap stand-in for the hyperparameter optimization of [1]_.

References
----------
.. [1] J. Knoblauch and T. Damoulas, "Spatio-temporal Bayesian on-line changepoint detection
   with model selection", ICML 2018.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from lfd_ros.core.bocpd.detector import _RunLengthDetector, model_label
from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.fused import FusedRegressionRecursion, fusable
from lfd_ros.core.bocpd.models import BayesianVAR, ObservationModel, make_model
from lfd_ros.core.bocpd.recursion import RunLengthRecursion


def ar_universe(orders: Sequence[int] = (1, 2, 3), **params: float) -> list[ObservationModel]:
    """AR(p) models (BVAR-NIG) for each order in ``orders``."""
    return [BayesianVAR(lags=p, **params) for p in orders]  # type: ignore[arg-type]


class BOCPDMS(_RunLengthDetector):
    r"""Bayesian online changepoint detection with model selection.

    Args:
        models: the universe: model instances or registry names (default AR(1..3)).
        model_prior: :math:`q(m)`, one positive weight per model (normalized); None: uniform.
        fused: run a universe of constant-mean, AR(1) and linear-trend models with all
            hypotheses in one set of arrays (:mod:`~lfd_ros.core.bocpd.fused`; the same
            recursion, several times cheaper); False: one set of arrays per model (the
            reference implementation, any models).
        hazard, lam, threshold, max_run_length, max_hypotheses, min_delay, empirical_bayes,
        n_init: as in :class:`~lfd_ros.core.bocpd.detector.BOCPD` (``max_hypotheses`` counts
            the hypotheses of all models together).

    Raises:
        HyperparameterError: an empty model universe, or ``model_prior`` without one positive
            weight per model (and the recursion's own checks: pruning threshold, limits).
    """

    def __init__(self, *, models: Sequence[ObservationModel | str] | None = None,
                 model_prior: Sequence[float] | None = None, hazard: str = 'constant',
                 lam: float = 250.0, threshold: float | None = 1e-4,
                 max_run_length: int | None = None, max_hypotheses: int | None = 300,
                 min_delay: int = 5, grace: int = 30, empirical_bayes: bool = False,
                 n_init: int = 20, fused: bool = True) -> None:
        self.fused = bool(fused)
        self.models = list(models) if models is not None else ar_universe()
        if not self.models:
            msg = 'the model universe is empty'
            raise HyperparameterError(msg)
        for m in self.models:
            if isinstance(m, str):
                make_model(m)
        if model_prior is None:
            self.model_prior = np.full(len(self.models), 1.0 / len(self.models))
        else:
            q = np.asarray(model_prior, dtype=float)
            if q.shape != (len(self.models),) or not np.all(q > 0):
                msg = (f'model_prior must hold {len(self.models)} positive weights, '
                       f'got {list(np.atleast_1d(q))}')
                raise HyperparameterError(msg)
            self.model_prior = q / q.sum()
        super().__init__(hazard=hazard, lam=lam, threshold=threshold,
                         max_run_length=max_run_length, max_hypotheses=max_hypotheses,
                         min_delay=min_delay, grace=grace, empirical_bayes=empirical_bayes,
                         n_init=n_init)

    def _build_models(self) -> tuple[list[ObservationModel], list[str], np.ndarray]:
        built = [make_model(m) if isinstance(m, str) else copy.deepcopy(m) for m in self.models]
        data = getattr(self, '_eb_data', None)
        if self.empirical_bayes and data is not None:
            for m in built:
                m.empirical_prior(data)
        names = [model_label(m) for m in built]
        return built, names, np.log(self.model_prior)

    def _recursion_type(self, models: list[ObservationModel]) -> type[RunLengthRecursion]:
        if self.fused and fusable(models):
            return FusedRegressionRecursion  # type: ignore[return-value]
        return RunLengthRecursion

    def model_posterior(self) -> dict[str, float]:
        """:math:`p(m_t \\mid x_{1:t})` of each model of the universe."""
        rec = self._require()
        _, pr, mi = rec.run_length_posterior()
        out = dict.fromkeys(rec.names, 0.0)
        for j, name in enumerate(rec.names):
            out[name] += float(pr[mi == j].sum())
        return out

    @property
    def model_names_(self) -> list[str]:
        return list(self._require().names)


__all__ = ['BOCPDMS', 'ar_universe']
