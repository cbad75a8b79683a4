"""The stick-grasp task (its definition lives in :mod:`lfd_ros.sim.task`, the scene's default
object in :mod:`lfd_ros.sim.scene` and its teleoperator in :mod:`lfd_ros.sim.demonstrator`):
grasp the upright stick from the side, lift it >= 5 cm, set it down standing within 3 cm of the
goal and release it."""

from __future__ import annotations

from lfd_ros.sim.demonstrator import StickGraspDemonstrator
from lfd_ros.sim.task import PHASES, ConfigRanges, OutcomeMonitor

NAME = 'stick_grasp'
SCENE: dict[str, object] = {}
RANGES = ConfigRanges()
Demonstrator = StickGraspDemonstrator
Monitor = OutcomeMonitor
__all__ = ['NAME', 'PHASES', 'SCENE', 'RANGES', 'Demonstrator', 'Monitor']
