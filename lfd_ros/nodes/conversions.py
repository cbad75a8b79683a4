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


def reset_request(parameters: Any, cls: Any) -> Any:
    """``lfd_msgs/ResetSim`` request (``cls``): reset the scene to the task parameters
    ``parameters`` (``lfd_msgs/TaskParameters``), the simulation ready to run."""
    req = cls()
    req.parameters = parameters
    req.ready = True
    return req


def start_recording_request(cls: Any, *, task: str, demo_id: str, notes: str, robot: str,
                            parameters: Any = None) -> Any:
    """``lfd_msgs/StartRecording`` request (``cls``) of demonstration ``demo_id``; its task
    parameters (``lfd_msgs/TaskParameters``) unless None."""
    req = cls()
    req.task = task
    req.demo_id = demo_id
    req.notes = notes
    if parameters is not None:
        req.parameters = parameters
    req.robot = robot
    return req


def stop_recording_request(cls: Any, outcome: Any = None) -> Any:
    """``lfd_msgs/StopRecording`` request (``cls``) with the demonstration's outcome
    (``lfd_msgs/DemoOutcome``) unless None."""
    req = cls()
    if outcome is not None:
        req.outcome = outcome
    return req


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


def changepoint_event(det: Any, stamp_ns: int, latency_ns: int, features: Any, cls: Any,
                      duration_cls: Any, *, source: str = 'detector') -> Any:
    """A causal detection (:class:`lfd_ros.core.bocpd.recursion.Detection`) ->
    ``lfd_msgs/ChangepointEvent`` (``cls``) stamped ``stamp_ns`` (the changepoint sample's
    time), its detection latency ``latency_ns`` (negative: 0) a ``duration_cls``."""
    msg = cls()
    msg.source = source
    msg.header.stamp = ns_to_stamp(stamp_ns, type(msg.header.stamp))
    msg.sample_index = int(det.index)
    msg.probability = float(det.probability)
    msg.map_run_length = int(det.run_length)
    msg.features = list(features)
    msg.model = det.model
    msg.delay_samples = int(det.delay)
    msg.detection_latency = ns_to_stamp(max(latency_ns, 0), duration_cls)
    return msg


def offline_changepoint(index: int, rate: float, features: Any, cls: Any) -> Any:
    """A changepoint of the offline segmentation at sample ``index`` of a ``rate`` Hz stream ->
    ``lfd_msgs/ChangepointEvent`` (``cls``, source ``offline``, probability 1)."""
    msg = cls()
    msg.header.stamp = sec_to_stamp(index / rate, type(msg.header.stamp))
    msg.sample_index = int(index)
    msg.features = list(features)
    msg.probability = 1.0
    msg.source = 'offline'
    return msg


def segment(start: int, end: int, start_ns: int, end_ns: int, label: str, model: str,
            cls: Any) -> Any:
    """Samples ``start``..``end`` (times ``start_ns``, ``end_ns``) -> ``lfd_msgs/Segment``
    (``cls``)."""
    msg = cls()
    msg.start = ns_to_stamp(start_ns, type(msg.start))
    msg.end = ns_to_stamp(end_ns, type(msg.end))
    msg.start_index = int(start)
    msg.end_index = int(end)
    msg.label = label
    msg.model = model
    return msg


def segment_bag_response(result: Any, rate: float, cls: Any, changepoint_cls: Any,
                         segment_cls: Any) -> Any:
    """An offline segmentation (:class:`lfd_ros.core.bocpd.segmentation.SegmentationResult`)
    of a ``rate`` Hz stream -> ``lfd_msgs/SegmentBag`` response (``cls``): its changepoints
    and segments, and F1 and covering when the bag held phases."""
    response = cls()
    response.success = True
    response.message = (f'{len(result.changepoints)} changepoint(s) on '
                        f'{result.n_samples} samples, {len(result.features)} feature(s)')
    for c in result.changepoints:
        response.changepoints.append(offline_changepoint(c, rate, result.features,
                                                         changepoint_cls))
    for i, s in enumerate(result.segments):
        response.segments.append(segment(s.start, s.end, round(s.start / rate * 1e9),
                                         round(s.end / rate * 1e9), f'segment_{i}', s.model,
                                         segment_cls))
    response.has_ground_truth = result.f1 is not None
    response.f1 = float(result.f1 or 0.0)
    response.covering = float(result.covering or 0.0)
    return response


