"""Every error lfd_ros raises is an LfdError (issue 13 item 6), read from the source."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from lfd_ros.errors import LfdError

PACKAGE = Path(__file__).resolve().parent.parent / 'lfd_ros'

#: raised names that are not errors for a user, each with its reason
NOT_ERRORS = {
    'NotImplementedError': 'an abstract method (core/bocpd/detector.py)',
    'KeyboardInterrupt': "commands/record.py re-raises Ctrl-C as Python's own",
    'Interrupted': 'commands/record.py: control flow of Ctrl-C, never shown',
    'OSError': 'io/recording.py: a full disk raised into its own except OSError',
}


def _classes() -> dict[str, list[str]]:
    """Every class defined in lfd_ros: name -> its base names."""
    out: dict[str, list[str]] = {}
    for path in PACKAGE.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                out[node.name] = [b.attr if isinstance(b, ast.Attribute) else getattr(b, 'id', '')
                                  for b in node.bases]
    return out


def _raised() -> list[tuple[str, int, str]]:
    out = []
    for path in sorted(PACKAGE.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                name = exc.attr if isinstance(exc, ast.Attribute) else getattr(exc, 'id', None)
                if name is not None and name[:1].isupper():      # not a re-raised variable
                    out.append((str(path.relative_to(PACKAGE.parent)), node.lineno, name))
    return out


def test_every_raised_error_is_an_lfd_error() -> None:
    classes = _classes()
    raised = _raised()
    assert len(raised) > 300 and 'LfdError' in classes      # the scan reads the package

    def is_lfd(name: str, seen: frozenset[str] = frozenset()) -> bool:
        if name == 'LfdError':
            return True
        if name in seen or name not in classes:
            return False
        return any(is_lfd(b, seen | {name}) for b in classes[name])

    # an alias (skill_server's RequestError = val.RequestError) resolves by the class's name
    bad = [(f, line, name) for f, line, name in raised
           if name not in NOT_ERRORS and not is_lfd(name)]
    assert not bad, bad


def test_missing_feature_is_a_key_error_with_a_readable_message() -> None:
    from lfd_ros.core.demo import Demonstration
    from lfd_ros.core.errors import DemoError, MissingFeatureError

    demo = Demonstration(name='d0', task='t', robot='default', t=np.arange(3) * 0.01,
                         features=np.zeros((3, 1)), feature_names=('right_hand/position_x',))
    with pytest.raises(MissingFeatureError) as err:
        demo.index('right_hand/position_y')
    assert isinstance(err.value, KeyError) and isinstance(err.value, DemoError)
    assert str(err.value) == ("demonstration 'd0' has no feature 'right_hand/position_y' "
                              "(similar: ['right_hand/position_x'])")


def test_command_and_parameter_errors_are_lfd_errors() -> None:
    from lfd_ros.commands import CommandError
    from lfd_ros.nodes.errors import ConversionError, ParameterError, SpecError

    assert issubclass(CommandError, LfdError)
    assert issubclass(ParameterError, LfdError) and issubclass(ParameterError, ValueError)
    assert issubclass(ConversionError, ValueError) and issubclass(SpecError, TypeError)
