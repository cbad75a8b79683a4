"""Errors of lfd_ros.nodes (the node runtime reports each as one line)."""

from lfd_ros.errors import LfdError


class NodeError(LfdError):
    """Base of lfd_ros.nodes errors."""


class ParameterError(NodeError, ValueError):
    """A parameter value outside its spec (at start-up: exit 2; at run time: refused)."""


class ConversionError(NodeError, ValueError):
    """A message or a type name cannot be converted (e.g. not ``pkg/msg/Type``)."""


class SpecError(NodeError, TypeError):
    """A parameter spec itself is malformed (a programming error of a node's spec: a default
    ROS cannot type, a dynamic parameter without a hook)."""
