"""Errors of lfd_ros.core.skills."""

from lfd_ros.core.errors import CoreError


class SkillError(CoreError):
    """A skill or task cannot be learned, planned or recognized (the message says why)."""


class UnreachableError(SkillError):
    """A planned pose cannot be reached by inverse kinematics, or the plan breaks a limit."""


class SelfCollisionError(UnreachableError):
    """A plan brings the moving arm within the self-collision margin of the robot's own body
    (:mod:`lfd_ros.core.self_collision`); the message names the two links, the time and the
    distance. An ``UnreachableError`` too, so the planner's goal fallbacks apply."""
