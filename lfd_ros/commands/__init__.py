"""Subcommands of the ``lfd`` command, one module each.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``; ``lfd_ros.cli`` finds them here. Errors for the user are raised as
``lfd_ros.commands.CommandError`` (one readable line, exit status 2) or any ``lfd_ros`` error.
"""


from lfd_ros.errors import LfdError


class CommandError(LfdError):
    """A user error at the command line: printed as one line, exit status 2."""
