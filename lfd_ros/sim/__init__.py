"""lfd_ros.sim."""
