"""lfd_ros: learning humanoid skills from teleoperated demonstrations, as a ROS 2 Jazzy graph."""

from lfd_ros.errors import LfdError

__version__ = '0.1.0'
__all__ = ['LfdError', '__version__']
