"""Request validation at the nodes' boundary (lfd_ros.core.validation) and the safety limits of
a plan (lfd_ros.core.safety): ROS-free."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd_ros.core import validation as val
from lfd_ros.core.safety import SafetyError, SafetyLimits, check_plan


@pytest.mark.parametrize('name', ['../x', 'x;rm -rf /', '', 'a b', 'x' * 65, 'é', 'a/b'])
def test_bad_task_names_are_refused_with_the_reason(name: str) -> None:
    with pytest.raises(val.RequestError) as err:
        val.check_name(name, 'task')
    text = str(err.value)
    assert 'task' in text and len(text) < 200            # a 10 000-character name is not echoed


def test_good_names_and_skill_names_pass() -> None:
    assert val.check_name('stick_grasp-2', 'task') == 'stick_grasp-2'
    assert val.check_name('', 'demo_id', allow_empty=True) == ''
    assert val.check_skill_name('stick_grasp/00_reach') == 'stick_grasp/00_reach'
    for bad in ('a/b/c', 'a/', '/b', 'a/../b'):
        with pytest.raises(val.RequestError):
            val.check_skill_name(bad)


def test_numbers_ranges_and_the_zero_default() -> None:
    assert val.check_number(0.0, 'dt', lo=1e-4, hi=1.0, zero_ok=True) == 0.0
    for bad in (1e-9, 2.0, math.nan, math.inf, -math.inf):
        with pytest.raises(val.RequestError, match='dt'):
            val.check_number(bad, 'dt', lo=1e-4, hi=1.0, zero_ok=True)


def test_samples_are_bounded_before_any_allocation() -> None:
    assert val.check_samples(2.0, 0.01) == 201
    with pytest.raises(val.RequestError, match='samples'):
        val.check_samples(1e9, 1e-9)                      # 1e18 samples: refused, not allocated
    with pytest.raises(val.RequestError):
        val.check_samples(1.0, 0.0)


def test_paths_are_deduplicated_and_bounded() -> None:
    assert val.check_paths(['a/b'] * 5000 + ['a//b', 'c']) == ['a/b', 'c']
    with pytest.raises(val.RequestError, match='distinct'):
        val.check_paths([f'p{i}' for i in range(val.PATHS_MAX + 1)])
    with pytest.raises(val.RequestError, match='empty'):
        val.check_paths(['a', ''])


def test_pose7() -> None:
    assert val.check_pose7([0, 0, 0, 1, 0, 0, 0], 'pose') == [0, 0, 0, 1, 0, 0, 0]
    for bad in ([0.0] * 6, [0, 0, 0, 0, 0, 0, 0], [math.nan, 0, 0, 1, 0, 0, 0]):
        with pytest.raises(val.RequestError, match='pose'):
            val.check_pose7(bad, 'pose')


def test_unexpected_errors_become_an_answer_naming_them() -> None:
    class Response:
        def __init__(self) -> None:
            self.success, self.message, self.payload = True, '', []

    logged: list[str] = []

    class Node:
        @val.answer_errors(lambda n: logged.append)
        def callback(self, request: object, response: Response) -> Response:
            response.payload.append(1)       # half-filled: the answer is a fresh response
            raise MemoryError()

        @val.answer_errors()
        def missing(self, request: object, response: Response) -> Response:
            raise KeyError("'x' is not there")

    reply = Node().callback(None, Response())
    assert not reply.success and reply.message == 'internal error: MemoryError'
    assert reply.payload == [] and logged == ['callback: internal error: MemoryError']
    reply = Node().missing(None, Response())
    assert reply.message == "'x' is not there"           # the first quote is kept


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
def test_any_text_is_a_name_or_a_short_refusal(text: str) -> None:
    try:
        assert val.check_name(text, 'task') == text
        assert val.NAME_PATTERN.fullmatch(text) and len(text) <= val.NAME_MAX
    except val.RequestError as err:
        assert len(str(err)) < 200


def test_safety_limits_from_config_and_the_plan_check() -> None:
    lim = SafetyLimits.from_config({'workspace': {'min': [0, -1, 0.5], 'max': [1, 1, 1.5]},
                                    'max_hand_speed': 0.5})
    t = np.linspace(0.0, 2.0, 21)
    inside = np.column_stack([0.5 + 0.1 * t, np.zeros_like(t), np.full_like(t, 1.0),
                              np.ones_like(t), np.zeros((len(t), 3))])
    check_plan(t, inside, lim)                            # 0.1 m/s inside the box
    out = inside.copy()
    out[15, 2] = 1.6
    with pytest.raises(SafetyError, match='leaves the workspace at t = 1.50'):
        check_plan(t, out, lim)
    fast = inside.copy()
    fast[:, 0] = 0.2 + 0.3 * t                            # 0.3 m/s: fine; 0.6 m/s: refused
    check_plan(t, fast, lim)
    fast[:, 0] = 0.1 + 0.4 * t
    fast[:, 0] = np.clip(fast[:, 0], 0, 0.99)
    fast[:, 1] = 0.4 * t - 0.5
    with pytest.raises(SafetyError, match='max_hand_speed 0.5'):
        check_plan(t, fast, lim)
    with pytest.raises(SafetyError, match='unknown keys'):
        SafetyLimits.from_config({'speed': 1})
    with pytest.raises(SafetyError, match='empty'):
        SafetyLimits.from_config({'workspace': {'min': [0, 0, 0], 'max': [1, 0, 1]}})


def test_every_robot_config_has_safety_limits() -> None:
    from lfd_ros.sim.robots import available_robots, load_robot
    for name in available_robots():
        if name == 'jvrc1':
            continue                # needs its model directory (falls back to jvrc1_urdf)
        lim = SafetyLimits.from_config(load_robot(name).safety)
        assert math.isfinite(lim.max_hand_speed) and all(map(math.isfinite, lim.workspace_max))
