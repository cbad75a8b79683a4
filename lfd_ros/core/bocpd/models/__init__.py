"""Observation models (plug-ins) of the changepoint detectors, by name in :data:`MODELS`."""

from __future__ import annotations

from typing import Any

from lfd_ros.core.bocpd.errors import HyperparameterError
from lfd_ros.core.bocpd.models.base import ObservationModel
from lfd_ros.core.bocpd.models.niw import NormalInverseWishart
from lfd_ros.core.bocpd.models.normal import IndependentNormalGamma, NormalGamma
from lfd_ros.core.bocpd.models.regression import BayesianVAR
from lfd_ros.core.bocpd.models.trend import LinearTrend

MODELS: dict[str, type[ObservationModel]] = {
    'normal': NormalGamma,
    'independent': IndependentNormalGamma,
    'niw': NormalInverseWishart,
    'bvar': BayesianVAR,
    'trend': LinearTrend,
}


def make_model(name: str, **hyperparameters: Any) -> ObservationModel:
    """The model registered as ``name`` built with ``hyperparameters``.

    ``ValueError`` (a :class:`HyperparameterError`) listing the valid names for an unknown name.

    Raises:
        HyperparameterError: an unknown ``name`` (the message lists the valid ones) or
            hyperparameters the model does not take (a ``ValueError`` too).
    """
    try:
        cls = MODELS[name]
    except KeyError:
        msg = f'unknown observation model {name!r}; valid: {sorted(MODELS)}'
        raise HyperparameterError(msg) from None
    try:
        return cls(**hyperparameters)
    except TypeError as exc:
        msg = f'bad hyperparameters for model {name!r}: {exc}'
        raise HyperparameterError(msg) from None


__all__ = ['MODELS', 'BayesianVAR', 'IndependentNormalGamma', 'LinearTrend', 'NormalGamma',
           'NormalInverseWishart', 'ObservationModel', 'make_model']
