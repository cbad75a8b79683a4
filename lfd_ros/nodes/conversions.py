"""Message <-> numpy conversions for the nodes (the one module that does them).

Written against message attributes only, so the same functions work on rclpy messages and on the
rosbags message objects read from bags. Constructors take the message class to build, so this
module imports no ROS package either.
"""

from __future__ import annotations

import array
from typing import TYPE_CHECKING, Any

import numpy as np

from lfd_ros.nodes.errors import ConversionError

if TYPE_CHECKING:
    from lfd_ros.core.selection import TaskScoring

NS = 1_000_000_000


def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (or ``Duration``) -> integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def stamp_to_sec(stamp: Any) -> float:
    return stamp_to_ns(stamp) / NS


def ns_to_stamp(ns: int, cls: Any) -> Any:
    """Integer nanoseconds -> an instance of ``cls`` (Time or Duration)."""
    sec, nanosec = divmod(int(ns), NS)
    return cls(sec=sec, nanosec=nanosec)


def sec_to_stamp(seconds: float, cls: Any) -> Any:
    return ns_to_stamp(round(seconds * NS), cls)


def pose_to_array(pose: Any) -> np.ndarray:
    """``geometry_msgs/Pose`` -> ``[x, y, z, qw, qx, qy, qz]``."""
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=float)


def array_to_pose(values: Any, cls: Any) -> Any:
    """``[x, y, z, qw, qx, qy, qz]`` -> ``geometry_msgs/Pose`` (``cls`` is the Pose class)."""
    v = [float(x) for x in values]
    pose = cls()
    pose.position.x, pose.position.y, pose.position.z = v[0], v[1], v[2]
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = v[3:7]
    return pose


def array_to_pose_stamped(values: Any, stamp: Any, cls: Any, frame_id: str = 'world') -> Any:
    """``[x, y, z, qw, qx, qy, qz]`` at ``stamp`` (a ``builtin_interfaces/Time``) ->
    ``geometry_msgs/PoseStamped`` (``cls``) in ``frame_id``."""
    msg = cls()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose = array_to_pose(values, type(msg.pose))
    return msg


def time_reference(stamp_ns: int, ref_ns: int, source: str, cls: Any) -> Any:
    """``sensor_msgs/TimeReference`` (``cls``) stamped ``stamp_ns`` holding the time ``ref_ns``
    of ``source`` (integer nanoseconds both)."""
    msg = cls()
    msg.header.stamp = ns_to_stamp(stamp_ns, type(msg.header.stamp))
    msg.time_ref = ns_to_stamp(ref_ns, type(msg.time_ref))
    msg.source = source
    return msg


def rgb_image(rgb: np.ndarray, stamp: Any, frame_id: str, cls: Any) -> Any:
    """An ``(height, width, 3)`` uint8 RGB array -> ``sensor_msgs/Image`` (``cls``, rgb8)."""
    msg = cls(height=rgb.shape[0], width=rgb.shape[1], encoding='rgb8', is_bigendian=0,
              step=rgb.shape[1] * 3)
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.data = array.array('B', rgb.tobytes())
    return msg


def jpeg_image(jpeg: bytes, stamp: Any, frame_id: str, cls: Any) -> Any:
    """JPEG bytes -> ``sensor_msgs/CompressedImage`` (``cls``)."""
    msg = cls(format='jpeg')
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.data = array.array('B', jpeg)
    return msg


def camera_info(width: int, height: int, k: Any, p: Any, frame_id: str, cls: Any) -> Any:
    """A distortion-free pinhole camera -> ``sensor_msgs/CameraInfo`` (``cls``): the 3x3
    intrinsics ``k`` and 3x4 projection ``p`` (row-major, 9 and 12 values)."""
    msg = cls(width=width, height=height, distortion_model='plumb_bob', d=[0.0] * 5, k=k,
              r=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], p=p)
    msg.header.frame_id = frame_id
    return msg


def task_parameters(object_pose: Any, goal_pose: Any, cls: Any) -> Any:
    """The object and goal poses (``[x, y, z, qw, qx, qy, qz]`` each) ->
    ``lfd_msgs/TaskParameters`` (``cls``)."""
    msg = cls()
    msg.object_pose = array_to_pose(object_pose, type(msg.object_pose))
    msg.goal_pose = array_to_pose(goal_pose, type(msg.goal_pose))
    return msg


def demo_phase(demo_id: str, index: int, phase: str, stamp: Any, cls: Any) -> Any:
    """``lfd_msgs/DemoPhase`` (``cls``): demonstration ``demo_id`` enters phase number
    ``index`` named ``phase`` at ``stamp``."""
    msg = cls(demo_id=demo_id, index=int(index), phase=phase)
    msg.header.stamp = stamp
    return msg


