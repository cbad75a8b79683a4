"""Errors of lfd_ros.core."""

from lfd_ros.errors import LfdError


class CoreError(LfdError):
    """Base of lfd_ros.core errors."""


class DemoError(CoreError):
    """A demonstration (or a set of them) is unusable: missing features, NaNs, mixed robots..."""


class FeatureError(CoreError):
    """Features cannot be extracted or normalized."""


class ScoringError(CoreError):
    """Features cannot be scored or selected (too few demonstrations, bad parameters...)."""


class SegmentationError(CoreError):
    """A signal cannot be segmented: bad shape, wrong feature count, bad hyperparameters..."""


class KinematicsError(CoreError):
    """A kinematic model cannot be built or queried (unknown frame or joint, bad vector
    size...)."""


class RobotDescriptionError(KinematicsError):
    """A robot description (URDF) cannot be parsed, or lacks what is asked of it."""


class ArgumentError(CoreError, ValueError):
    """A bad argument of a core function or estimator (a ``ValueError`` too, as callers of
    numpy-style APIs expect)."""


class ChoiceError(ArgumentError):
    """An unknown name of a registry (a mode, a backend, a method, an integrator); the message
    lists the valid ones."""


class MissingFeatureError(DemoError, KeyError):
    """A demonstration has no feature of that name (a ``KeyError`` too, as for a mapping); the
    message names close matches."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ''   # not KeyError's quoted repr
