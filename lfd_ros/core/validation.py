"""Validation of requests at the nodes' boundary: names, numbers, poses, sizes (ROS-free).

Every service, action and command-topic callback of the lfd_ros nodes checks its request with
these functions *before* it allocates or computes anything, so a hostile or careless client gets
one clear :class:`RequestError` naming the field, what was expected and what was got, and the
node never runs out of memory or time on one request. The limits are documented beside each
field in ``msg_defs/`` (the ``.srv`` and ``.action`` files); they are module constants here.

:func:`answer_errors` is the last line of defence of a service callback: any exception (a bug,
``MemoryError``) becomes ``success = false`` with a message naming it, and the node lives.
"""

from __future__ import annotations

import contextlib
import functools
import math
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from lfd_ros.core.errors import CoreError

#: task / demonstration names: letters, digits, '_' and '-' (as the recorder's bag folders)
NAME_PATTERN = re.compile(r'[A-Za-z0-9_-]+')
NAME_MAX = 64                 # characters of a task or demonstration name
SKILL_NAME_MAX = 2 * NAME_MAX + 1   # '<task>/<skill>'
TEXT_MAX = 4096               # characters of free text (notes, messages)
PATH_MAX = 4096               # characters of one path
PATHS_MAX = 256               # distinct bag paths in one request
FEATURES_MAX = 1024           # feature names in one request (3 per joint: ~340 joints)
FEATURE_NAME_MAX = 256        # characters of one feature name
N_BASIS_MAX = 500             # DMP basis functions per dimension
SAMPLES_MAX = 100_000         # samples of one planned trajectory (duration / dt)
DURATION_MAX = 600.0          # s, a planned skill's duration
DT_MIN, DT_MAX = 1e-4, 1.0    # s, a plan's sample period (0: the default)
DURATION_SCALE_MAX = 20.0     # an execution at most 20 times slower than demonstrated
POSITION_TOLERANCE_MAX = 1.0  # m
ORIENTATION_TOLERANCE_MAX = math.pi   # rad
GOAL_VALUES_MAX = 64          # values of an explicit skill goal
WINDOW_VALUES_MAX = 1_000_000  # values of a recognition window
TRAJECTORY_POINTS_MAX = 10_000   # points of one JointTrajectory
TRAJECTORY_JOINTS_MAX = 64       # joints of one JointTrajectory
STATUS_NODES_MAX = 256        # node reports the monitor keeps
NODE_NAME_PATTERN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
NODE_NAME_MAX = 255
VERSION_MAX = 64
STATUS_MESSAGE_MAX = 1024
REPLY_MESSAGE_MAX = 2000      # characters of a reply's message (longer ones are cut)


class RequestError(CoreError):
    """A request refused at a node's boundary (the message names the field and the problem)."""


