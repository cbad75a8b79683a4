"""lfd_ros.nodes."""