def demo_outcome(demo_id: str, outcome: dict[str, Any], parameters: Any, stamp: Any,
                 cls: Any) -> Any:
    """``lfd_msgs/DemoOutcome`` (``cls``) of a scripted demonstration: ``outcome`` holds
    ``success``, ``message``, ``max_lift`` and ``place_error``; ``parameters`` is its
    ``lfd_msgs/TaskParameters``."""
    msg = cls()
    msg.header.stamp = stamp
    msg.demo_id = demo_id
    msg.success = bool(outcome['success'])
    msg.message = str(outcome['message'])
    msg.parameters = parameters
    msg.max_lift = float(outcome['max_lift'])
    msg.place_error = float(outcome['place_error'])
    return msg


def feature_scores(result: TaskScoring, cls: Any) -> list[Any]:
    """Every feature's ``lfd_msgs/FeatureScore`` (``cls``), best first."""
    s, chosen = result.scores, set(result.selection.features)
    out = []
    for k in s.ranking():
        name = s.feature_names[k]
        out.append(cls(name=name, correlation=float(s.correlation[k]),
                       dtw_distance=float(s.distance_normalized[k]),
                       weighted_score=float(s.weighted[k]), p_value=float(s.p_value[k]),
                       constant=bool(s.constant[k]), selected=name in chosen))
    return out


def feature_selection(result: TaskScoring, task: str, stamp: Any, cls: Any,
                      score_cls: Any) -> Any:
    """The selection of ``result`` for ``task`` -> ``lfd_msgs/FeatureSelection`` (``cls``),
    with every feature's score (``score_cls``)."""
    sel = result.selection
    msg = cls()
    msg.header.stamp = stamp
    msg.task = task
    msg.method = sel.method
    msg.threshold = float(sel.threshold)
    msg.features = list(sel.features)
    msg.scores = feature_scores(result, score_cls)
    return msg


def vector3_to_array(vec: Any) -> np.ndarray:
    return np.array([vec.x, vec.y, vec.z], dtype=float)


def joint_state_to_arrays(msg: Any) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """``sensor_msgs/JointState`` -> names, positions, velocities, efforts (NaN where absent)."""
    names = list(msg.name)
    n = len(names)

    def column(values: Any) -> np.ndarray:
        arr = np.asarray(values, dtype=float)
        return arr if arr.shape == (n,) else np.full(n, np.nan)

    return names, column(msg.position), column(msg.velocity), column(msg.effort)


def joint_trajectory_points(msg: Any) -> tuple[list[str], list[float], list[list[float]],
                                               list[list[float]], list[list[float]]]:
    """``trajectory_msgs/JointTrajectory`` -> names, point times (s), positions, velocities,
    accelerations (per point; empty lists where a point gives none). No validation here."""
    times = [stamp_to_sec(p.time_from_start) for p in msg.points]
    pos = [[float(v) for v in p.positions] for p in msg.points]
    vel = [[float(v) for v in p.velocities] for p in msg.points]
    acc = [[float(v) for v in p.accelerations] for p in msg.points]
    return list(msg.joint_names), times, pos, vel, acc


def arrays_to_joint_trajectory(names: Any, t: Any, q: Any, qd: Any, cls: Any, point_cls: Any,
                               duration_cls: Any) -> Any:
    """Names, times (s from start, (n,)), positions and velocities ((n, k)) ->
    ``trajectory_msgs/JointTrajectory`` (``header.stamp`` 0: start now)."""
    msg = cls()
    msg.joint_names = [str(n) for n in names]
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    for k, tk in enumerate(np.asarray(t, dtype=float)):
        point = point_cls()
        point.positions = [float(v) for v in q[k]]
        point.velocities = [float(v) for v in qd[k]]
        point.time_from_start = sec_to_stamp(float(tk), duration_cls)
        msg.points.append(point)
    return msg


def poses_to_path(poses: Any, t: Any, start_ns: int, frame_id: str, cls: Any,
                  pose_stamped_cls: Any, pose_cls: Any, time_cls: Any) -> Any:
    """Poses ``(n, 7)`` at times ``t`` (s after ``start_ns``) -> ``nav_msgs/Path``."""
    msg = cls()
    msg.header.frame_id = frame_id
    msg.header.stamp = ns_to_stamp(start_ns, time_cls)
    for pose, tk in zip(np.asarray(poses, dtype=float), np.asarray(t, dtype=float), strict=False):
        ps = pose_stamped_cls()
        ps.header.frame_id = frame_id
        ps.header.stamp = ns_to_stamp(start_ns + round(float(tk) * NS), time_cls)
        ps.pose = array_to_pose(pose, pose_cls)
        msg.poses.append(ps)
    return msg


def diagnostic_status(name: str, level: int, message: str, values: dict[str, Any],
                      cls: Any, key_value_cls: Any, hardware_id: str = 'lfd_ros') -> Any:
    """One ``diagnostic_msgs/DiagnosticStatus`` (levels in :mod:`lfd_ros.health`); the values
    become its ``KeyValue`` list, as strings."""
    return cls(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
               values=[key_value_cls(key=str(k), value=str(v)) for k, v in values.items()])


