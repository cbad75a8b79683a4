"""SimWorld physics: gravity compensation holds a pose, PD tracks a step, divergence is caught."""

from __future__ import annotations

import numpy as np
import pytest

from lfd_ros.sim.errors import PhysicsError, SceneError
from lfd_ros.sim.world import SimWorld


@pytest.fixture(scope='module')
def world() -> SimWorld:
    return SimWorld('default')


def test_gravity_compensation_holds_a_pose(world: SimWorld) -> None:
    arm = world.robot.arms['right']
    q = world.home()
    idx = [world.joint_names.index(j) for j in arm]
    q[idx] = [-0.6, -0.3, 0.2, -1.2, 0.3, 0.4, -0.2]      # arm out in front, against gravity
    world.reset(q=q)
    world.step(2000)
    _, pos, vel, eff = world.joint_state()
    assert np.max(np.abs(pos[idx] - q[idx])) < 1e-3
    assert np.max(np.abs(vel[idx])) < 1e-2
    assert np.max(np.abs(eff[idx])) > 1.0      # the motors do carry the arm's weight


def test_without_gravity_compensation_the_arm_sags() -> None:
    """The reference the previous test is measured against: PD alone leaves a steady error."""
    w = SimWorld('default')
    arm = w.robot.arms['right']
    idx = [w.joint_names.index(j) for j in arm]
    q = w.home()
    q[idx] = [-0.6, -0.3, 0.2, -1.2, 0.3, 0.4, -0.2]
    w.reset(q=q)
    w.physics.model.opt.gravity[:] = 0.0   # bias forces = gravity-free ...
    bias_free = w.physics.data.qfrc_bias.copy()
    w.physics.model.opt.gravity[:] = (0.0, 0.0, -9.81)
    w._kp = w._kp * 0.05                   # weak PD to make the sag visible
    import mujoco
    d = w.physics.data
    for _ in range(1500):                   # PD without gravity compensation
        qq, qd = d.qpos[w._act_qadr], d.qvel[w._act_dadr]
        d.ctrl[w._act_ids] = w._kp * (w.q_cmd[w._act] - qq) - w._kd * qd
        mujoco.mj_step(w.physics.model, d)
    assert np.max(np.abs(d.qpos[w._qadr][idx] - q[idx])) > 5e-3
    assert bias_free.shape == d.qfrc_bias.shape


def test_pd_tracks_a_step(world: SimWorld) -> None:
    world.reset()
    joint = 'R_ELBOW_P'
    i = world.joint_names.index(joint)
    start = world.joint_state()[1][i]
    world.set_joint_targets({joint: start - 0.5})
    errors = []
    for _ in range(100):
        world.step(10)
        errors.append(abs(world.joint_state()[1][i] - (start - 0.5)))
    assert errors[0] > 0.1                   # it takes time ...
    assert errors[-1] < 2e-3                 # ... and gets there (within 1 s)
    assert max(errors[50:]) < 0.02           # without sustained oscillation


def test_gripper_opens_and_closes(world: SimWorld) -> None:
    world.reset()
    world.set_gripper('right', 1.0)
    world.step(1500)
    closed = world.gripper('right').opening
    world.set_gripper('right', 0.0)
    world.step(1500)
    opened = world.gripper('right').opening
    assert closed < 0.005 < 0.08 < opened


def test_divergence_is_a_physics_error(world: SimWorld) -> None:
    world.reset()
    world.physics.data.qvel[world._dadr[2]] = 1e6
    with pytest.raises(PhysicsError, match='diverged'):
        world.step(1)
    world.physics.reset()
    world.reset()
    world.step(10)   # usable again


def test_bad_reset_pose_is_rejected(world: SimWorld) -> None:
    with pytest.raises(SceneError, match='off the table'):
        world.reset(object_pose=[3.0, 0.0, 1.1, 1, 0, 0, 0])
    with pytest.raises(SceneError, match='7 finite values'):
        world.reset(object_pose=[0.3, 0.0])


def test_gripper_command_after_a_gripper_trajectory(world: SimWorld) -> None:
    """A trajectory may drive the gripper joint; a later teleop command takes it back."""
    from lfd_ros.sim.trajectory import JointTrajectory
    world.reset()
    world.set_trajectory(JointTrajectory(('R_GRIPPER',), (0.3,), ((0.02,),)))
    world.step(500)
    assert world.physics.qpos('R_GRIPPER') == pytest.approx(0.02, abs=1e-3)
    world.set_gripper('right', 1.0)
    world.step(1000)
    assert world.gripper('right').opening < 0.005
    assert np.all(np.isfinite(world.q_cmd))


def test_halt_stops_a_running_trajectory_from_the_next_control_step() -> None:
    """The emergency stop's effect in the world: one control step (1 ms) after halt() the
    commands no longer follow the trajectory; the arm comes to rest near where it was."""
    from lfd_ros.sim.trajectory import JointTrajectory
    from lfd_ros.sim.world import SimWorld
    w = SimWorld('default')
    j = w.actuated.index('R_ELBOW_P')
    q0 = float(w.actuated_positions()[j])
    w.set_trajectory(JointTrajectory(('R_ELBOW_P',), (2.0,), ((q0 + 1.0,),)))
    w.step(500)                                   # 0.5 s: moving at 0.5 rad/s
    moving = float(w.actuated_positions()[j])
    assert moving > q0 + 0.15
    w.halt()
    cmd = w.q_cmd.copy()
    w.step(1)                                     # one control period
    assert not w.trajectory.active
    np.testing.assert_array_equal(w.q_cmd, cmd)   # the command holds from the first step on
    w.step(1500)                                  # 1.5 s: the trajectory would have gone on
    assert abs(float(w.actuated_positions()[j]) - moving) < 0.05
    assert abs(float(w.physics.data.qvel[w._act_dadr[j]])) < 0.05


def test_hold_trajectory_holds_its_joints_and_keeps_the_grip() -> None:
    """A trajectory whose sender is gone (node faults): its arm joints held where they are
    measured, its gripper joint at its command, the other commands untouched; nothing to hold
    without a trajectory."""
    from lfd_ros.sim.trajectory import JointTrajectory
    w = SimWorld('default')
    assert w.hold_trajectory() == []
    j = w.actuated.index('R_ELBOW_P')
    grip = w.joint_names.index(w.robot.grippers['right'].joint)
    left = w.joint_names.index('L_ELBOW_P')
    q0 = float(w.actuated_positions()[j])
    w.set_trajectory(JointTrajectory(('R_ELBOW_P', 'R_GRIPPER'), (2.0,),
                                     ((q0 + 1.0, 0.01),)))
    w.step(500)
    moving = float(w.actuated_positions()[j])
    assert moving > q0 + 0.15
    grip_cmd, left_cmd = float(w.q_cmd[grip]), float(w.q_cmd[left])
    assert w.hold_trajectory() == ['R_ELBOW_P', 'R_GRIPPER']
    assert not w.trajectory.active
    assert w.q_cmd[w._act[j]] == pytest.approx(moving)       # measured, not the command
    assert float(w.q_cmd[grip]) == grip_cmd and float(w.q_cmd[left]) == left_cmd
    w.step(1500)          # the trajectory would have gone on for 1.5 s more
    assert abs(float(w.actuated_positions()[j]) - moving) < 0.02
    assert w.hold_trajectory() == []
