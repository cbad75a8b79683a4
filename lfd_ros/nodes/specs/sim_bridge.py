"""The parameters of ``sim_bridge`` (with its head camera's, :mod:`lfd_ros.nodes.head_camera`)."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.nodes.params import NON_NEGATIVE, POSITIVE, NodeParams, Range, node_names, param
from lfd_ros.nodes.specs._checks import POSE7, pose7_or_placeholder

#: ``lfd_ros.sim.trajectory.LIMIT_POLICIES`` (a test keeps them equal)
LIMIT_POLICIES = ('refuse', 'clip')
#: '' (the stick scene) and ``lfd_ros.sim.tasks.TASK_NAMES`` (a test keeps them equal)
TASKS = ('', 'stick_grasp', 'box_push')


@dataclass(frozen=True)
class SimBridgeParams(NodeParams):
    """MuJoCo simulation of the robot; also ``constraints.goal_time`` and
    ``constraints.<joint>.goal`` (JTC's goal constraints, s and rad or m, 0: not checked) per
    actuated joint of the model.
    """

    robot: str = param('default', "the robot config ('default', 'jvrc1', or a YAML path)")
    task: str = param('', "a task of lfd_ros.sim.tasks: its scene ('': the stick grasp's)",
                      choices=TASKS)
    jvrc1_dir: str = param('', "a jvrc_mj_description checkout ('': $JVRC1_DIR or "
                                '../shared/robots)')
    floating: bool = param(False, 'a floating base (false: the pelvis is fixed)')
    rate: float = param(500.0, 'state publishing rate', unit='Hz', range=POSITIVE)
    real_time_factor: float = param(1.0, 'pacing of the 1 kHz physics against the wall clock '
                                         '(0: as fast as possible)', range=NON_NEGATIVE,
                                    read_only=False)
    object_pose: tuple[float, ...] = param([0.0], 'the object pose at start and reset',
                                           check=pose7_or_placeholder, expect=POSE7)
    goal_pose: tuple[float, ...] = param([0.0], 'the goal pose at start and reset',
                                         check=pose7_or_placeholder, expect=POSE7)
    ready: bool = param(False, 'start with the grasping arm in its ready configuration')
    duration: float = param(0.0, 'stop (exit 0) after this much simulation time (0: never)',
                            unit='s', range=NON_NEGATIVE)
    max_velocity: float = param(200.0, 'faster joints count as divergence (the world resets)',
                                unit='rad/s', range=POSITIVE)
    snapshot_dir: str = param('', "save PNG frames there (headless GL; '': off)")
    snapshot_period: float = param(0.1, 'simulation time between frames', unit='s',
                                   range=POSITIVE)
    history_depth: int = param(5000, "state publishers' history (samples)", range=Range(1))
    listen_period: float = param(0.05, 'wall time between checks for subscribers', unit='s',
                                 range=POSITIVE)
    clock_rate: float = param(100.0, '/clock rate (at most the state rate)', unit='Hz',
                              range=POSITIVE)
    perception_rate: float = param(100.0, 'rate of the object and goal poses (at most the '
                                   'state rate): what a vision system gives a real robot',
                                   unit='Hz', range=POSITIVE)
    throttle_rate: float = param(100.0, "rate of each 500 Hz state topic's throttled copy "
                                 '<topic>_throttle, for the consumers that need no more (the '
                                 "segmenter's 100 Hz); 0: none; at most the state rate",
                                 unit='Hz', range=NON_NEGATIVE)
    viewer: bool = param(False, "MuJoCo's interactive viewer (needs a display)")
    limit_policy: str = param('refuse', 'trajectory targets beyond the joint limits: refused '
                                        'or clipped', choices=LIMIT_POLICIES)
    trajectory_senders: tuple[str, ...] = param(['skill_server'], 'nodes whose death (their '
                                                'heartbeat lost) stops the trajectory they '
                                                'sent: the arm holds',
                                                check=node_names, expect='ROS node names')
    sender_grace: float = param(0.5, 'how long a lost heartbeat may take to come back before '
                                     'the arm holds', unit='s', range=NON_NEGATIVE)
    camera_rate: float = param(0.0, 'head camera rate in simulation time (0: off)', unit='Hz',
                               range=NON_NEGATIVE)
    camera_width: int = param(320, 'head camera image width', unit='px', range=Range(1, 4096))
    camera_height: int = param(240, 'head camera image height', unit='px',
                               range=Range(1, 4096))
    camera_fovy: float = param(70.0, 'head camera vertical field of view', unit='deg',
                               range=Range(0.0, 180.0, low_open=True, high_open=True))
    camera_jpeg_quality: int = param(80, 'JPEG quality of the compressed image',
                                     range=Range(1, 100))
