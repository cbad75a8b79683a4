"""Robot configs and scene composition: both robots load, gains match the model's joints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lfd_ros.sim import scene
from lfd_ros.sim.errors import RobotConfigError
from lfd_ros.sim.robots import available_robots, jvrc1_dir, load_robot
from lfd_ros.sim.world import SimWorld

needs_jvrc1 = pytest.mark.skipif(jvrc1_dir() is None, reason='JVRC1 model not found')


def test_default_robot_config() -> None:
    robot = load_robot('default')
    assert robot.arms['right'] == ['R_SHOULDER_P', 'R_SHOULDER_R', 'R_SHOULDER_Y', 'R_ELBOW_P',
                                   'R_ELBOW_Y', 'R_WRIST_R', 'R_WRIST_Y']
    assert robot.gripper_joint == {'right': 'R_GRIPPER', 'left': 'L_GRIPPER'}
    assert robot.mjcf_path.is_file() and robot.grasp_hand == 'right'
    model = scene.build_model(robot, scene.scene_config(robot))
    names = {model.sensor(i).name for i in range(model.nsensor)}
    assert {'RightHandForceSensor_fsensor', 'RightHandForceSensor_tsensor',
            'Accelerometer_gyro', 'Accelerometer_accelerometer'} <= names
    assert all(model.actuator(i).trntype == mujoco.mjtTrn.mjTRN_JOINT for i in range(model.nu))
    masses = model.body_mass[1:]
    assert np.all(masses >= 0) and 25 < model.body_subtreemass[model.body('PELVIS_S').id] < 60


def test_unknown_robot_lists_the_valid_ones() -> None:
    with pytest.raises(RobotConfigError, match='valid robots: default, jvrc1'):
        load_robot('nao')
    assert 'default' in available_robots()


@needs_jvrc1
def test_jvrc1_gains_follow_the_model_joint_order() -> None:
    world = SimWorld('jvrc1')
    assert len(world.joint_names) == 44
    gains = world.robot.gains
    # PDgains_sim.dat rows are in the model's joint order: legs, waist, neck, right arm +
    # fingers, left arm + fingers
    assert gains['R_HIP_P'] == (5000.0, 30.0) and gains['R_KNEE'] == (6000.0, 50.0)
    assert gains['WAIST_Y'] == (5000.0, 32.0) and gains['NECK_Y'] == (1000.0, 21.0)
    assert gains['R_SHOULDER_P'] == (1100.0, 70.0) and gains['R_ELBOW_P'] == (1200.0, 80.0)
    assert gains['R_WRIST_Y'] == (500.0, 24.0) and gains['R_UTHUMB'] == (501.0, 25.0)
    assert gains['L_LLITTLE'] == (501.0, 25.0) and gains['L_SHOULDER_P'] == (1100.0, 70.0)
    assert len(world.actuated) == 34


@needs_jvrc1
def test_jvrc1_is_read_in_place_with_a_fixed_base() -> None:
    robot = load_robot('jvrc1')
    assert robot.source_mjcf_path is not None
    assert str(robot.source_mjcf_path).startswith(str(jvrc1_dir()))
    # the grasp sites live in a derived file outside the repository, not in JVRC1's directory
    assert not str(robot.mjcf_path).startswith(str(jvrc1_dir()))
    model = scene.build_model(robot, scene.scene_config(robot))
    free = [model.joint(i).name for i in range(model.njnt)
            if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_FREE]
    assert free == [scene.STICK_JOINT]          # the pelvis is welded; only the stick is free


def test_floating_base_option() -> None:
    fixed = SimWorld(load_robot('default'))
    floating = SimWorld(load_robot('default', floating=True))
    fixed.step(300)
    floating.step(300)
    z_fixed = fixed.physics.body_pose('PELVIS_S')[0][2]
    z_float = floating.physics.body_pose('PELVIS_S')[0][2]
    assert z_fixed == pytest.approx(0.85)
    assert z_float < 0.84          # a free upper body falls: the base is not welded


@pytest.mark.parametrize('name', ['default', 'jvrc1_urdf',
                                  pytest.param('jvrc1', marks=needs_jvrc1)])
def test_kinematics_from_mjcf_path_matches_the_simulation(name: str) -> None:
    """Other stages build Kinematics from ``robot.mjcf_path``: same frames as the simulation."""
    from lfd_ros.core.kinematics import Kinematics
    robot = load_robot(name)
    kin = Kinematics.from_mjcf(str(robot.mjcf_path), ee_frames=dict(robot.ee_site),
                               base_pose=robot.base_pose)
    world = SimWorld(robot)
    q = world.joint_state()[1]
    for hand in robot.arms:
        pos, quat = kin.fk(q, hand)
        sim_pos, sim_quat = world.hand_pose(hand)
        np.testing.assert_allclose(pos, sim_pos, atol=1e-9)
        assert abs(abs(float(np.dot(quat, sim_quat))) - 1) < 1e-9
