"""Teleop input core: Joy mapping, Twist commands, integration, workspace clamping, deadman."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lfd_ros.core.teleop_input import (
    GripperToggle,
    JoyMapping,
    TargetIntegrator,
    TeleopError,
    VelocityCommand,
    Workspace,
    default_workspace,
    twist_command,
    yaw_quat,
)

BOX = Workspace((0.0, -0.5, 1.0), (0.8, 0.5, 1.6))
Q0 = np.array([1.0, 0.0, 0.0, 0.0])


def _integrator(**kw: float) -> TargetIntegrator:
    it = TargetIntegrator(BOX, **kw)
    it.measured([0.4, 0.0, 1.2], Q0)
    return it


def test_integrates_velocity_at_the_command_rate() -> None:
    it = _integrator()
    it.command(VelocityCommand((0.1, -0.05, 0.02), 0.5), 0.0)
    first = it.tick(0.0)
    assert first is not None
    np.testing.assert_allclose(first.position, [0.4, 0.0, 1.2])
    t = 0.0
    for _ in range(20):               # 100 Hz for 0.2 s, the device speaking each tick
        t += 0.01
        it.command(VelocityCommand((0.1, -0.05, 0.02), 0.5), t)
        out = it.tick(t)
    assert out is not None
    np.testing.assert_allclose(out.position, [0.4 + 0.02, -0.01, 1.2 + 0.004], atol=1e-9)
    np.testing.assert_allclose(out.quat_wxyz, yaw_quat(0.1), atol=1e-9)


def test_deadman_release_stops_and_idles() -> None:
    it = _integrator()
    it.command(VelocityCommand((0.2, 0.0, 0.0)), 0.0)
    it.tick(0.0)
    it.command(VelocityCommand((0.2, 0.0, 0.0)), 0.05)
    moving = it.tick(0.05)
    assert moving is not None and moving.position[0] > 0.4
    it.command(VelocityCommand((0.2, 0.0, 0.0), enabled=False), 0.06)
    last = it.tick(0.06)              # one last target where it stopped: held until 0.06
    assert last is not None
    np.testing.assert_allclose(last.position, moving.position + [0.2 * 0.01, 0.0, 0.0])
    for t in (0.07, 0.5, 2.0):
        assert it.tick(t) is None


def test_silent_device_stops_after_timeout() -> None:
    it = _integrator(timeout=0.1)
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.0)
    t, xs = 0.0, []
    while t < 1.0:
        out = it.tick(t)
        if out is not None:
            xs.append(out.position[0])
        t += 0.01
    # moved only while the command was fresh (<= timeout), then nothing more
    assert max(xs) == pytest.approx(0.4 + 0.1 * 0.1, abs=0.0015)
    assert it.tick(1.5) is None


def test_clamped_to_the_workspace() -> None:
    ws = Workspace((0.0, -0.5, 1.0), (0.8, 0.5, 1.6), center=(0.0, -0.2, 1.3), radius=0.6)
    it = TargetIntegrator(ws, max_step=0.05)
    it.measured([0.4, 0.0, 1.2], Q0)
    t = 0.0
    for _ in range(400):
        it.command(VelocityCommand((0.3, 0.0, -0.3)), t)
        out = it.tick(t)
        assert out is not None and ws.contains(out.position)
        t += 0.01
    assert out.position[2] == pytest.approx(1.0, abs=0.005)     # pushed down onto the floor
    assert np.linalg.norm(out.position - ws.center) == pytest.approx(0.6, abs=1e-6)


def test_resumes_from_last_target_or_from_measured_pose() -> None:
    it = _integrator()
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.0)
    it.tick(0.0)
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.05)
    a = it.tick(0.05)
    it.stop()
    it.tick(0.06)
    it.measured([0.4049, 0.0, 1.2], Q0)          # the hand lags a little: go on from the target
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.1)
    b = it.tick(0.1)
    assert b is not None and a is not None
    np.testing.assert_allclose(b.position, a.position)
    it.stop()
    it.tick(0.11)
    it.measured([0.2, 0.3, 1.3], Q0)             # moved far (a reset): start from the hand
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.2)
    c = it.tick(0.2)
    assert c is not None
    np.testing.assert_allclose(c.position, [0.2, 0.3, 1.3])


def test_each_sample_is_held_until_the_next_whatever_the_tick_spacing() -> None:
    # a sample integrates the previous one up to its own time (zero-order hold); irregular
    # ticks in between change nothing
    it = _integrator()
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.0)
    it.tick(0.0)
    for t in (0.003, 0.011, 0.0125, 0.02):
        it.tick(t)
    it.command(VelocityCommand((-0.3, 0.0, 0.0)), 0.03)   # reversed at 0.03
    at_reversal = it.tick(0.03)
    it.tick(0.037)
    out = it.tick(0.04)
    assert at_reversal is not None and out is not None
    np.testing.assert_allclose(at_reversal.position[0], 0.4 + 0.1 * 0.03, atol=1e-12)
    np.testing.assert_allclose(out.position[0], 0.4 + 0.1 * 0.03 - 0.3 * 0.01, atol=1e-12)


def test_the_target_leads_by_one_period_and_stops_without_lead() -> None:
    it = _integrator(lead=0.01)
    it.command(VelocityCommand((0.1, 0.0, 0.0), 0.5), 0.0)
    first = it.tick(0.0)              # at the sample itself: already moves the hand
    assert first is not None
    np.testing.assert_allclose(first.position, [0.4 + 0.1 * 0.01, 0.0, 1.2], atol=1e-12)
    np.testing.assert_allclose(first.quat_wxyz, yaw_quat(0.5 * 0.01), atol=1e-12)
    mid = it.tick(0.05)
    assert mid is not None
    np.testing.assert_allclose(mid.position[0], 0.4 + 0.1 * 0.06, atol=1e-12)
    it.stop(0.08)                     # stopped at 0.08: exactly where the command took it
    last = it.tick(0.09)
    assert last is not None and not it.active
    np.testing.assert_allclose(last.position[0], 0.4 + 0.1 * 0.08, atol=1e-12)
    np.testing.assert_allclose(last.quat_wxyz, yaw_quat(0.5 * 0.08), atol=1e-12)
    assert it.tick(0.1) is None
    with pytest.raises(TeleopError, match='lead'):
        TargetIntegrator(BOX, timeout=0.1, lead=0.2)


def test_no_target_before_the_hand_pose_is_known() -> None:
    it = TargetIntegrator(BOX)
    it.command(VelocityCommand((0.1, 0.0, 0.0)), 0.0)
    assert it.tick(0.0) is None


def test_joy_mapping_from_yaml(tmp_path: Path) -> None:
    path = tmp_path / 'pad.yaml'
    path.write_text('require_enable_button: true\nenable_button: 5\n'
                    'axis_linear: {x: 1, y: 0}\nscale_linear: {x: 0.2, y: 0.1}\n'
                    'axis_angular: {yaw: 2}\nscale_angular: {yaw: 1.0}\ndeadzone: 0.1\n'
                    'gripper_button: 0\nrecord_button: 1\ndiscard_button: null\n')
    m = JoyMapping.load(path)
    buttons = [0] * 8
    cmd, ev = m.map([0.5, -1.0, 0.05, 0.0], buttons)
    assert not cmd.enabled
    buttons[5] = 1
    cmd, ev = m.map([0.5, -1.0, 0.05, 0.0], buttons)
    assert cmd.enabled
    assert cmd.linear == pytest.approx((-0.2, 0.05, 0.0))
    assert cmd.yaw_rate == 0.0                    # inside the deadzone
    assert not ev.gripper_toggle
    buttons[0] = 1
    _, ev = m.map([0.0] * 4, buttons)
    assert ev.gripper_toggle                      # rising edge only
    _, ev = m.map([0.0] * 4, buttons)
    assert not ev.gripper_toggle
    buttons[0] = 0
    m.map([0.0] * 4, buttons)
    buttons[0] = 1
    assert m.map([0.0] * 4, buttons)[1].gripper_toggle


def test_joy_mapping_errors(tmp_path: Path) -> None:
    with pytest.raises(TeleopError, match='unknown keys'):
        JoyMapping.from_dict({'axis_linaer': {'x': 1}})
    with pytest.raises(TeleopError, match='valid'):
        JoyMapping.from_dict({'axis_linear': {'w': 1}})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('[1, 2]')
    with pytest.raises(TeleopError, match='expected a mapping'):
        JoyMapping.load(bad)
    with pytest.raises(TeleopError, match='cannot read'):
        JoyMapping.load(tmp_path / 'missing.yaml')


def test_shipped_mappings_load() -> None:
    root = Path(__file__).resolve().parents[2] / 'config'
    found = sorted(root.glob('teleop_*.yaml'))
    assert found
    for path in found:
        JoyMapping.load(path)


def test_twist_command_limits() -> None:
    cmd = twist_command([1.0, 0.0, 0.0], [0.0, 0.0, 5.0], max_linear=0.3, max_yaw_rate=1.0)
    assert cmd.linear == pytest.approx((0.3, 0.0, 0.0))
    assert cmd.yaw_rate == 1.0
    with pytest.raises(TeleopError, match='finite'):
        twist_command([float('nan'), 0, 0], [0, 0, 0])


def test_workspace_validation_and_default() -> None:
    with pytest.raises(TeleopError, match='lower < upper'):
        Workspace((0, 0, 1), (1, 1, 1))
    ws = default_workspace(1.0, (0.45, -0.05), (0.3, 0.45), (0.0, -0.2, 1.3), 0.7)
    assert ws.contains([0.4, -0.2, 1.2]) and ws.contains([0.08, -0.39, 0.77])
    assert not ws.contains([0.4, -0.2, 0.9])


def test_gripper_toggle() -> None:
    g = GripperToggle()
    assert g.value == 0.0 and g.toggle() == 1.0 and g.toggle() == 0.0


def test_the_table_is_kept_out() -> None:
    ws = default_workspace(1.0, (0.45, -0.05), (0.3, 0.45))
    # under the table's near edge, pushed forward: stops at the edge, not inside
    it = TargetIntegrator(ws)
    it.measured([0.08, -0.3, 0.8], Q0)
    t = 0.0
    for _ in range(100):
        it.command(VelocityCommand((0.2, 0.0, 0.0)), t)
        out = it.tick(t)
        t += 0.01
    assert out is not None and out.position[0] == pytest.approx(0.13, abs=1e-9)
    # above the table, pushed down: stops at the clearance over its top
    it = TargetIntegrator(ws)
    it.measured([0.4, -0.1, 1.2], Q0)
    for _ in range(200):
        it.command(VelocityCommand((0.0, 0.0, -0.2)), t)
        out = it.tick(t)
        t += 0.01
    assert out is not None and out.position[2] == pytest.approx(1.02)
    assert ws.contains(out.position) and not ws.contains([0.4, -0.1, 0.99])
