"""The node parameter specs (lfd_ros.nodes.params): validation, documentation, declaration.

The first tests need no ROS (the specs are plain dataclasses); the declaration tests use real
rclpy nodes, in this process and (``ros2 param set`` / ``describe`` style) a running
``sim_bridge`` over DDS; the start-up tests run node processes with a bad value (exit 2).
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT, wait_for

from lfd_ros.nodes import params
from lfd_ros.nodes.params import NON_NEGATIVE, POSITIVE, NodeParams, ParameterError, Range, param
from lfd_ros.nodes.specs import NODE_SPECS, SegmenterParams, SimBridgeParams


@dataclass(frozen=True)
class DemoParams(NodeParams):
    """A spec for the tests."""

    rate: float = param(100.0, 'a rate', unit='Hz', range=POSITIVE)
    gain: float = param(1.0, 'a gain', range=NON_NEGATIVE, read_only=False)
    count: int = param(3, 'a count', range=Range(1, 10))
    mode: str = param('a', 'a mode', choices=('a', 'b'))
    names: tuple[str, ...] = param(['x'], 'names', check=lambda v: len(v) <= 2,
                                   expect='at most 2 names')

    def check(self) -> None:
        if self.mode == 'b' and self.count > 5:
            msg = f"parameter 'count': expected at most 5 with mode 'b', got {self.count}"
            raise ParameterError(msg)


# ---------------------------------------------------------------------------- without ROS
def test_range_text_and_membership() -> None:
    assert POSITIVE.text() == '> 0' and NON_NEGATIVE.text() == '>= 0'
    half_open = Range(0.0, 0.5, low_open=True)
    assert half_open.text() == 'in (0, 0.5]'
    assert 0.5 in half_open and 0.0 not in half_open and 0.6 not in half_open
    assert math.nan not in NON_NEGATIVE and 0.0 in NON_NEGATIVE


@pytest.mark.parametrize(('changes', 'expected'), [
    ({'rate': 0.0}, "parameter 'rate': expected > 0 Hz, got 0.0"),
    ({'rate': 100}, "parameter 'rate': expected a number (double) > 0 Hz, got 100 (an integer)"),
    ({'count': 11}, "parameter 'count': expected a value in [1, 10], got 11"),
    ({'mode': 'c'}, "parameter 'mode': expected one of 'a', 'b', got 'c'"),
    ({'names': ('x', 'y', 'z')}, "parameter 'names': expected at most 2 names, got "
                                 "['x', 'y', 'z']"),
    ({'mode': 'b', 'count': 7}, "parameter 'count': expected at most 5 with mode 'b', got 7"),
])
def test_a_bad_value_is_one_line_naming_the_parameter(changes: dict[str, Any],
                                                      expected: str) -> None:
    with pytest.raises(ParameterError) as err:
        DemoParams(**changes)
    assert str(err.value) == expected
    assert isinstance(err.value, ValueError)          # the runtime's config errors: exit 2


def test_every_node_spec_accepts_its_defaults_and_holds_arrays_as_tuples() -> None:
    for spec in NODE_SPECS.values():
        inst = spec()
        for f, info in params.param_fields(spec):
            assert info.description, f'{spec.__name__}.{f.name} has no description'
            assert not isinstance(getattr(inst, f.name), list)
    pose = [0.4, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    assert SimBridgeParams(object_pose=pose).object_pose == tuple(pose)
    with pytest.raises(ParameterError, match=r"'object_pose': expected a list of numbers "
                                             r'\(doubles\): 7 values'):
        SimBridgeParams(object_pose=[0.4, 0, 1, 1, 0, 0, 0])
    with pytest.raises(ParameterError, match="'object_pose'.*7 values"):
        SimBridgeParams(object_pose=(0.4, 0.0))


def test_spec_choices_and_defaults_equal_the_core_registries() -> None:
    """The specs carry static copies (so documenting them imports no simulation)."""
    from lfd_ros.core.bocpd.models import MODELS
    from lfd_ros.core.bocpd.segmentation import DETECTORS, SegmenterConfig
    from lfd_ros.core.preprocess import MODES
    from lfd_ros.core.selection import SELECTIONS
    from lfd_ros.core.skills.learning import SEGMENTATIONS
    from lfd_ros.io.skill_store import DEFAULT_PATH
    from lfd_ros.nodes.specs import (
        feature_scorer,
        segmenter,
        sim_bridge,
        skill_server,
        teleop_demonstrator,
    )
    from lfd_ros.sim.continuous_operator import STYLES
    from lfd_ros.sim.tasks import TASK_NAMES
    from lfd_ros.sim.trajectory import LIMIT_POLICIES

    assert set(segmenter.DETECTORS) == set(DETECTORS)
    assert set(segmenter.PREPROCESS) == set(MODES)
    assert set(segmenter.MODELS) == set(MODELS)
    assert set(feature_scorer.SELECTIONS) == set(SELECTIONS)
    assert set(skill_server.SEGMENTATIONS) == set(SEGMENTATIONS)
    assert str(DEFAULT_PATH) == skill_server.DEFAULT_LIBRARY
    assert set(teleop_demonstrator.STYLES) == set(STYLES)
    from lfd_ros.nodes.specs import TeleopDemonstratorParams
    from lfd_ros.sim.tasks import DEFAULT_TASK
    assert TeleopDemonstratorParams().task == DEFAULT_TASK
    assert set(sim_bridge.TASKS) == {'', *TASK_NAMES}
    assert set(sim_bridge.LIMIT_POLICIES) == set(LIMIT_POLICIES)
    assert SegmenterConfig().min_segment_s == segmenter.MIN_SEGMENT_S
    with pytest.raises(ParameterError, match="'filter_lag_s'"):
        SegmenterParams(filter_lag_s=0.4)
    assert SegmenterParams(filter_lag_s=0.4, sensory_filter=False).filter_lag_s == 0.4
    core, spec = SegmenterConfig(), SegmenterParams()
    for name in ('detector', 'model', 'preprocess', 'diff', 'diff_positions', 'lam_s',
                 'min_delay'):
        assert getattr(spec, name) == getattr(core, name), name


def test_readme_parameter_tables_are_the_specs() -> None:
    """The README's tables are generated (python -m lfd_ros.nodes.params --write README.md)."""
    readme = (ROOT / 'README.md').read_text()
    assert params.replace_section(readme, params.markdown()) == readme, (
        'README.md parameter tables drifted from the specs: run '
        'python -m lfd_ros.nodes.params --write README.md')
    assert params.main(['--check', str(ROOT / 'README.md')]) == 0


