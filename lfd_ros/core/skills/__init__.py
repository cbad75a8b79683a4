"""Skills: segments of demonstrations learned as DMPs, tasks, generalization, recognition.

Modules: :mod:`.task_parameters` (task parameters perceived from the object poses),
:mod:`.segments` (matching segments across demonstrations through DTW),
:mod:`.task` (Skill, Task), :mod:`.learning` (demonstrations -> Task), :mod:`.frames` (poses,
task frames), :mod:`.generalize` (task-frame goals, locally weighted regression of weights),
:mod:`.recognition` (DTW nearest-neighbour task recognition), :mod:`.joint_plan`
(Cartesian path -> joint trajectory within limits).
"""

from lfd_ros.core.skills.errors import SkillError, UnreachableError
from lfd_ros.core.skills.task import Skill, Task

__all__ = ['Skill', 'SkillError', 'Task', 'UnreachableError']
