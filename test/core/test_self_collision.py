"""Self-collision distances of an arm (lfd_ros.core.self_collision) on JVRC1's geometry.

Known answers: JVRC1's right arm bent into its waist (a retreat's end near the body's midline)
penetrates it, the home pose clears the body, the URDF's collision meshes and
jvrc_mj_description's MJCF geoms agree, and a contact between two clear samples is found.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from conftest import jvrc1_dir, needs_jvrc1

from lfd_ros.core.self_collision import from_mjcf, from_urdf

#: the right arm bent into the waist: the hand at (0.15, 0.05, 1.0) m, 5 cm left of the midline
#: (MuJoCo's mj_geomDistance on the converted model: R_ELBOW_P_S 24.8 mm into WAIST_Y_S)
ARM_IN_WAIST = (0.403, 0.175, 0.517, -1.455, -0.054, 0.3, -0.039)
ARM = ('R_SHOULDER_P', 'R_SHOULDER_R', 'R_SHOULDER_Y', 'R_ELBOW_P', 'R_ELBOW_Y', 'R_WRIST_R',
       'R_WRIST_Y')


@pytest.fixture(scope='module')
def jvrc1():  # type: ignore[no-untyped-def]
    from lfd_ros.sim.description import robot_kinematics
    from lfd_ros.sim.robots import load_robot
    robot = load_robot('jvrc1_urdf')
    kin = robot_kinematics(robot)
    home = np.array([robot.home.get(n, 0.0) for n in kin.joint_names])
    sc = from_urdf(robot.robot_description() or '', joint_names=kin.joint_names,
                   joints=list(ARM), q_home=home)
    assert sc is not None
    bad = home.copy()
    bad[kin.joint_indices(list(ARM))] = ARM_IN_WAIST
    return robot, kin, home, bad, sc


def test_the_elbow_in_the_waist_is_found_and_home_is_clear(jvrc1) -> None:  # type: ignore
    _, _, home, bad, sc = jvrc1
    d, a, b = sc.distance(bad)
    assert (a, b) == ('R_ELBOW_P_S', 'WAIST_Y_S')
    assert d == pytest.approx(-0.0248, abs=1e-3)      # MuJoCo: -24.8 mm
    assert [sc.distance(bad)[0] for _ in range(3)] == [d] * 3   # the same every call
    d_home, a, b = sc.distance(home)
    assert d_home == pytest.approx(0.0437, abs=1e-3)   # the upper arm 43.7 mm from the chest
    assert (a, b) == ('R_SHOULDER_Y_S', 'WAIST_R_S')
    # the shoulder's first link sits in the chest it is mounted on: adjacent, not checked
    assert ('R_SHOULDER_P_S', 'WAIST_R_S') not in sc.pair_distances(home)


def test_a_path_into_the_waist_is_refused_at_its_first_sample_within_the_margin(
        jvrc1) -> None:  # type: ignore
    _, kin, home, bad, sc = jvrc1
    idx = kin.joint_indices(list(ARM))
    s = np.linspace(0.0, 1.0, 51)[:, None]
    path = (1 - s) * home[idx] + s * bad[idx]
    t = np.linspace(0.0, 1.0, 51)
    hit = sc.check_path(path, q_start=home, t=t, margin=0.01)
    assert hit is not None
    assert hit.link_a.startswith('R_ELBOW') and hit.link_b in ('PELVIS_S', 'WAIST_Y_S')
    assert 0.0 <= hit.distance < 0.01 and hit.sample < 50
    full = home.copy()
    full[idx] = path[hit.sample - 1]
    assert sc.distance(full)[0] >= 0.01                 # the sample before was clear
    assert f'{hit.link_a} and {hit.link_b} come' in hit.describe()
    assert sc.check_path(path[:1], q_start=home, t=t[:1], margin=0.01) is None


def test_a_contact_between_two_clear_samples_is_found(jvrc1) -> None:  # type: ignore
    """Two samples clear of the body by more than the margin, the straight joint path between
    them through the waist: the bound between samples (module docstring) bisects it."""
    _, kin, home, bad, sc = jvrc1
    idx = kin.joint_indices(list(ARM))
    v = np.array([-0.98, -0.031, -0.161, 0.111, 0.0, 0.0, 0.0])   # mostly R_SHOULDER_P
    qa, qb = bad.copy(), bad.copy()
    qa[idx] += 1.4 * v                                  # the arm raised forward
    qb[idx] -= 0.8 * v                                  # and swung back: bad lies between
    assert sc.distance(qa)[0] > 0.015 and sc.distance(qb)[0] > 0.015
    hit = sc.check_path(np.array([qa[idx], qb[idx]]), q_start=home, t=[0.0, 0.1], margin=0.01)
    assert hit is not None and hit.sample == 0 and hit.distance < 0.01


def test_a_start_within_the_margin_may_leave_but_not_come_closer(jvrc1) -> None:  # type: ignore
    _, kin, home, bad, sc = jvrc1
    idx = kin.joint_indices(list(ARM))
    s = np.linspace(0.0, 1.0, 21)[:, None]
    t = np.linspace(0.0, 1.0, 21)
    away = bad.copy()
    away[idx[2]] -= 0.8                                  # R_SHOULDER_Y: the forearm out
    out = (1 - s) * bad[idx] + s * away[idx]             # from inside the waist out of it
    assert sc.check_path(out, q_start=bad, t=t, margin=0.01) is None
    deeper = bad.copy()
    deeper[idx[3]] -= 0.2                                # R_ELBOW_P bends further in
    back = (1 - s) * bad[idx] + s * deeper[idx]
    hit = sc.check_path(back, q_start=bad, t=t, margin=0.01)
    assert hit is not None and hit.link_a == 'R_ELBOW_P_S'
    assert hit.distance < hit.threshold < 0.0           # deeper than it started


@needs_jvrc1
def test_jvrc_mj_description_geoms_agree_with_the_urdf_meshes(jvrc1) -> None:  # type: ignore
    """The checkout's MJCF (its convex collision meshes) and the package's URDF meshes give the
    same home clearance and both find the elbow in the waist."""
    robot, kin, home, bad, sc = jvrc1
    path = jvrc1_dir()
    assert path is not None
    mjcf = next(iter(sorted(path.glob('**/xml/jvrc1.xml'))))
    mj = from_mjcf(str(mjcf), joint_names=kin.joint_names, joints=list(ARM), q_home=home)
    assert mj is not None
    assert mj.distance(home)[0] == pytest.approx(sc.distance(home)[0], abs=1e-3)
    d, a, _ = mj.distance(bad)
    assert d < -0.01 and a == 'R_ELBOW_P_S'


def test_the_converted_mjcf_has_the_body_the_arms_collide_with(jvrc1) -> None:  # type: ignore
    """The MJCF converted from the package (self_contact links: torso, waist, pelvis, legs)."""
    from lfd_ros.sim.scene import robot_xml
    robot, kin, home, bad, sc = jvrc1
    mj = from_mjcf(robot_xml(robot), joint_names=kin.joint_names, joints=list(ARM),
                   q_home=home)
    assert mj is not None
    d, a, b = mj.distance(bad)
    assert d == pytest.approx(sc.distance(bad)[0], abs=1e-3) and b == 'WAIST_Y_S'


def test_a_model_without_collision_geometry_is_not_checked_and_says_so(
        caplog: pytest.LogCaptureFixture) -> None:
    urdf = ('<robot name="bare"><link name="a"/><joint name="j" type="revolute"><parent '
            'link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" '
            'velocity="1" effort="1"/></joint><link name="b"/></robot>')
    with caplog.at_level(logging.WARNING, logger='lfd_ros.core.self_collision'):
        assert from_urdf(urdf, joint_names=['j'], joints=['j'], q_home=[0.0]) is None
    assert 'not checked for self-collision' in caplog.text


def test_planner_says_whether_it_checks(jvrc1) -> None:  # type: ignore
    from lfd_ros.core.skills.planner import TaskPlanner
    robot, kin, home, bad, sc = jvrc1
    assert 'not checked' in TaskPlanner(kin, hand='right', joints=list(ARM)).self_collision_note
    checked = TaskPlanner(kin, hand='right', joints=list(ARM), self_collision=sc,
                          self_collision_margin=0.01)
    assert 'margin 10 mm' in checked.self_collision_note


def test_the_strided_check_finds_what_checking_every_sample_finds(jvrc1) -> None:  # type: ignore
    """Against the obvious reference (every sample, ``stride=1``): seeded random arm paths
    around the waist, the same first sample within the margin (or none)."""
    _, kin, home, bad, sc = jvrc1
    idx = kin.joint_indices(list(ARM))
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 201)
    found = 0
    for _ in range(12):
        a = home[idx] + rng.uniform(-0.3, 0.3, len(ARM))
        b = bad[idx] + rng.uniform(-0.6, 0.6, len(ARM))
        s = (0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, 201)))[:, None]
        path = np.clip((1 - s) * a + s * b, kin.lower[idx], kin.upper[idx])
        fast = sc.check_path(path, q_start=home, t=t, margin=0.01)
        slow = sc.check_path(path, q_start=home, t=t, margin=0.01, stride=1)
        assert (fast is None) == (slow is None)
        if fast is not None and slow is not None:
            found += 1
            assert (fast.sample, fast.link_a, fast.link_b) == (slow.sample, slow.link_a,
                                                               slow.link_b)
    assert 0 < found < 12


def test_a_pair_that_starts_within_the_margin_is_named_as_such(jvrc1) -> None:  # type: ignore
    _, kin, home, bad, sc = jvrc1
    idx = kin.joint_indices(list(ARM))
    deeper = bad.copy()
    deeper[idx[3]] -= 0.2
    s = np.linspace(0.0, 1.0, 11)[:, None]
    hit = sc.check_path((1 - s) * bad[idx] + s * deeper[idx], q_start=bad,
                        t=np.linspace(0.0, 1.0, 11), margin=0.01)
    assert hit is not None and hit.at_start is not None
    assert 'closer than the' in hit.describe() and 'they start at' in hit.describe()
