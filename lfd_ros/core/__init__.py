"""lfd_ros.core."""
