"""Errors of lfd_ros.core.dmp."""

from lfd_ros.core.errors import CoreError


class DMPError(CoreError):
    """A DMP cannot be fitted or rolled out (bad shapes, non-finite values, not fitted...)."""


class NotFittedError(DMPError):
    """A DMP was used before ``fit``."""
