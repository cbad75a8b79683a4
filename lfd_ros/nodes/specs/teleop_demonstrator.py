"""The parameters of ``teleop_demonstrator``."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.nodes.params import NON_NEGATIVE, POSITIVE, NodeParams, Range, param

#: ``lfd_ros.sim.continuous_operator.STYLES`` (a test keeps them equal)
STYLES = ('scripted', 'continuous')
RECORDER_MODES = ('auto', 'always', 'never')


@dataclass(frozen=True)
class TeleopDemonstratorParams(NodeParams):
    """The scripted teleoperator (on simulation time)."""

    robot: str = param('default', "the robot config ('default', 'jvrc1', or a YAML path)")
    jvrc1_dir: str = param('', "a jvrc_mj_description checkout ('': $JVRC1_DIR or "
                                '../shared/robots)')
    count: int = param(9, 'how many demonstrations', range=Range(1))
    seed: int = param(0, 'seed of the configurations and the variation')
    random: bool = param(False, 'seeded random configurations (false: the 3 x 3 grid)')
    task: str = param('stick_grasp', 'a task of lfd_ros.sim.tasks (its scene, ranges, '
                                     'teleoperator, success); any other name: a recording name '
                                     'for the stick grasp')
    rate: float = param(100.0, 'teleoperation rate', unit='Hz', range=POSITIVE)
    recorder: str = param('auto', 'record each demonstration: auto (when a recorder serves), '
                                  'always, never', choices=RECORDER_MODES)
    recorder_wait: float = param(3.0, 'wall time to discover the recorder', unit='s',
                                 range=NON_NEGATIVE)
    settle: float = param(0.3, 'simulation time after each reset before moving', unit='s',
                          range=NON_NEGATIVE)
    after: float = param(0.5, 'simulation time after the task is done, before the outcome '
                              'is judged and the recorder stopped', unit='s',
                         range=NON_NEGATIVE)
    notes: str = param('', "notes stored in each bag's metadata")
    variation: bool = param(True, 'human-like variation of the paths and timing')
    style: str = param('scripted', 'scripted (phase by phase) or continuous (person-like)',
                       choices=STYLES)
    as_person: bool = param(False, 'record as a person would: no task parameters, no '
                                   '/lfd/demo_phase, an empty outcome (phases on the '
                                   'lfd-outcome line only)')