def recorder_status(writer: Any, stamp: Any, *, task: str, demo_id: str, error: str,
                    cls: Any) -> Any:
    """The state of a :class:`lfd_ros.io.recording.RecordingWriter` -> ``lfd_msgs/RecorderStatus``
    (``cls``); ``task`` and ``demo_id`` only while it records; ``error`` when the writer has
    none."""
    msg = cls()
    msg.header.stamp = stamp
    msg.recording = writer.recording
    msg.bag_path = str(writer.path or '')
    msg.task = task if writer.recording else ''
    msg.demo_id = demo_id if writer.recording else ''
    msg.messages = writer.message_count
    msg.dropped = writer.dropped
    msg.duration = writer.duration
    msg.error = writer.error or error
    lost = writer.lost
    msg.lost_topics = sorted(lost)
    msg.lost_counts = [lost[t] for t in msg.lost_topics]
    return msg


def stop_recording_response(summary: Any, cls: Any) -> Any:
    """A closed recording's summary (:meth:`lfd_ros.io.recording.RecordingWriter.stop`: path,
    error, per-topic counts, losses and published counts, duration, dropped) ->
    ``lfd_msgs/StopRecording`` response (``cls``)."""
    response = cls()
    response.success = not summary.error
    lost = sum(summary.lost.values())
    response.message = summary.error or (
        f'stopped; {sum(summary.counts.values())} messages, {lost} lost'
        + (f' ({", ".join(f"{t}: {n}" for t, n in sorted(summary.lost.items()) if n)})'
           if lost else ''))
    response.bag_path = str(summary.path)
    response.topics = sorted(summary.counts)
    response.message_counts = [summary.counts[t] for t in response.topics]
    response.duration = summary.duration
    response.dropped = summary.dropped
    response.lost_counts = [summary.lost.get(t, 0) for t in response.topics]
    response.published_counts = [summary.published.get(t, summary.counts[t])
                                 for t in response.topics]
    return response


def task_description(task: Any, cls: Any, skill_cls: Any) -> Any:
    """A learned task (:class:`lfd_ros.core.skills.task.Task`, or a library row whose skills
    are their ``meta()`` dicts) -> ``lfd_msgs/TaskDescription`` (``cls``) with a
    ``SkillDescription`` (``skill_cls``) per skill."""
    msg = cls(name=task.name, robot=task.robot, features=list(task.features),
              n_demonstrations=int(task.n_demonstrations))
    sec = float(task.learned_at)
    msg.learned_at = type(msg.learned_at)(sec=int(sec), nanosec=int((sec % 1) * 1e9))
    for s in task.skills:
        meta = s if isinstance(s, dict) else s.meta()
        msg.skills.append(skill_cls(
            name=meta['name'], task=meta['task'], index=int(meta['index']), space=meta['space'],
            dimensions=list(meta['dimensions']), frame=meta['frame'],
            n_basis=int(meta['n_basis']), duration=float(meta['duration']),
            gripper_start=float(meta['gripper_start']), gripper_end=float(meta['gripper_end']),
            n_demonstrations=int(task.n_demonstrations)))
    return msg


def pose_is_set(pose: Any) -> bool:
    """False for the default ``geometry_msgs/Pose`` (origin, identity or zero quaternion):
    "not given"."""
    q = pose.orientation
    at_origin = pose.position.x == pose.position.y == pose.position.z == 0.0
    return not (at_origin and q.x == q.y == q.z == 0.0 and q.w in (0.0, 1.0))


def execution_feedback(fb: Any, cls: Any) -> Any:
    """The progress of an execution (:class:`lfd_ros.core.skills.execution` feedback: skill,
    index, count, phase, progress) -> ``ExecuteTask.Feedback`` (``cls``)."""
    return cls(current_skill=fb.skill, skill_index=fb.index, skill_count=fb.count,
               phase=fb.phase, progress=fb.progress)


