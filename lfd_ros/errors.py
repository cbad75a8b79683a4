"""Base error of lfd_ros. Each subpackage has its own ``errors.py`` deriving from it."""


class LfdError(Exception):
    """Any error lfd_ros reports to its user (CLI: one line, exit 2; service: success=false)."""
