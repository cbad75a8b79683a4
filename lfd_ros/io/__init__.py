"""lfd_ros.io."""