def execution_result(out: Any, message: str, position_tolerance: float,
                     orientation_tolerance: float, cls: Any) -> Any:
    """The end of an execution (:class:`lfd_ros.core.skills.execution` outcome: success,
    message, skills_executed and each skill's judged end) -> ``ExecuteTask.Result`` (``cls``)
    whose ``message`` is ``message`` (the outcome's own is in ``outcome``)."""
    result = cls()
    result.success = out.success
    result.message = message
    result.skills_executed = out.skills_executed
    result.outcome.success = out.success
    result.outcome.message = out.message
    result.skill_names = [o.name for o in out.skills]
    result.end_position_errors = [float(o.position_error) for o in out.skills]
    result.end_orientation_errors = [float(o.orientation_error) for o in out.skills]
    result.end_reached = [bool(o.reached) for o in out.skills]
    result.gripper_expected = [o.gripper_expected for o in out.skills]
    result.gripper_measured = [o.gripper_measured for o in out.skills]
    result.position_tolerance = position_tolerance
    result.orientation_tolerance = orientation_tolerance
    return result


def execution_record(result: Any) -> dict[str, Any]:
    """``ExecuteTask.Result`` -> the main job's record of the execution (plain values)."""
    skills = [{'name': n, 'end_error_m': float(result.end_position_errors[k]),
               'end_error_rad': float(result.end_orientation_errors[k]),
               'reached': bool(result.end_reached[k]),
               'gripper_expected': result.gripper_expected[k],
               'gripper_measured': result.gripper_measured[k]}
              for k, n in enumerate(result.skill_names)]
    return {'success': bool(result.success), 'message': result.message,
            'skills_executed': int(result.skills_executed), 'skills': skills,
            'position_tolerance_m': float(result.position_tolerance),
            'orientation_tolerance_rad': float(result.orientation_tolerance)}


def demo_outcome_record(msg: Any) -> dict[str, Any]:
    """``lfd_msgs/DemoOutcome`` -> plain values (the poses ``[x, y, z, qw, qx, qy, qz]``)."""
    return {'demo_id': msg.demo_id, 'success': bool(msg.success), 'message': msg.message,
            'max_lift': float(msg.max_lift), 'place_error': float(msg.place_error),
            'object_pose': pose_to_array(msg.parameters.object_pose).tolist(),
            'goal_pose': pose_to_array(msg.parameters.goal_pose).tolist()}


def changepoint_record(msg: Any) -> dict[str, Any]:
    """``lfd_msgs/ChangepointEvent`` -> plain values (times in s; source ``detector`` when
    empty)."""
    return {'t': stamp_to_sec(msg.header.stamp), 'index': int(msg.sample_index),
            'delay_samples': int(msg.delay_samples), 'source': msg.source or 'detector',
            'latency': stamp_to_sec(msg.detection_latency), 'model': msg.model}


def path_to_arrays(path: Any) -> tuple[np.ndarray, np.ndarray]:
    """``nav_msgs/Path`` -> the poses' times (s, ``(n,)``) and positions (``(n, 3)``)."""
    t = np.array([stamp_to_sec(p.header.stamp) for p in path.poses])
    xyz = np.array([pose_to_array(p.pose)[:3] for p in path.poses])
    return t, xyz


def double_parameter(name: str, value: float, cls: Any, value_cls: Any, double_type: int) -> Any:
    """``rcl_interfaces/Parameter`` (``cls``) setting ``name`` to the double ``value``
    (``value_cls`` is ParameterValue, ``double_type`` ParameterType.PARAMETER_DOUBLE)."""
    return cls(name=name, value=value_cls(type=double_type, double_value=float(value)))


def trajectory_outcome(*, arrived: bool, message: str, end_time: float, joint_names: Any,
                       position_errors: Any, goal_tolerances: Any, stamp_ns: int, cls: Any,
                       frame_id: str = 'world') -> Any:
    """How a JointTrajectory ended -> ``lfd_msgs/TrajectoryOutcome`` (``cls``) stamped
    ``stamp_ns``: arrived or not, why, its end (s) and each joint's error and tolerance."""
    msg = cls(arrived=arrived, message=message, end_time=end_time,
              joint_names=list(joint_names), position_errors=list(position_errors),
              goal_tolerances=list(goal_tolerances))
    msg.header.stamp = ns_to_stamp(stamp_ns, type(msg.header.stamp))
    msg.header.frame_id = frame_id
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
