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
    """A kinematic model cannot be built or queried (unknown frame or joint, bad vector size...)."""


class RobotDescriptionError(KinematicsError):
    """A robot description (URDF) cannot be parsed, or lacks what is asked of it."""
