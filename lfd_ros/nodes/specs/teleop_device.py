"""The parameters of ``lfd_teleop_device``."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.nodes.params import POSITIVE, NodeParams, param
from lfd_ros.nodes.specs._checks import XYZ, xyz_or_placeholder
from lfd_ros.topics import HANDS


@dataclass(frozen=True)
class TeleopDeviceParams(NodeParams):
    """A gamepad, SpaceMouse or Twist source drives a hand (an input topic '': off)."""

    hand: str = param('right', 'the hand driven', choices=HANDS)
    robot: str = param('default', "the robot config ('default', 'jvrc1', or a YAML path)")
    jvrc1_dir: str = param('', "a jvrc_mj_description checkout ('': $JVRC1_DIR or "
                                '../shared/robots)')
    mapping: str = param('', "the Joy mapping, a YAML file ('': the built-in Xbox-pad "
                              'layout, config/teleop_gamepad.yaml)')
    joy_topic: str = param('/joy', 'sensor_msgs/Joy input')
    twist_topic: str = param('/spacenav/twist', 'geometry_msgs/Twist input (m/s, rad/s)')
    twist_stamped_topic: str = param('', "geometry_msgs/TwistStamped input (e.g. MoveIt "
                                         "Servo's ~/delta_twist_cmds)")
    twist_scale_linear: float = param(1.0, "scale of a Twist input's linear velocity")
    twist_scale_angular: float = param(1.0, "scale of a Twist input's angular velocity")
    max_linear: float = param(0.3, "the hand's speed limit", unit='m/s', range=POSITIVE)
    max_yaw_rate: float = param(1.5, "the hand's yaw rate limit", unit='rad/s',
                                range=POSITIVE)
    rate: float = param(100.0, 'target rate while a command is live', unit='Hz',
                        range=POSITIVE)
    timeout: float = param(0.25, 'device silence that stops the hand', unit='s',
                           range=POSITIVE)
    task: str = param('teleop', 'the task name of the recordings started by the record '
                                'button')
    workspace_lower: tuple[float, ...] = param([0.0], "lower corner of the hand's workspace",
                                               check=xyz_or_placeholder, expect=XYZ)
    workspace_upper: tuple[float, ...] = param([0.0], "upper corner of the hand's workspace",
                                               check=xyz_or_placeholder, expect=XYZ)
