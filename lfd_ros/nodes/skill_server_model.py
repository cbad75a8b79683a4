"""The robot the skill server plans for: its config, kinematic model, planners and safety limits.

ROS-free. The model and limits come from a URDF (the ``robot_description`` parameter or
``/robot_description``) or the robot config's own model; :meth:`RobotModel.use_urdf` replaces
them at run time. Every plan is checked against the config's ``safety`` workspace box and
``max_hand_speed`` (:mod:`lfd_ros.core.safety`), and by the planner for self-collision with the
collision geometry of the same URDF or MJCF (:mod:`lfd_ros.core.self_collision`,
``safety.self_collision_margin``).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lfd_ros.core import validation as val
from lfd_ros.core.skills.planner import SkillPlan, TaskPlanner
from lfd_ros.nodes.errors import ParameterError


class RobotModel:
    """Robot config ``robot`` (a name or a YAML path; JVRC1 from ``jvrc1_dir`` when given, as
    in the simulation), planning for ``hand`` (''; the robot's grasping hand) at ``dt`` s, on
    the model of ``urdf`` ('': the config's)."""

    def __init__(self, robot: str, *, hand: str, urdf: str, dt: float,
                 jvrc1_dir: str = '') -> None:
        from lfd_ros.core.safety import SafetyLimits
        from lfd_ros.sim.description import robot_kinematics
        from lfd_ros.sim.robots import load_robot
        self.robot = load_robot(robot, jvrc1_dir=jvrc1_dir or None)
        self.safety = SafetyLimits.from_config(self.robot.safety)
        self.hand = hand or self.robot.grasp_hand
        if self.hand not in self.robot.arms:
            raise ParameterError(f"parameter 'hand': expected one of the robot's arms "
                                 f'{sorted(self.robot.arms)}, got {self.hand!r}')
        self.dt = dt
        self._lock = threading.Lock()
        self._urdf = urdf or None
        self.kin = robot_kinematics(self.robot, urdf=self._urdf)
        self.planner = self._planner(self.kin, self.hand, self._urdf)
        self._planners: dict[tuple[str, int], TaskPlanner] = {}

    def _planner(self, kin: Any, hand: str, urdf: str | None) -> TaskPlanner:
        from lfd_ros.sim.description import robot_planner
        planner: TaskPlanner = robot_planner(self.robot, kin, hand, urdf=urdf, dt=self.dt)
        return planner

    def use_urdf(self, urdf: str) -> int:
        """Plan with the model and limits of ``urdf`` from now on; its joint count.

        Raises:
            LfdError, ValueError: a URDF that does not fit the robot (the model stays).
        """
        from lfd_ros.sim.description import robot_kinematics
        kin = robot_kinematics(self.robot, urdf=urdf)
        planner = self._planner(kin, self.hand, urdf)
        with self._lock:
            self.kin, self.planner, self._urdf = kin, planner, urdf
        return int(kin.nq)

    def planner_for(self, hand: str) -> TaskPlanner:
        """The planner of ``hand`` (the hand the learned skills drive; the ``hand`` parameter
        only names the default).

        Raises:
            RequestError: the robot has no such arm.
        """
        with self._lock:
            base = self.planner
        if not hand or hand == base.hand:
            return base
        if hand not in self.robot.arms:
            raise val.RequestError(f'the skills drive the {hand} hand; the robot '
                                   f'{self.robot.name} has {sorted(self.robot.arms)}')
        key = (hand, id(base.kin))
        if key not in self._planners:
            self._planners[key] = self._planner(base.kin, hand, self._urdf)
        return self._planners[key]

    def configuration(self, state: Mapping[str, float]) -> np.ndarray:
        """The configuration (model joint order) of the measured joint positions ``state``;
        the robot's home for joints not (yet) measured."""
        q = np.zeros(len(self.kin.joint_names))
        for i, n in enumerate(self.kin.joint_names):
            q[i] = state.get(n, self.robot.home.get(n, 0.0))
        return q

    def hold_point(self, q: np.ndarray, joints: Sequence[str] | None = None
                   ) -> tuple[list[str], np.ndarray]:
        """The joints (``joints``, default the planner's hand's) and their positions in ``q``:
        the one point that holds the arm where it is."""
        names = list(joints or self.planner.joints)
        return names, q[self.kin.joint_indices(names)]

    def trajectory(self, plan: SkillPlan, *, include_gripper: bool
                   ) -> tuple[list[str], np.ndarray, np.ndarray]:
        """The joint names, positions and velocities of ``plan``; with ``include_gripper``,
        the hand's gripper joint too (its opening from the plan's gripper command)."""
        names = list(plan.joints.joint_names)
        q, qd = plan.joints.q, plan.joints.qd
        hand = plan.skill.hand or self.hand
        if include_gripper and hand in self.robot.grippers:
            g = self.robot.grippers[hand]
            opening = g.open + (g.closed - g.open) * plan.gripper
            names.append(g.joint)
            q = np.column_stack([q, opening])
            qd = np.column_stack([qd, np.gradient(opening, plan.joints.t) if len(opening) > 2
                                  else np.zeros(len(opening))])
        return names, q, qd

    def check_safety(self, plans: Sequence[SkillPlan]) -> None:
        """The robot config's workspace box and max hand speed, on every plan.

        Raises:
            SafetyError: a plan leaves the box or moves the hand too fast.
        """
        from lfd_ros.core.safety import check_plan
        for pl in plans:
            check_plan(pl.t, pl.poses, self.safety, f'skill {pl.skill.name!r}')

    def check_plan_size(self, durations: Sequence[float], dt: float, what: str) -> None:
        """Refuse a plan of more than SAMPLES_MAX samples before it is computed."""
        settle = float(getattr(self.planner, 'settle', 0.0) or 0.0)
        val.check_samples(sum(d + settle for d in durations), dt, what)
