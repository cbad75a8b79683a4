"""The ``main()`` of a node: init, build (bad parameters: one line, exit 1), spin, shut down."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from lfd_ros.errors import LfdError


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None) -> None:
    """Run the node ``factory()`` builds until SIGINT/SIGTERM; exit 1 on a bad parameter."""
    rclpy.init(args=args)
    try:
        node = factory()
    except (InvalidParameterTypeException, ValueError, LfdError) as err:
        print(f'{name}: invalid parameter: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(1)
    from lfd_ros.nodes import heartbeat
    node._lfd_heartbeat = heartbeat.announce(node)  # type: ignore[attr-defined]
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT/SIGTERM shut the context down while a callback ran: that callback may fail
        # on the invalid context; it is the shutdown, not an error of the node
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
