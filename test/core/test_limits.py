"""URDF joint limits and mimics: parsed from text with known values; bad input named."""

from __future__ import annotations

import math

import pytest

from lfd_ros.core.errors import RobotDescriptionError
from lfd_ros.core.limits import (
    override_mimics,
    override_position_limits,
    parse_urdf_limits,
    parse_urdf_mimics,
)

URDF = """<robot name="toy">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <limit lower="-1.5" upper="0.5" velocity="2.5" effort="40"/></joint>
  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
    <limit velocity="4" effort="0"/></joint>
  <joint name="fixed" type="fixed"><parent link="c"/><child link="d"/></joint>
  <joint name="s" type="prismatic"><parent link="c"/><child link="e"/>
    <limit lower="0" upper="0.04" effort="20"/><mimic joint="j1" multiplier="-2" offset="0.1"/>
  </joint>
</robot>"""


def test_limits_of_every_moving_joint() -> None:
    lim = parse_urdf_limits(URDF)
    assert list(lim) == ['j1', 'j2', 's']
    assert (lim['j1'].lower, lim['j1'].upper, lim['j1'].velocity, lim['j1'].effort) == \
        (-1.5, 0.5, 2.5, 40.0)
    # continuous: no range; effort 0 means "not given"
    assert lim['j2'].lower == -math.inf and lim['j2'].upper == math.inf
    assert lim['j2'].velocity == 4.0 and lim['j2'].effort == math.inf
    assert lim['s'].upper == 0.04 and lim['s'].velocity == math.inf


def test_mimics() -> None:
    m = parse_urdf_mimics(URDF)
    assert list(m) == ['s'] and m['s'].leader == 'j1'
    assert (m['s'].multiplier, m['s'].offset) == (-2.0, 0.1)


def test_overrides_replace_only_the_named_joints() -> None:
    text = override_mimics(override_position_limits(URDF, {'j1': (-2.0, 2.0)}), {'s': 3.0})
    lim = parse_urdf_limits(text)
    assert (lim['j1'].lower, lim['j1'].upper, lim['j1'].velocity) == (-2.0, 2.0, 2.5)
    assert lim['s'] == parse_urdf_limits(URDF)['s']
    assert parse_urdf_mimics(text)['s'].multiplier == 3.0
    with pytest.raises(RobotDescriptionError, match=r"lacks: \['nope'\]"):
        override_position_limits(URDF, {'nope': (0.0, 1.0)})
    with pytest.raises(RobotDescriptionError, match='is empty'):
        override_position_limits(URDF, {'j1': (1.0, 1.0)})


@pytest.mark.parametrize('text, match', [
    ('<robot', 'not valid XML'),
    ('<model/>', 'must have a <robot> root'),
    ('<robot><joint name="x" type="revolute"/></robot>', "'x' .revolute. has no <limit>"),
    ('<robot><joint name="x" type="revolute"><limit lower="a" upper="1"/></joint></robot>',
     'lower="a".*not a number'),
    ('<robot><joint name="x" type="revolute"><limit lower="1" upper="0"/></joint></robot>',
     'lower limit 1.0 is above upper limit 0.0'),
    ('/nonexistent/robot.urdf', 'does not exist'),
])
def test_bad_descriptions_are_named(text: str, match: str) -> None:
    with pytest.raises(RobotDescriptionError, match=match):
        parse_urdf_limits(text)
