"""The parameter spec of every node (:mod:`lfd_ros.nodes.params`), one small module each.

No rclpy here: the specs are validated and documented without ROS (the README's tables,
``python -m lfd_ros.nodes.params --markdown``).
"""

from __future__ import annotations

from lfd_ros.nodes.params import NodeParams
from lfd_ros.nodes.specs.feature_scorer import FeatureScorerParams
from lfd_ros.nodes.specs.monitor import MonitorParams
from lfd_ros.nodes.specs.recorder import RecorderParams
from lfd_ros.nodes.specs.segmenter import SegmenterParams
from lfd_ros.nodes.specs.sim_bridge import SimBridgeParams
from lfd_ros.nodes.specs.skill_server import SkillServerParams
from lfd_ros.nodes.specs.teleop_demonstrator import TeleopDemonstratorParams
from lfd_ros.nodes.specs.teleop_device import TeleopDeviceParams

#: node name -> its parameter spec (the README's order)
NODE_SPECS: dict[str, type[NodeParams]] = {
    'sim_bridge': SimBridgeParams,
    'teleop_demonstrator': TeleopDemonstratorParams,
    'lfd_teleop_device': TeleopDeviceParams,
    'recorder': RecorderParams,
    'feature_scorer': FeatureScorerParams,
    'segmenter': SegmenterParams,
    'skill_server': SkillServerParams,
    'lfd_monitor': MonitorParams,
}

__all__ = ['NODE_SPECS', 'FeatureScorerParams', 'MonitorParams', 'RecorderParams',
           'SegmenterParams', 'SimBridgeParams', 'SkillServerParams',
           'TeleopDemonstratorParams', 'TeleopDeviceParams']
