"""Which copy of a state topic a consumer subscribes to: the topic itself, or its throttled
copy ``<topic>_throttle`` (:func:`lfd_ros.topics.throttled`) when something publishes one.

``sim_bridge`` publishes the copies at ``throttle_rate`` (100 Hz by default); on a real robot,
``ros2 run topic_tools throttle messages /joint_states 100.0`` publishes
``/joint_states_throttle``. A consumer that needs no more than the copy's rate (the segmenter,
the teleoperation's pose readers) then costs the publisher a fraction of the full stream.
"""

from __future__ import annotations

import time
from typing import Any

from lfd_ros import topics


def source(node: Any, topic: str, prefer_throttled: bool = True, wait: float = 0.0) -> str:
    """The fully qualified topic ``node`` should subscribe to for ``topic``: its throttled
    copy when ``prefer_throttled`` and the graph has a publisher of it, else ``topic``.

    ``wait``: a node just created has not discovered the graph yet; up to ``wait`` s for a
    publisher of ``topic`` or of its copy to appear before deciding."""
    resolved = str(node.resolve_topic_name(topic))
    if not prefer_throttled:
        return resolved
    copy = topics.throttled(resolved)
    deadline = time.monotonic() + wait
    while True:
        if node.count_publishers(copy) > 0:
            return copy
        if node.count_publishers(resolved) > 0 or time.monotonic() >= deadline:
            return resolved
        time.sleep(0.02)
