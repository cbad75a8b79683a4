"""Errors of lfd_ros.sim."""

from lfd_ros.errors import LfdError


class SimError(LfdError):
    """Base of lfd_ros.sim errors."""


class RobotConfigError(SimError):
    """A robot config (``lfd_ros/sim/robots/*.yaml``) or its model is missing or inconsistent."""


class SceneError(SimError):
    """The scene (table, stick, goal) cannot be built at the requested poses."""


class PhysicsError(SimError):
    """The simulation diverged (NaN or exploding state) or was asked something it lacks."""


class TrajectoryError(SimError):
    """A joint trajectory is invalid; it is rejected whole."""


class DemonstrationError(SimError):
    """A scripted demonstration cannot be planned or run (bad configuration, unreachable pose)."""


class RobotConfigValueError(RobotConfigError, ValueError):
    """A robot config's value is malformed (a base pose without 7 values, an unknown limit
    kind, a grasp hand that is not an arm)."""


class InterpolationError(TrajectoryError, ValueError):
    """An unknown interpolation of a trajectory segment."""
