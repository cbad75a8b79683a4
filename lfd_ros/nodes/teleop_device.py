"""``lfd_teleop_device``: a gamepad, SpaceMouse or any Twist source drives a hand of the robot.

Thin: the mapping, integration, workspace clamping and deadman are
:mod:`lfd_ros.core.teleop_input`. Inputs (each off when its topic parameter is empty):

- ``joy_topic`` (default ``/joy``): ``sensor_msgs/Joy``, mapped by the YAML file ``mapping``
  (teleop_twist_joy style: axes, scales, deadman ``enable_button``, gripper/record/discard
  buttons; empty: the built-in Xbox-pad layout, the same as
  ``config/teleop_gamepad.yaml``);
- ``twist_topic`` (default ``/spacenav/twist``): ``geometry_msgs/Twist`` in m/s and rad/s;
- ``twist_stamped_topic`` (default empty; MoveIt Servo's ``~/delta_twist_cmds``):
  ``geometry_msgs/TwistStamped``.

Output: ``PoseStamped`` targets on ``/lfd/teleop/<hand>_hand/target``, published in the device
message's own callback (a new command reaches the simulation without waiting for a timer) and at
``rate`` Hz while a command is live (the held command integrated by the elapsed time; the timer is
off while the hand is idle); each target leads the integrated pose by one command period
(:class:`lfd_ros.core.teleop_input.TargetIntegrator`), so the first target of a motion already
moves the hand. ``Float64`` on ``/lfd/teleop/<hand>_hand/gripper``. The record button calls
``/lfd/recorder/start`` / ``stop``, the discard button deletes the last stopped recording. A
released deadman or a device silent for ``timeout`` s stops the hand. The hand's teleoperation
(integrator, publishers, recorder calls, the hand pose read when a motion starts) is
:class:`lfd_ros.nodes.teleop_hand.HandTeleop`.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import Joy

from lfd_ros.core.teleop_input import JoyMapping, Workspace, twist_command
from lfd_ros.errors import LfdError
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.specs.teleop_device import TeleopDeviceParams
from lfd_ros.nodes.teleop_hand import HandTeleop, scene_workspace


class TeleopDeviceNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('teleop_device', **kwargs)
        self.params = p = params.declare(self, TeleopDeviceParams)
        ws = scene_workspace(p.robot, p.jvrc1_dir or None, p.hand)
        lo, hi = p.workspace_lower, p.workspace_upper
        if len(lo) == 3 or len(hi) == 3:
            ws = Workspace(lo if len(lo) == 3 else ws.lower,
                           hi if len(hi) == 3 else ws.upper,
                           ws.center, ws.radius, ws.keep_out)
        self.mapping = JoyMapping.load(p.mapping) if p.mapping else JoyMapping()
        self.teleop = HandTeleop(self, p.hand, ws, rate=p.rate, timeout=p.timeout)
        self.teleop.task = p.task
        self.teleop.log_answers = True
        self.twist_args = {'scale_linear': p.twist_scale_linear,
                           'scale_angular': p.twist_scale_angular,
                           'max_linear': p.max_linear, 'max_yaw_rate': p.max_yaw_rate}
        inputs = []
        if p.joy_topic:
            self.create_subscription(Joy, p.joy_topic, self.joy_callback, 10)
            inputs.append(f'Joy on {p.joy_topic}')
        if p.twist_topic:
            self.create_subscription(Twist, p.twist_topic, lambda m: self.twist_callback(m), 10)
            inputs.append(f'Twist on {p.twist_topic}')
        if p.twist_stamped_topic:
            self.create_subscription(TwistStamped, p.twist_stamped_topic,
                                     self.twist_stamped_callback, 10)
            inputs.append(f'TwistStamped on {p.twist_stamped_topic}')
        self.get_logger().info(f'{self.teleop.hand} hand from {", ".join(inputs) or "nothing"}; '
                               f'workspace {ws.lower} .. {ws.upper}')

    def destroy_node(self) -> None:
        self.teleop.destroy()
        super().destroy_node()

    def joy_callback(self, msg: Joy) -> None:
        cmd, events = self.mapping.map(list(msg.axes), list(msg.buttons))
        self.teleop.command(cmd)
        if events.gripper_toggle:
            self.teleop.toggle_gripper()
        if events.record_toggle:
            self.teleop.message = ''
            self.teleop.toggle_recording()
            if self.teleop.message:          # refused at once (no recorder, one pending)
                self.get_logger().warning(self.teleop.message)
        if events.discard:
            self.teleop.discard_last()
            self.get_logger().info(self.teleop.message)

    def twist_stamped_callback(self, msg: TwistStamped) -> None:
        self.twist_callback(msg.twist)

    def twist_callback(self, twist: Twist) -> None:
        try:
            cmd = twist_command([twist.linear.x, twist.linear.y, twist.linear.z],
                                [twist.angular.x, twist.angular.y, twist.angular.z],
                                **self.twist_args)
        except LfdError as err:
            self.get_logger().warning(f'twist ignored: {err}')
            self.teleop.stop()
            return
        self.teleop.command(cmd)


COMPONENT = runtime.Component(TeleopDeviceNode, 'lfd_teleop_device')
main = COMPONENT.main


if __name__ == '__main__':
    main()
