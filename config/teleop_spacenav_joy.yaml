# SpaceMouse through spacenav's joy output (/spacenav/joy: axes x, y, z, rx, ry, rz in [-1, 1],
# buttons 0 left, 1 right). No deadman: the puck at rest or a silent device stops the hand.
require_enable_button: false
axis_linear: {x: 0, y: 1, z: 2}
scale_linear: {x: 0.15, y: 0.15, z: 0.15}
axis_angular: {yaw: 5}
scale_angular: {yaw: 1.0}
deadzone: 0.1
gripper_button: 0
record_button: 1
discard_button: null