def _shown(value: object, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a hostile value must not flood a reply)."""
    text = repr(value)
    return text if len(text) <= limit else f'{text[:limit]}... ({len(text)} characters)'


def check_name(value: str, what: str = 'task name', *, allow_empty: bool = False,
               max_len: int = NAME_MAX) -> str:
    """``value`` if it matches ``[A-Za-z0-9_-]+`` and has at most ``max_len`` characters.

    Raises:
        RequestError: empty, longer than ``max_len``, or characters other than letters, digits, '_'
            and '-'.
    """
    if not value and allow_empty:
        return ''
    if not value:
        msg = f'{what} is empty: expected letters, digits, "_" or "-"'
        raise RequestError(msg)
    if len(value) > max_len:
        msg = f'{what} has {len(value)} characters, at most {max_len} allowed'
        raise RequestError(msg)
    if not NAME_PATTERN.fullmatch(value):
        msg = f'bad {what} {_shown(value)}: expected letters, digits, "_" or "-"'
        raise RequestError(msg)
    return value


def check_skill_name(value: str, what: str = 'skill name') -> str:
    """A skill name: ``<task>/<skill>`` (each part a name) or a bare name.

    Raises:
        RequestError: too long, not ``<task>/<skill>`` or ``<skill>``, or a part that fails
            :func:`check_name`.
    """
    if len(value) > SKILL_NAME_MAX:
        msg = f'{what} has {len(value)} characters, at most {SKILL_NAME_MAX} allowed'
        raise RequestError(msg)
    parts = value.split('/')
    if len(parts) > 2:
        msg = f'bad {what} {_shown(value)}: expected <task>/<skill>'
        raise RequestError(msg)
    for part in parts:
        check_name(part, what)
    return value


def check_text(value: str, what: str, max_len: int = TEXT_MAX) -> str:
    """Free text of at most ``max_len`` characters.

    Raises:
        RequestError: longer than ``max_len``.
    """
    if len(value) > max_len:
        msg = f'{what} has {len(value)} characters, at most {max_len} allowed'
        raise RequestError(msg)
    return value


def check_number(value: float, what: str, *, lo: float | None = None, hi: float | None = None,
                 zero_ok: bool = False) -> float:
    """A finite ``value`` in ``[lo, hi]`` (0 always allowed when ``zero_ok``: "the default").

    Raises:
        RequestError: not finite, or outside the range.
    """
    v = float(value)
    if zero_ok and v == 0.0:
        return 0.0
    if not math.isfinite(v):
        msg = f'{what} must be a finite number, got {v}'
        raise RequestError(msg)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        lo_s = '-inf' if lo is None else f'{lo:g}'
        hi_s = 'inf' if hi is None else f'{hi:g}'
        msg = f'{what} must be in [{lo_s}, {hi_s}]' + (' (or 0)' if zero_ok else '') + \
            f', got {v:g}'
        raise RequestError(msg)
    return v


def check_finite(values: Iterable[float], what: str) -> list[float]:
    """Every value finite.

    Raises:
        RequestError: a NaN or infinite value (the message gives its index).
    """
    out = [float(v) for v in values]
    bad = [i for i, v in enumerate(out) if not math.isfinite(v)]
    if bad:
        msg = f'{what} must be finite: value {bad[0]} is {out[bad[0]]}'
        raise RequestError(msg)
    return out


def check_pose7(values: Sequence[float], what: str) -> list[float]:
    """A pose ``[x, y, z, qw, qx, qy, qz]``: 7 finite values with a non-zero quaternion.

    Raises:
        RequestError: not 7 values, a non-finite value, or a zero quaternion.
    """
    if len(values) != 7:
        msg = f'{what} must have 7 values [x, y, z, qw, qx, qy, qz], got {len(values)}'
        raise RequestError(msg)
    out = check_finite(values, what)
    if math.sqrt(sum(v * v for v in out[3:])) < 1e-9:
        msg = f'{what} has a zero quaternion'
        raise RequestError(msg)
    return out


def check_count(n: int, what: str, max_count: int, *, min_count: int = 0) -> int:
    """``min_count <= n <= max_count``.

    Raises:
        RequestError: ``n`` outside [min_count, max_count].
    """
    if n < min_count or n > max_count:
        msg = f'{what}: {n}, expected {min_count} to {max_count}'
        raise RequestError(msg)
    return n


def check_choice(value: str, what: str, choices: Iterable[str]) -> str:
    """``value`` one of ``choices``.

    Raises:
        RequestError: ``value`` is not one of ``choices`` (the message lists them).
    """
    valid = sorted(choices)
    if value not in valid:
        msg = f'unknown {what} {_shown(value)}; valid: {valid}'
        raise RequestError(msg)
    return value


def check_samples(duration: float, dt: float, what: str = 'plan',
                  max_samples: int = SAMPLES_MAX) -> int:
    """The sample count ``duration / dt + 1``, refused above ``max_samples`` (before any
    allocation: a plan of 1e9 s at 1e-9 s would need 1e18 samples).

    Raises:
        RequestError: a non-finite duration or dt, dt <= 0, or more than ``max_samples`` samples.
    """
    if not (dt > 0 and math.isfinite(dt) and math.isfinite(duration) and duration >= 0):
        msg = f'{what}: duration {duration:g} s and dt {dt:g} s must be finite, dt > 0'
        raise RequestError(msg)
    n = duration / dt + 1
    if n > max_samples:
        msg = (f'{what}: {duration:g} s at dt {dt:g} s is {n:.3g} samples, at most '
               f'{max_samples} allowed')
        raise RequestError(msg)
    return int(math.ceil(n))


def check_paths(paths: Sequence[str], what: str = 'bag_paths',
                max_count: int = PATHS_MAX) -> list[str]:
    """The paths de-duplicated (first occurrence kept, compared after normalization), each
    non-empty and at most :data:`PATH_MAX` characters, at most ``max_count`` distinct ones.

    Raises:
        RequestError: an empty entry, an entry that is not a path, or more than ``max_count``
            distinct paths.
    """
    seen: set[str] = set()
    out: list[str] = []
    for i, p in enumerate(paths):
        if not p:
            msg = f'{what}[{i}] is empty'
            raise RequestError(msg)
        if len(p) > PATH_MAX or '\x00' in p:
            msg = f'{what}[{i}] is not a path ({len(p)} characters)'
            raise RequestError(msg)
        key = str(Path(p))
        if key in seen:
            continue
        seen.add(key)
        out.append(p)
        if len(out) > max_count:
            msg = f'{what}: more than {max_count} distinct paths'
            raise RequestError(msg)
    return out


def check_path(path: str, what: str) -> str:
    """One path (empty allowed: "not given"), at most :data:`PATH_MAX` characters.

    Raises:
        RequestError: not a path (too long, or a NUL character).
    """
    if len(path) > PATH_MAX or '\x00' in path:
        msg = f'{what} is not a path ({len(path)} characters)'
        raise RequestError(msg)
    return path


def check_features(names: Sequence[str], what: str = 'features') -> list[str]:
    """At most :data:`FEATURES_MAX` non-empty feature names of :data:`FEATURE_NAME_MAX`.

    Raises:
        RequestError: an entry that is not a feature name (empty, too long, unprintable), or too
            many.
    """
    check_count(len(names), f'{what} count', FEATURES_MAX)
    for i, n in enumerate(names):
        if not n or len(n) > FEATURE_NAME_MAX or not n.isprintable():
            msg = f'{what}[{i}] is not a feature name: {_shown(n)}'
            raise RequestError(msg)
    return list(names)


def error_message(err: BaseException) -> str:
    """A reply's message for ``err``: its text (a KeyError's without the quotes it adds), or
    the exception's type name for an unexpected error; cut to :data:`REPLY_MESSAGE_MAX`."""
    text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)
    from lfd_ros.errors import LfdError
    if not isinstance(err, (LfdError, ValueError, KeyError)) or not text:
        text = f'internal error: {type(err).__name__}' + (f': {text}' if text else '')
    if len(text) > REPLY_MESSAGE_MAX:
        text = text[:REPLY_MESSAGE_MAX] + f'... ({len(text)} characters)'
    return text


F = TypeVar('F', bound=Callable[..., Any])


def answer_errors(log: Callable[[Any], Callable[[str], None]] | None = None) -> Callable[[F], F]:
    """Decorate a service callback ``(self, request, response) -> response``: any exception
    becomes a fresh response with ``success = false`` and :func:`error_message` (an unexpected
    one is logged through ``log(self)``, e.g. ``lambda n: n.get_logger().error``)."""
    def decorate(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(self: Any, request: Any, response: Any) -> Any:
            try:
                return fn(self, request, response)
            except Exception as err:  # noqa: BLE001 - the node must answer and live
                fresh = type(response)()
                fresh.success = False
                fresh.message = error_message(err)
                if log is not None and fresh.message.startswith('internal error'):
                    with contextlib.suppress(Exception):  # logging must not fail the reply
                        log(self)(f'{fn.__name__}: {fresh.message}')
                return fresh
        return wrapper  # type: ignore[return-value]
    return decorate
