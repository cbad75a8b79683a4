"""A robot's kinematic model and limits, from its URDF (``/robot_description``) or its MJCF.

The simulation and the skill server plan with the same
:class:`~lfd_ros.core.kinematics.Kinematics`:
built from the robot's URDF text when one is given (a real robot's ``/robot_description``, as
``robot_state_publisher`` publishes it), else from the MJCF the simulation loads; either way the
joint limits are the URDF's ``<limit>`` when the robot has a URDF (the config says which kinds).
The robot config adds what a URDF does not name: the hands' arm joints and end-effector sites
(``extra_sites`` become frames of the URDF model).
"""

from __future__ import annotations

from lfd_ros.core.kinematics import Kinematics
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

