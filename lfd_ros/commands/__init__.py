"""Subcommands of the ``lfd`` command, one module each.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``; ``lfd_ros.cli`` finds them here. A module is named as its subcommand, except
those in :data:`MODULES` (``lfd demo``, the main job, is :mod:`lfd_ros.commands.main_job`: beside
``lfd demos``, the recording of demonstrations, a module ``demo`` read as its twin). Errors for
the user are raised as ``lfd_ros.commands.CommandError`` (one readable line, exit status 2) or
any ``lfd_ros`` error.
"""


from lfd_ros.errors import LfdError

#: the subcommands whose module has another name: subcommand -> module
MODULES: dict[str, str] = {'demo': 'main_job'}


class CommandError(LfdError):
    """A user error at the command line: printed as one line, exit status 2."""
