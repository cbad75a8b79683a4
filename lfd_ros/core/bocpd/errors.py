"""Errors of lfd_ros.core.bocpd."""

from lfd_ros.core.errors import SegmentationError


class BocpdError(SegmentationError):
    """Base of the changepoint-detector errors."""


class InputShapeError(BocpdError, ValueError):
    """A sample or a signal has the wrong shape or feature count."""


class HyperparameterError(BocpdError, ValueError):
    """A hyperparameter is out of its domain (negative rate, unknown plug-in...)."""
