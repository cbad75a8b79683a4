# Gamepad -> hand teleoperation (lfd_teleop_device mapping:=...), teleop_twist_joy style.
# These are the node's built-in defaults (JoyMapping()).
# Layout of an Xbox-type pad under the ROS `joy` driver (joy_linux / joy_node):
# axes 0/1 left stick (left +, up +), 3/4 right stick; buttons 0 A, 4 LB, 6 Back, 7 Start.
require_enable_button: true
enable_button: 4             # LB: deadman, hold to move
axis_linear: {x: 1, y: 0, z: 4}    # left stick up = forward (+x), left = +y; right stick up = +z
scale_linear: {x: 0.1, y: 0.1, z: 0.1}       # m/s at full deflection
axis_angular: {yaw: 3}       # right stick left = +yaw
scale_angular: {yaw: 0.8}    # rad/s
deadzone: 0.05
gripper_button: 0            # A: open / close
record_button: 7             # Start: start / stop recording
discard_button: 6            # Back: discard the last recording
