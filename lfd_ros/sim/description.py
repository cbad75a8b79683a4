"""A robot's kinematic model and limits, from its URDF (``/robot_description``) or its MJCF.

The simulation and the skill server plan with the same
:class:`~lfd_ros.core.kinematics.Kinematics`:
built from the robot's URDF text when one is given (a real robot's ``/robot_description``, as
``robot_state_publisher`` publishes it), else from the MJCF the simulation loads; either way the
joint limits are the URDF's ``<limit>`` when the robot has a URDF (the config says which kinds).
The robot config adds what a URDF does not name: the hands' arm joints and end-effector sites
(``extra_sites`` become frames of the URDF model). The planner's self-collision model
(:func:`robot_self_collision`) reads the collision geometry of the same source: the URDF's
``<collision>`` elements, or the MJCF's geoms.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfd_ros.core.kinematics import Kinematics
from lfd_ros.core.self_collision import SelfCollision, from_mjcf, from_urdf
from lfd_ros.sim.robots import RobotConfig
from lfd_ros.sim.scene import robot_xml

#: where a robot's URDF is published (std_msgs/String, transient local), as in ROS 2
ROBOT_DESCRIPTION_TOPIC = '/robot_description'


def robot_kinematics(robot: RobotConfig, *, urdf: str | None = None) -> Kinematics:
    """Kinematics of ``robot``: from ``urdf`` (text or path) if given, else from its MJCF."""
    if urdf is not None and urdf.strip():
        return Kinematics.from_urdf(
            urdf, ee_frames=dict(robot.ee_site), base_pose=robot.base_pose,
            extra_frames=[(s.name, s.body, s.pos) for s in robot.extra_sites])
    kin = Kinematics.from_mjcf(robot_xml(robot), ee_frames=dict(robot.ee_site),
                               base_pose=robot.base_pose)
    limits = robot.joint_limits()
    if limits:
        kin.with_limits(limits, kinds=robot.limit_kinds,
                        source=f'URDF ({", ".join(robot.limit_kinds)})')
    return kin



def robot_self_collision(robot: RobotConfig, kin: Kinematics, hand: str, *,
                         urdf: str | None = None) -> SelfCollision | None:
    """The self-collision model of ``hand``'s arm, from the geometry of the model ``kin`` was
    built from: ``urdf`` (text or path) if given, else the robot's MJCF; None (logged) when that
    model has no collision geometry."""
    home = np.array([robot.home.get(n, 0.0) for n in kin.joint_names])
    joints = list(robot.arms[hand])
    if urdf is not None and urdf.strip():
        from lfd_ros.core.limits import read_urdf
        return from_urdf(read_urdf(urdf), joint_names=kin.joint_names, joints=joints,
                         q_home=home)
    return from_mjcf(robot_xml(robot), joint_names=kin.joint_names, joints=joints, q_home=home)


def robot_planner(robot: RobotConfig, kin: Kinematics, hand: str, *, urdf: str | None = None,
                  dt: float = 0.01) -> Any:
    """A :class:`~lfd_ros.core.skills.planner.TaskPlanner` of ``hand`` checking self-collision
    with the margin of the robot config's ``safety`` section and the geometry of
    :func:`robot_self_collision`; a config without ``self_collision_margin`` is not checked (the
    planner's ``self_collision_note`` says so)."""
    from lfd_ros.core.safety import SafetyLimits
    from lfd_ros.core.skills.planner import TaskPlanner
    margin = SafetyLimits.from_config(robot.safety).self_collision_margin
    if margin is None:
        planner = TaskPlanner(kin, hand=hand, joints=robot.arms[hand], dt=dt)
        planner.self_collision_note = (f'robot {robot.name!r} sets no safety.'
                                       'self_collision_margin: plans are not checked for '
                                       'self-collision')
        return planner
    model = robot_self_collision(robot, kin, hand, urdf=urdf)
    return TaskPlanner(kin, hand=hand, joints=robot.arms[hand], dt=dt, self_collision=model,
                       self_collision_margin=margin)