def test_markdown_check_reports_a_drift(tmp_path: Path) -> None:
    readme = (ROOT / 'README.md').read_text()
    stale = tmp_path / 'README.md'
    stale.write_text(readme.replace('| `real_time_factor` |', '| `rtf` |'))
    assert params.main(['--check', str(stale)]) == 1
    assert params.main(['--write', str(stale)]) == 0
    assert stale.read_text() == readme


# --------------------------------------------------------------------------------- rclpy
@pytest.fixture
def context() -> Any:
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _node(context: Any, **overrides: Any) -> Any:
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    return Node('params_test', context=context, start_parameter_services=False,
                parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_declare_validates_overrides_and_changes(context: Any) -> None:
    from rclpy.parameter import Parameter

    node = _node(context, gain=2.0, names=['a', 'b'])
    applied: list[tuple[float, frozenset[str]]] = []

    def hook(new: DemoParams, changed: frozenset[str]) -> str | None:
        if new.gain == 7.0:
            return 'seven is refused by the hook'
        applied.append((new.gain, changed))
        return None

    try:
        p = params.declare(node, DemoParams, on_change=hook)
        assert p.gain == 2.0 and p.names == ('a', 'b') and p.rate == 100.0
        desc = node.describe_parameter('rate')
        assert desc.read_only and desc.description == 'a rate'
        assert desc.floating_point_range[0].from_value == 0.0
        assert math.isinf(desc.floating_point_range[0].to_value)
        assert 'one of' in node.describe_parameter('mode').additional_constraints
        assert node.describe_parameter('count').integer_range[0].to_value == 10
        ok = node.set_parameters([Parameter('gain', value=0.5)])[0]
        assert ok.successful and applied == [(0.5, frozenset({'gain'}))]
        refused = node.set_parameters([Parameter('gain', value=7.0)])[0]
        assert not refused.successful and refused.reason == 'seven is refused by the hook'
        assert node.get_parameter('gain').value == 0.5
        read_only = node.set_parameters([Parameter('rate', value=50.0)])[0]
        assert not read_only.successful and 'read-only' in read_only.reason
    finally:
        node.destroy_node()


def test_undeclared_overrides_are_named(context: Any) -> None:
    node = _node(context, rate=50.0, rtae=2.0)
    try:
        params.declare(node, DemoParams, on_change=lambda *_: None)
        assert params.undeclared_overrides(node) == ['rtae']
    finally:
        node.destroy_node()


def test_declare_refuses_a_bad_override_and_a_spec_without_hook(context: Any) -> None:
    node = _node(context, count=0)
    try:
        with pytest.raises(ParameterError, match=r"^parameter 'count': expected a value in "
                                                 r'\[1, 10\], got 0$'):
            params.declare(node, DemoParams, on_change=lambda *_: None)
        with pytest.raises(TypeError, match='on_change'):
            params.declare(node, DemoParams)
    finally:
        node.destroy_node()


# ----------------------------------------------------------------------- node processes
def test_a_running_node_describes_refuses_and_accepts_over_dds(start_node: Any,
                                                               ros_node: Any) -> None:
    """SetParameters / DescribeParameters on sim_bridge as ``ros2 param`` calls them."""
    import rclpy
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    from lfd_ros.client import call

    bridge = start_node('lfd_ros.nodes.sim_bridge', '--ros-args', '-r',
                        '__node:=params_bridge', '-p', 'real_time_factor:=1.0')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    set_cli = node.create_client(SetParameters, '/params_bridge/set_parameters')
    describe = node.create_client(DescribeParameters, '/params_bridge/describe_parameters')
    get = node.create_client(GetParameters, '/params_bridge/get_parameters')
    wait_for(lambda: set_cli.service_is_ready() and describe.service_is_ready()
             and get.service_is_ready() or not bridge.alive(), 45, step=spin,
             what='the parameter services of sim_bridge')
    assert bridge.alive(), bridge.output()

    def set_double(name: str, value: float) -> Any:
        req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        return call(node, set_cli, req).results[0]

    reply = call(node, describe, DescribeParameters.Request(names=['rate', 'real_time_factor',
                                                                   'limit_policy']))
    rate, rtf, policy = reply.descriptors
    assert rate.read_only and rate.description == 'state publishing rate'
    assert rate.floating_point_range[0].from_value == 0.0 and '> 0 Hz' in (
        rate.additional_constraints)
    assert not rtf.read_only and rtf.floating_point_range[0].from_value == 0.0
    assert "'refuse', 'clip'" in policy.additional_constraints

    read_only = set_double('rate', 100.0)
    assert not read_only.successful and 'read-only' in read_only.reason
    negative = set_double('real_time_factor', -1.0)
    assert not negative.successful and 'real_time_factor' in negative.reason
    assert set_double('real_time_factor', 2.0).successful
    values = call(node, get, GetParameters.Request(names=['real_time_factor', 'rate'])).values
    assert [v.double_value for v in values] == [2.0, 500.0]
    assert 'real-time factor 2' in bridge.output()      # applied by the node's hook


@pytest.mark.parametrize(('module', 'name', 'arg', 'expected'), [
    ('recorder', 'recorder', 'take_period:=0.9',
     "recorder: invalid configuration: parameter 'take_period': expected a value in "
     '(0, 0.5] s, got 0.9'),
    ('segmenter', 'segmenter', 'detector:=nope',
     "segmenter: invalid configuration: parameter 'detector': expected one of 'bocpd', "
     "'bocpdms', got 'nope'"),
])
def test_a_bad_start_up_value_exits_2_with_one_line(module: str, name: str, arg: str,
                                                    expected: str) -> None:
    out = subprocess.run([sys.executable, '-m', f'lfd_ros.nodes.{module}', '--ros-args',
                          '-p', arg], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 2, out
    assert out.stderr.strip().splitlines() == [expected], out.stderr


def test_fields_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        SimBridgeParams().rate = 1.0  # type: ignore[misc]
