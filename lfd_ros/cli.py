"""The ``lfd`` command: every subcommand is a module of ``lfd_ros.commands``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from types import ModuleType

import lfd_ros
import lfd_ros.commands as commands
from lfd_ros.commands import CommandError


def discover(only: str | None = None) -> dict[str, ModuleType]:
    """Import the subcommand modules, keyed by their ``NAME`` (the module's name, or the
    subcommand :data:`lfd_ros.commands.MODULES` maps to it).

    With ``only`` (the subcommand on the command line), just that module is imported: a command
    does not pay for the imports of all the others (scipy, MuJoCo, ...); ``lfd --help`` and an
    unknown command import them all.
    """
    found: dict[str, ModuleType] = {}
    names = sorted(info.name for info in pkgutil.iter_modules(commands.__path__))
    only = commands.MODULES.get(only or '', only)
    if only in names:
        names = [only]
    for modname in names:
        module = importlib.import_module(f'{commands.__name__}.{modname}')
        name = getattr(module, 'NAME', None)
        if name:
            found[name] = module
    return found


def build_parser(subcommands: dict[str, ModuleType]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='lfd', description='lfd_ros: learning skills from teleoperated demonstrations.')
    parser.add_argument('--version', action='version', version=f'lfd_ros {lfd_ros.__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, module in subcommands.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    first = next((w for w in words if not w.startswith('-')), None)
    subcommands = discover(first)
    parser = build_parser(subcommands)
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    try:
        return int(subcommands[args.command].run(args) or 0)
    except KeyboardInterrupt:
        print('lfd: interrupted', file=sys.stderr)
        return 130
    except (CommandError, lfd_ros.LfdError) as err:
        print(f'lfd {args.command}: error: {err}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
