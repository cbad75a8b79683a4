"""lfd_ros.sim: the MuJoCo simulation and the scripted teleoperator (no rclpy).

- :mod:`~lfd_ros.sim.robots`: robot configs (``robots/*.yaml``), ``load_robot``, ``jvrc1_dir``;
  the shipped default upper-body humanoid (``models/default_humanoid.xml``).
- :mod:`~lfd_ros.sim.scene`: the stick-grasp scene composed around any robot MJCF (MjSpec).
- :mod:`~lfd_ros.sim.physics`: a dm_control-style physics wrapper (named reads, PhysicsError).
- :mod:`~lfd_ros.sim.world`: robot + scene under PD + gravity compensation at 1 kHz, with
  :mod:`~lfd_ros.sim.trajectory` (JointTrajectoryController semantics) and
  :mod:`~lfd_ros.sim.teleop` (Cartesian targets by IK on :mod:`lfd_ros.core.kinematics`).
- :mod:`~lfd_ros.sim.task`: phases, configurations (3 x 3 grid, seeded random), success.
- :mod:`~lfd_ros.sim.episode`: the episode protocol (initialize, observe, outcome) and the one
  finger-contact rule, used by every runner of the task (in-process and over ROS).
- :mod:`~lfd_ros.sim.demonstrator`: the B-spline FSM teleoperator; :mod:`~lfd_ros.sim.runner`
  runs it headless in-process, and learned tasks through the core execution logic
  (:class:`~lfd_ros.sim.runner.SimRobot`); :mod:`~lfd_ros.sim.snapshots` renders PNG frames.

The ROS side is ``lfd_ros.nodes.sim_bridge`` and ``lfd_ros.nodes.teleop_demonstrator``;
``lfd demos`` starts them (and the recorder).
"""
