"""Errors of lfd_ros.core.skills."""

from lfd_ros.core.errors import CoreError


class SkillError(CoreError):
    """A skill or task cannot be learned, planned or recognized (the message says why)."""


class UnreachableError(SkillError):
    """A planned pose cannot be reached by inverse kinematics, or the plan breaks a limit."""
