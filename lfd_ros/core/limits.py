"""Joint limits read from a robot description: the URDF ``<limit>`` of each joint.

A URDF joint ``<limit lower=".." upper=".." velocity=".." effort=".."/>`` gives the position range
(rad or m), the speed bound (rad/s or m/s) and the effort bound (N m or N) of that joint, as
defined by the URDF specification (http://wiki.ros.org/urdf/XML/joint). ``continuous`` joints
have no position range; a missing ``velocity``/``effort`` attribute, or ``0``, means "not given"
(infinite here), as ``robot_state_publisher`` and MoveIt read it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from lfd_ros.core.errors import RobotDescriptionError

_MOVING = ('revolute', 'continuous', 'prismatic')


@dataclass(frozen=True)
class JointLimit:
    """Limits of one 1-DoF joint; ``inf`` where the description gives none."""

    name: str
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf


@dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>``: ``joint = multiplier * leader + offset``."""

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


def read_urdf(source: str | Path) -> str:
    """URDF text from a path or the text itself (a string starting with ``<``).

    Raises:
        RobotDescriptionError: ``source`` is not URDF text and no such file exists.
    """
    text = str(source)
    if text.lstrip().startswith('<'):
        return text
    path = Path(text)
    if not path.is_file():
        msg = f'URDF file {path} does not exist'
        raise RobotDescriptionError(msg)
    return path.read_text()


def _root(urdf: str) -> ET.Element:
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as err:
        msg = f'robot description is not valid XML: {err}'
        raise RobotDescriptionError(msg) from None
    if root.tag != 'robot':
        msg = f'robot description must have a <robot> root element, got <{root.tag}>'
        raise RobotDescriptionError(msg)
    return root


def _float(elem: ET.Element, attr: str, joint: str, default: float) -> float:
    raw = elem.get(attr)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        msg = f'joint {joint!r}: <limit {attr}="{raw}"> is not a number'
        raise RobotDescriptionError(msg) from None
    if math.isnan(value):
        msg = f'joint {joint!r}: <limit {attr}> is NaN'
        raise RobotDescriptionError(msg)
    return value


def parse_urdf_limits(source: str | Path) -> dict[str, JointLimit]:
    """Limits of every moving joint of a URDF (path or text), in document order.

    A ``revolute``/``prismatic`` joint without ``<limit>`` is an error (the URDF specification
    requires it); ``velocity``/``effort`` of 0 or absent are taken as unbounded.

    Raises:
        RobotDescriptionError: a joint without name or ``<limit>``, or a lower limit above the
            upper one.
    """
    root = _root(read_urdf(source))
    out: dict[str, JointLimit] = {}
    for joint in root.iter('joint'):
        kind = joint.get('type', '')
        name = joint.get('name', '')
        if kind not in _MOVING:
            continue
        if not name:
            msg = f'a <joint type="{kind}"> has no name'
            raise RobotDescriptionError(msg)
        lim = joint.find('limit')
        if lim is None:
            if kind == 'continuous':
                out[name] = JointLimit(name)
                continue
            msg = f'joint {name!r} ({kind}) has no <limit> element'
            raise RobotDescriptionError(msg)
        vel = _float(lim, 'velocity', name, 0.0)
        eff = _float(lim, 'effort', name, 0.0)
        if kind == 'continuous':
            lower, upper = -math.inf, math.inf
        else:
            lower = _float(lim, 'lower', name, 0.0)
            upper = _float(lim, 'upper', name, 0.0)
            if lower > upper:
                msg = f'joint {name!r}: lower limit {lower} is above upper limit {upper}'
                raise RobotDescriptionError(msg)
        out[name] = JointLimit(name, lower, upper,
                               vel if vel > 0 else math.inf, eff if eff > 0 else math.inf)
    return out


def parse_urdf_mimics(source: str | Path) -> dict[str, Mimic]:
    """The ``<mimic>`` couplings of a URDF, keyed by the following joint.

    Raises:
        RobotDescriptionError: a ``<mimic>`` that names no joint.
    """
    root = _root(read_urdf(source))
    out: dict[str, Mimic] = {}
    for joint in root.iter('joint'):
        mim = joint.find('mimic')
        if mim is None:
            continue
        name = joint.get('name', '')
        leader = mim.get('joint')
        if not leader:
            msg = f'joint {name!r}: <mimic> names no joint'
            raise RobotDescriptionError(msg)
        out[name] = Mimic(name, leader, _float(mim, 'multiplier', name, 1.0),
                          _float(mim, 'offset', name, 0.0))
    return out



def override_position_limits(urdf: str, ranges: dict[str, tuple[float, float]]) -> str:
    """``urdf`` with the ``<limit lower upper>`` of the named joints replaced (other text kept).

    For a robot whose simulated hardware moves further than its published URDF says (a
    calibration); RobotDescriptionError for a joint the URDF lacks or an empty range.

    Raises:
        RobotDescriptionError: an override of a joint the URDF lacks, or an empty range.
    """
    if not ranges:
        return urdf
    root = _root(urdf)
    found = set()
    for joint in root.iter('joint'):
        name = joint.get('name', '')
        if name not in ranges:
            continue
        lo, hi = (float(v) for v in ranges[name])
        if not lo < hi:
            msg = f'joint {name!r}: range override [{lo}, {hi}] is empty'
            raise RobotDescriptionError(msg)
        lim = joint.find('limit')
        if lim is None:
            lim = ET.SubElement(joint, 'limit')
        lim.set('lower', repr(lo))
        lim.set('upper', repr(hi))
        found.add(name)
    missing = sorted(set(ranges) - found)
    if missing:
        msg = f'range overrides name joints the URDF lacks: {missing}'
        raise RobotDescriptionError(msg)
    return ET.tostring(root, encoding='unicode')


def override_mimics(urdf: str, multipliers: dict[str, float]) -> str:
    """``urdf`` with the ``<mimic multiplier>`` of the named joints replaced.

    Raises:
        RobotDescriptionError: an override of a joint without a ``<mimic>`` in the URDF.
    """
    if not multipliers:
        return urdf
    root = _root(urdf)
    found = set()
    for joint in root.iter('joint'):
        name = joint.get('name', '')
        mim = joint.find('mimic')
        if name in multipliers and mim is not None:
            mim.set('multiplier', repr(float(multipliers[name])))
            found.add(name)
    missing = sorted(set(multipliers) - found)
    if missing:
        msg = f'mimic overrides name joints without a <mimic> in the URDF: {missing}'
        raise RobotDescriptionError(msg)
    return ET.tostring(root, encoding='unicode')