def import_message(msgtype: str) -> Any:
    """The message class of ``pkg/msg/Type`` (as the graph names types), imported by name.

    Raises:
        ConversionError: ``msgtype`` is not ``pkg/kind/Type`` (a ``ValueError`` too).
        ModuleNotFoundError, AttributeError: no such interface package or type.
    """
    import importlib
    parts = msgtype.split('/')
    if len(parts) != 3:
        msg = f'message type {msgtype!r}: expected "pkg/msg/Type"'
        raise ConversionError(msg)
    return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])


# ------------------------------------------------------------------------ the monitor's messages
# (lfd_monitor: /lfd/graph_status, /lfd/health and /diagnostics; the levels and rate checks are
# lfd_ros.health's)
if TYPE_CHECKING:
    from lfd_ros.health import RateReport

_NAN = float('nan')


def node_status(node: str, state: str, message: str, cls: Any, *, version: str = '') -> Any:
    """``lfd_msgs/NodeStatus`` (``cls``) of node ``node``: ``state`` 'ok', 'warn' or 'error'."""
    return cls(node=node, version=version, state=state, message=message)


def topic_rate(report: RateReport, cls: Any, time_cls: Any) -> Any:
    """A rate check's report -> ``lfd_msgs/TopicRate`` (``cls``; ``checked`` a ``time_cls``,
    0 and the age NaN when never measured, the rate NaN when never measured)."""
    return cls(topic=report.topic, expected_hz=float(report.expected),
               achieved_hz=_NAN if report.rate is None else float(report.rate),
               state=report.state, message=report.message,
               checked=ns_to_stamp(report.checked_ns or 0, time_cls),
               age=_NAN if report.age is None else float(report.age),
               publishers=max(0, int(report.publishers)))


def graph_status(stamp: Any, version: str, rmw: str, distro: str, nodes: list[Any],
                 topics: list[Any], cls: Any) -> Any:
    """``lfd_msgs/GraphStatus`` (``cls``) at ``stamp`` with its NodeStatus and TopicRate
    lists."""
    msg = cls(version=version, rmw_implementation=rmw, distro=distro, nodes=list(nodes),
              topics=list(topics))
    msg.header.stamp = stamp
    return msg


def health_reply(status: Any, response: Any) -> Any:
    """Fill a ``GetHealth`` response from a GraphStatus: success when no node is in error
    (a topic's problem is named in the message, not a failure: a graph may run without its
    sensors, e.g. before the robot driver starts)."""
    response.status = status
    bad = [n.node for n in status.nodes if n.state == 'error']
    topics = [f'{t.topic}: {t.message}' for t in status.topics if t.state != 'ok']
    response.success = not bad
    response.message = 'all nodes ok' if not bad else f'nodes in error: {", ".join(bad)}'
    if topics:
        response.message += '; topics: ' + '; '.join(topics)
    return response


def node_diagnostic(status: Any, cls: Any, key_value_cls: Any) -> Any:
    """A NodeStatus -> its ``diagnostic_msgs/DiagnosticStatus`` ``lfd_ros/nodes/<node>``."""
    from lfd_ros import health
    return diagnostic_status(f'lfd_ros/nodes/{status.node}',
                             health.LEVEL_OF_STATE.get(status.state, health.ERROR),
                             status.message, {'state': status.state, 'version': status.version},
                             cls, key_value_cls)


def topic_diagnostic(report: RateReport, cls: Any, key_value_cls: Any) -> Any:
    """A rate check's report -> its DiagnosticStatus ``lfd_ros/topics<topic>``: the achieved
    rate of the last window, when it ended (``checked_at``, s of the monitor's clock) and its
    age (``''`` where never measured)."""
    values: dict[str, Any] = {
        'expected_hz': report.expected,
        'achieved_hz': '' if report.rate is None else round(report.rate, 2),
        'checked_at': '' if report.checked_ns is None else f'{report.checked_ns / NS:.3f}',
        'age_s': '' if report.age is None else round(report.age, 1),
        'window_s': round(report.window, 3),
        'publishers': report.publishers}
    return diagnostic_status(f'lfd_ros/topics{report.topic}', report.level, report.message,
                             values, cls, key_value_cls)


def recorder_diagnostic(rec: Any, cls: Any, key_value_cls: Any) -> Any:
    """An ``lfd_msgs/RecorderStatus`` -> the DiagnosticStatus ``lfd_ros/recorder``: recording
    or idle, messages, losses per topic (``lost <topic>``), the last error."""
    from lfd_ros import health
    level, message = health.recorder_level(bool(rec.recording), int(rec.dropped), rec.error)
    values: dict[str, Any] = {'recording': rec.recording, 'bag': rec.bag_path,
                              'messages': rec.messages, 'dropped': rec.dropped,
                              'duration_s': round(rec.duration, 3)}
    values.update({f'lost {t}': n for t, n in zip(rec.lost_topics, rec.lost_counts,
                                                 strict=False)})
    return diagnostic_status('lfd_ros/recorder', level, message, values, cls, key_value_cls)


def diagnostic_array(stamp: Any, statuses: list[Any], cls: Any) -> Any:
    """``diagnostic_msgs/DiagnosticArray`` (``cls``) at ``stamp``."""
    msg = cls(status=list(statuses))
    msg.header.stamp = stamp
    return msg
