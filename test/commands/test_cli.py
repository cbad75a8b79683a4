"""The ``lfd`` entry point: subcommands found by module, and a command imports only itself."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys

import lfd_ros.commands as commands
from lfd_ros.cli import discover


def test_every_command_is_named_as_its_module() -> None:
    """The CLI imports just the module named on the command line: NAME must be that name (or
    the subcommand lfd_ros.commands.MODULES maps to the module)."""
    module_of = {module: name for name, module in commands.MODULES.items()}
    for info in pkgutil.iter_modules(commands.__path__):
        module = importlib.import_module(f'{commands.__name__}.{info.name}')
        expected = module_of.get(info.name, info.name)
        assert getattr(module, 'NAME', expected) == expected, info.name
    assert set(discover()) == {module_of.get(i.name, i.name)
                               for i in pkgutil.iter_modules(commands.__path__)}


def test_a_command_imports_only_its_own_module() -> None:
    code = ('import sys\nimport lfd_ros.cli as cli\n'
            'try:\n    cli.main(["launch", "--help"])\nexcept SystemExit:\n    pass\n'
            'print(sorted(m for m in sys.modules if m.startswith("lfd_ros.commands.")))\n'
            'print("scipy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[-2:] == ["['lfd_ros.commands.launch']", 'False'], out
    main_job = subprocess.run([sys.executable, '-c', code.replace('"launch"', '"demo"')],
                              capture_output=True, text=True, check=True).stdout.splitlines()
    assert main_job[-2] == "['lfd_ros.commands.main_job']", main_job
    full = subprocess.run([sys.executable, '-m', 'lfd_ros.cli', '--help'], capture_output=True,
                          text=True, check=True).stdout
    assert 'launch' in full and 'demos' in full and 'segment' in full
