r"""Feature extraction: every recorded scalar as a named feature on a common time base.

Messages are read by attribute (``msg.header.stamp.sec``, ``msg.position``), so the same code takes
rosbags message objects (offline, from bags) and rclpy messages (online, in the segmenter); this
module imports no ROS package. A message is turned into ``(names, values)`` by
:func:`message_features`; streams are put on a common time base at ``rate`` Hz by linear
interpolation,

.. math::

    x(t_k) = x_i + \frac{t_k - t_i}{t_{i+1} - t_i}\,(x_{i+1} - x_i), \qquad
    t_i \le t_k < t_{i+1}, \quad t_k = t_0 + k / \mathrm{rate},

over the span where every stream has samples (:func:`resample`, offline, and
:class:`OnlineExtractor`, online, give the same rows). Quaternions are made sign-continuous
(:math:`q_i \leftarrow -q_i` when :math:`q_i \cdot q_{i-1} < 0`, first one with :math:`w \ge 0`)
before interpolation, so orientations are continuous features.

When the Cartesian hand signals are absent, :func:`cartesian_features` computes them from the joint
positions by forward kinematics (:mod:`lfd_ros.core.kinematics`, Pinocchio), with velocities by
finite differences and the angular velocity from the quaternion derivative,
:math:`\omega = 2\,\dot q \otimes q^{*}` (vector part; Eq. (4.4) of [1]_).

:class:`Normalizer` maps each feature to [0, 1] across all demonstrations of a task, as the skill
maps of [2]_ do: :math:`\tilde x = (x - \min) / (\max - \min)`; a constant feature
(range within a small tolerance, see :class:`Normalizer`) is kept, mapped to 0 and marked in
``constant_``.

References
----------
.. [1] J. Solà, "Quaternion kinematics for the error-state Kalman filter", arXiv:1711.02508, 2017.
.. [2] "Task learning through teleoperation" (this project's paper, ../shared/paper), sec. III-B.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Self

import numpy as np

from lfd_ros.core.demo import Demonstration
from lfd_ros.core.errors import FeatureError

NS = 1_000_000_000
DEFAULT_RATE = 100.0
XYZ = ('x', 'y', 'z')
WXYZ = ('w', 'x', 'y', 'z')
WRENCH = tuple(f'force_{c}' for c in XYZ) + tuple(f'torque_{c}' for c in XYZ)
PHASE_TYPE = 'lfd_msgs/msg/DemoPhase'
#: topics that are not features (their content goes elsewhere: phases, parameters, ...)
IGNORED_TOPICS = ('/lfd/goal/pose', '/clock', '/lfd/demo_outcome', '/lfd/recorder/status',
                  '/lfd/joint_trajectory', '/rosout', '/parameter_events')


def _msgtype(msgtype: str) -> str:
    parts = msgtype.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else msgtype


def msgtype_of(msg: Any) -> str:
    """``pkg/msg/Type`` of a rosbags message (``__msgtype__``) or an rclpy one (its module)."""
    name = getattr(msg, '__msgtype__', None)
    if name:
        return str(name)
    module = type(msg).__module__.split('.')
    return f'{module[0]}/msg/{type(msg).__name__}' if len(module) > 1 else type(msg).__name__


def stamp_ns(msg: Any, receive_ns: int) -> int:
    """Header stamp of ``msg`` in ns, or ``receive_ns`` when it has none (or it is zero)."""
    header = getattr(msg, 'header', None)
    if header is not None:
        ns = int(header.stamp.sec) * NS + int(header.stamp.nanosec)
        if ns > 0:
            return ns
    return int(receive_ns)


def topic_prefix(topic: str) -> str | None:
    """Feature prefix of a per-hand or object topic: ``/lfd/right_hand/pose`` -> ``right_hand``."""
    parts = [p for p in topic.split('/') if p]
    if len(parts) >= 3 and parts[0] == 'lfd' and parts[1] != 'teleop':
        return parts[1]
    return None


def _vec(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


@lru_cache(maxsize=64)
def _joint_names(joints: tuple[str, ...], field_name: str) -> tuple[str, ...]:
    return tuple(f'joint/{j}/{field_name}' for j in joints)


def _joint_state(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    names: list[str] = []
    values: list[float] = []
    joints = tuple(msg.name)
    n = len(joints)
    for field_name in ('position', 'velocity', 'effort'):
        arr = getattr(msg, field_name)
        if len(arr) != n:
            continue  # absent (empty) fields are not features
        names.extend(_joint_names(joints, field_name))
        values.extend(np.asarray(arr, dtype=float).tolist())
    return names, values


def _wrench(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    sensor = [p for p in topic.split('/') if p][-1]
    w = msg.wrench
    return [f'wrench/{sensor}/{c}' for c in WRENCH], _vec(w.force) + _vec(w.torque)


def _imu(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    q = msg.orientation
    names = ([f'imu/orientation_{c}' for c in WXYZ]
             + [f'imu/angular_velocity_{c}' for c in XYZ]
             + [f'imu/linear_acceleration_{c}' for c in XYZ])
    values = ([float(q.w), float(q.x), float(q.y), float(q.z)]
              + _vec(msg.angular_velocity) + _vec(msg.linear_acceleration))
    return names, values


def _pose(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    prefix = topic_prefix(topic)
    if prefix is None:
        return [], []
    p, q = msg.pose.position, msg.pose.orientation
    names = [f'{prefix}/position_{c}' for c in XYZ] + [f'{prefix}/orientation_{c}' for c in WXYZ]
    return names, _vec(p) + [float(q.w), float(q.x), float(q.y), float(q.z)]


def _twist(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    prefix = topic_prefix(topic)
    if prefix is None:
        return [], []
    names = ([f'{prefix}/linear_velocity_{c}' for c in XYZ]
             + [f'{prefix}/angular_velocity_{c}' for c in XYZ])
    return names, _vec(msg.twist.linear) + _vec(msg.twist.angular)


def _gripper(topic: str, msg: Any) -> tuple[list[str], list[float]]:
    hand = str(msg.hand) if getattr(msg, 'hand', '') else (topic_prefix(topic) or 'hand')
    prefix = hand if hand.endswith('_hand') else f'{hand}_hand'
    return ([f'{prefix}/gripper_opening', f'{prefix}/grip_force'],
            [float(msg.opening), float(msg.grip_force)])


#: message type -> function ``(topic, msg) -> (names, values)``
EXTRACTORS: dict[str, Callable[[str, Any], tuple[list[str], list[float]]]] = {
    'sensor_msgs/msg/JointState': _joint_state,
    'geometry_msgs/msg/WrenchStamped': _wrench,
    'sensor_msgs/msg/Imu': _imu,
    'geometry_msgs/msg/PoseStamped': _pose,
    'geometry_msgs/msg/TwistStamped': _twist,
    'lfd_msgs/msg/GripperState': _gripper,
}


def is_feature_topic(topic: str, msgtype: str) -> bool:
    """Whether messages of ``topic`` carry features or ground-truth phases."""
    name = _msgtype(msgtype)
    return topic not in IGNORED_TOPICS and (name in EXTRACTORS or name == PHASE_TYPE)


def message_features(topic: str, msgtype: str, msg: Any) -> tuple[list[str], list[float]]:
    """Feature names and values carried by one message (empty for non-feature topics).

    ``msgtype`` may be ``''``: it is then read from the message (:func:`msgtype_of`).
    """
    if topic in IGNORED_TOPICS:
        return [], []
    msgtype = msgtype or msgtype_of(msg)
    fn = EXTRACTORS.get(_msgtype(msgtype))
    if fn is None:
        return [], []
    return fn(topic, msg)


def is_quaternion_group(names: Sequence[str]) -> list[tuple[int, int, int, int]]:
    """Column indices ``(w, x, y, z)`` of each ``<prefix>/orientation_w..z`` group of ``names``."""
    index = {n: i for i, n in enumerate(names)}
    groups = []
    for n in names:
        if n.endswith('/orientation_w'):
            base = n[:-1]
            cols = [index.get(base + c) for c in WXYZ]
            if all(c is not None for c in cols):
                groups.append(tuple(int(c) for c in cols))  # type: ignore[arg-type]
    return groups  # type: ignore[return-value]


def quaternion_continuity(q: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions ``(n, 4)`` have a non-negative dot product.

    The first one is made to have :math:`w \\ge 0`; ``q`` and ``-q`` are the same rotation.
    """
    q = np.array(q, dtype=float, copy=True)
    if len(q) == 0:
        return q
    if q[0, 0] < 0:
        q[0] = -q[0]
    dots = np.einsum('ij,ij->i', q[1:], q[:-1])
    # flipping sample i flips the sign of the dot products after it: cumulative parity
    flips = np.concatenate([[False], np.cumsum(dots < 0) % 2 == 1])
    q[flips] = -q[flips]
    return q


@dataclass
class Stream:
    """Samples of one topic: times (s) and rows of named values."""

    names: tuple[str, ...]
    t: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(self.t, dtype=float)
        x = np.asarray(self.rows, dtype=float).reshape(len(self.t), len(self.names))
        order = np.argsort(t, kind='stable')
        t, x = t[order], x[order]
        keep = np.concatenate([[True], np.diff(t) > 0])  # duplicate stamps: keep the first
        return t[keep], x[keep]


@dataclass(frozen=True)
class FeatureSeries:
    """Features of one recording on a common time base (``t`` in s from ``t0_ns``)."""

    t: np.ndarray
    features: np.ndarray
    feature_names: tuple[str, ...]
    phases: np.ndarray | None
    phase_names: tuple[str, ...]
    t0_ns: int
    topics: tuple[str, ...]


class StreamCollector:
    """Collects messages into per-topic :class:`Stream` s and the ground-truth phases."""

    def __init__(self) -> None:
        self.streams: dict[str, Stream] = {}
        self.phase_events: list[tuple[float, int, str]] = []

    def add(self, topic: str, msgtype: str, receive_ns: int, msg: Any) -> list[str]:
        """Add one message; returns the feature names it carried (empty if none).

        Raises:
            FeatureError: a topic's set of fields changed during the recording.
        """
        t = stamp_ns(msg, receive_ns) / NS
        msgtype = msgtype or msgtype_of(msg)
        if _msgtype(msgtype) == PHASE_TYPE:
            self.phase_events.append((t, int(msg.index), str(msg.phase)))
            return []
        names, values = message_features(topic, msgtype, msg)
        if not names:
            return []
        stream = self.streams.get(topic)
        if stream is None or tuple(names) != stream.names:
            if stream is not None and set(names) == set(stream.names):
                pos = {n: i for i, n in enumerate(names)}
                values = [values[pos[n]] for n in stream.names]
                names = list(stream.names)
            elif stream is not None:
                msg_ = (f'topic {topic}: the set of fields changed mid-recording '
                        f'({len(stream.names)} then {len(names)} values)')
                raise FeatureError(msg_)
            else:
                stream = self.streams[topic] = Stream(tuple(names))
        stream.t.append(t)
        stream.rows.append(values)
        return names


def _phase_labels(t_abs: np.ndarray, events: list[tuple[float, int, str]]
                  ) -> tuple[np.ndarray | None, tuple[str, ...]]:
    if not events:
        return None, ()
    events = sorted(events)
    n_names = max(e[1] for e in events) + 1
    names = [''] * n_names
    for _, idx, name in events:
        names[idx] = names[idx] or name
    names = [n or f'phase_{i}' for i, n in enumerate(names)]
    times = np.array([e[0] for e in events])
    phase_idx = np.array([e[1] for e in events])
    pos = np.searchsorted(times, t_abs, side='right') - 1
    phases = phase_idx[np.clip(pos, 0, None)]  # samples before the first event: first phase
    return phases.astype(int), tuple(names)


def resample(collector: StreamCollector, *, rate: float = DEFAULT_RATE,
             min_samples: int = 2) -> FeatureSeries:
    """Put every stream of ``collector`` on one time base at ``rate`` Hz (linear interpolation).

    The base spans the interval where every stream has data: from the latest first sample to the
    earliest last sample.

    Raises:
        FeatureError: ``rate`` <= 0, no feature topics, a topic with too few samples, or topics
            that do not overlap in time.
    """
    if rate <= 0:
        msg = f'rate must be positive, got {rate}'
        raise FeatureError(msg)
    streams = {k: s for k, s in collector.streams.items() if s.t}
    if not streams:
        msg = 'no feature topics (joint states, wrenches, IMU, poses, twists, grippers) found'
        raise FeatureError(msg)
    arrays = {k: s.arrays() for k, s in streams.items()}
    short = [k for k, (t, _) in arrays.items() if len(t) < min_samples]
    if short:
        msg = f'topic(s) {short} have fewer than {min_samples} samples'
        raise FeatureError(msg)
    start = max(t[0] for t, _ in arrays.values())
    stop = min(t[-1] for t, _ in arrays.values())
    if stop <= start:
        msg = (f'the topics do not overlap in time (latest start {start:.3f} s, '
               f'earliest end {stop:.3f} s)')
        raise FeatureError(msg)
    n = int(np.floor((stop - start) * rate + 1e-9)) + 1
    grid = start + np.arange(n) / rate
    names: list[str] = []
    cols: list[np.ndarray] = []
    seen: set[str] = set()
    for topic in sorted(arrays):
        t, x = arrays[topic]
        stream_names = streams[topic].names
        for a, b, c, d in is_quaternion_group(stream_names):
            x[:, [a, b, c, d]] = quaternion_continuity(x[:, [a, b, c, d]])
        for j, name in enumerate(stream_names):
            if name in seen:
                continue  # the same feature on two topics: keep the first
            seen.add(name)
            names.append(name)
            cols.append(np.interp(grid, t, x[:, j]))
    features = np.column_stack(cols) if cols else np.zeros((n, 0))
    t0_ns = int(round(start * NS))
    phases, phase_names = _phase_labels(grid, collector.phase_events)
    return FeatureSeries(t=grid - start, features=features, feature_names=tuple(names),
                         phases=phases, phase_names=phase_names, t0_ns=t0_ns,
                         topics=tuple(sorted(arrays)))


def extract(messages: Iterable[tuple[str, str, int, Any]], *,
            rate: float = DEFAULT_RATE) -> FeatureSeries:
    """Features of ``(topic, msgtype, receive_ns, msg)`` messages on a ``rate`` Hz time base."""
    collector = StreamCollector()
    for topic, msgtype, stamp, msg in messages:
        collector.add(topic, msgtype, stamp, msg)
    return resample(collector, rate=rate)


class OnlineExtractor:
    """Feature rows at ``rate`` Hz from messages fed as they arrive (the live segmenter's input).

    ``update(topic, msgtype, receive_ns, msg)`` adds a message and returns the rows that became
    computable: a base-rate instant :math:`t_k` is emitted once every required stream has a sample
    at or after :math:`t_k`, by the same linear interpolation (and quaternion sign continuity)
    as the offline :func:`resample`. The time base starts at the latest first sample.

    Args:
        rate: base rate (Hz).
        feature_names: the features to emit, in this order (e.g. a FeatureSelection); None: every
            feature of the topics in ``topics``.
        topics: the topics to wait for when ``feature_names`` is None; None: the topics seen in
            the first ``warmup`` seconds.
        optional: more features to emit after ``feature_names`` when their topics have been
            seen by the time every wanted feature has (they are never waited for).
        warmup: seconds of messages to collect before freezing the set of topics (``topics`` and
            ``feature_names`` None only).

    Raises:
        FeatureError: ``rate`` <= 0.
    """

    def __init__(self, *, rate: float = DEFAULT_RATE, feature_names: Sequence[str] | None = None,
                 topics: Sequence[str] | None = None, warmup: float = 0.2,
                 optional: Sequence[str] = ()) -> None:
        if rate <= 0:
            msg = f'rate must be positive, got {rate}'
            raise FeatureError(msg)
        self.rate = float(rate)
        self.wanted = tuple(feature_names) if feature_names is not None else None
        self.optional = tuple(n for n in optional if self.wanted is None or n not in self.wanted)
        self.topics = tuple(topics) if topics is not None else None
        self.warmup = float(warmup)
        self.reset()

    def reset(self) -> None:
        """Forget every message (a new demonstration)."""
        self._times: dict[str, list[float]] = {}   # topic -> sample times not yet consumed
        self._rows: dict[str, list[np.ndarray]] = {}
        self._names: dict[str, tuple[str, ...]] = {}
        self._first: dict[str, float] = {}
        self._first_t: float | None = None
        self._required: tuple[str, ...] | None = None
        self._columns: list[tuple[str, int]] = []
        self.feature_names_: tuple[str, ...] = self.wanted or ()
        self.t0_: float | None = None
        self.k_ = 0
        self.phase_ = -1
        self.phase_name_ = ''

    def _freeze(self) -> None:
        if self.wanted is not None:
            where: dict[str, tuple[str, int]] = {}
            for topic in sorted(self._names):
                for j, n in enumerate(self._names[topic]):
                    where.setdefault(n, (topic, j))
            if not all(n in where for n in self.wanted):
                return
            extra = tuple(n for n in self.optional if n in where)
            self._columns = [where[n] for n in (*self.wanted, *extra)]
            self.feature_names_ = (*self.wanted, *extra)
            self._required = tuple(sorted({topic for topic, _ in self._columns}))
        else:
            topics = self.topics if self.topics is not None else tuple(sorted(self._names))
            if not all(t in self._names for t in topics):
                return
            seen: set[str] = set()
            cols: list[tuple[str, int]] = []
            names: list[str] = []
            for topic in sorted(topics):
                for j, n in enumerate(self._names[topic]):
                    if n not in seen:
                        seen.add(n)
                        cols.append((topic, j))
                        names.append(n)
            self._columns = cols
            self.feature_names_ = tuple(names)
            self._required = tuple(sorted(topics))
        self.t0_ = max(self._first[t] for t in self._required)

    def update(self, topic: str, msgtype: str, receive_ns: int,
               msg: Any) -> tuple[np.ndarray, np.ndarray]:
        """Add one message; return ``(t, rows)`` newly available (``t`` in s from the start).

        ``msgtype`` may be ``''`` (read from the message); ``receive_ns`` is used when the
        message has no header stamp.
        """
        t = stamp_ns(msg, receive_ns) / NS
        msgtype = msgtype or msgtype_of(msg)
        if _msgtype(msgtype) == PHASE_TYPE:
            self.phase_, self.phase_name_ = int(msg.index), str(msg.phase)
            return self._empty()
        names, values = message_features(topic, msgtype, msg)
        if not names:
            return self._empty()
        row = np.asarray(values, dtype=float)
        known = self._names.get(topic)
        if known is None:
            if self._required is not None and topic not in self._required:
                return self._empty()
            self._names[topic] = tuple(names)
            self._first[topic] = t
            self._times[topic] = []
            self._rows[topic] = []
            if self._first_t is None:
                self._first_t = t
        elif tuple(names) != known:
            pos = {n: i for i, n in enumerate(names)}
            row = row[[pos[n] for n in known]]
        times, rows = self._times[topic], self._rows[topic]
        if times and t <= times[-1]:
            return self._empty()  # out of order or duplicate: dropped
        for a, b, c, d in is_quaternion_group(self._names[topic]):
            cols = [a, b, c, d]
            q = row[cols]
            if (not rows and q[0] < 0) or (rows and float(q @ rows[-1][cols]) < 0):
                row[cols] = -q
        times.append(t)
        rows.append(row)
        if self._required is None:
            if self.wanted is None and self.topics is None and (
                    t - (self._first_t or t) < self.warmup):
                return self._empty()
            self._freeze()
            if self._required is None:
                return self._empty()
        return self._emit()

    def wants(self, topic: str) -> bool:
        """Whether a message on ``topic`` can still matter (False once the set of topics is
        frozen without it): a caller may skip deserializing it."""
        return self._required is None or topic in self._required

    def _empty(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(0), np.zeros((0, len(self.feature_names_)))

    def _value(self, topic: str, j: int, tk: float) -> float:
        times, rows = self._times[topic], self._rows[topic]
        i = bisect.bisect_right(times, tk) - 1
        if i < 0:
            return float(rows[0][j])
        if i >= len(times) - 1:
            return float(rows[-1][j])
        t0, t1 = times[i], times[i + 1]
        w = (tk - t0) / (t1 - t0)
        return float(rows[i][j] + w * (rows[i + 1][j] - rows[i][j]))

    def _emit(self) -> tuple[np.ndarray, np.ndarray]:
        assert self._required is not None and self.t0_ is not None
        horizon = min(self._times[t][-1] for t in self._required)
        ts: list[float] = []
        out: list[list[float]] = []
        while True:
            tk = self.t0_ + self.k_ / self.rate
            if tk > horizon + 1e-12:
                break
            out.append([self._value(topic, j, tk) for topic, j in self._columns])
            ts.append(tk - self.t0_)
            self.k_ += 1
        # forget the samples no later instant needs
        tk = self.t0_ + self.k_ / self.rate
        for topic in self._required:
            times = self._times[topic]
            i = bisect.bisect_right(times, tk) - 1
            if i > 0:
                del times[:i]
                del self._rows[topic][:i]
        if not out:
            return self._empty()
        return np.asarray(ts), np.asarray(out)


# --------------------------------------------------------------------------- kinematics


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``(..., 4)`` wxyz quaternions."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def angular_velocity(q: np.ndarray, dt: float) -> np.ndarray:
    r"""World-frame angular velocity of sign-continuous wxyz quaternions ``(n, 4)`` sampled at dt.

    :math:`\omega = 2\,\dot q \otimes q^{*}` (vector part), :math:`\dot q` by central differences.
    """
    if len(q) < 2:
        return np.zeros((len(q), 3))
    qd = np.gradient(q, dt, axis=0)
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return 2.0 * quat_multiply(qd, conj)[:, 1:]


def cartesian_features(t: np.ndarray, feature_names: Sequence[str], features: np.ndarray,
                       kinematics: Any, hands: Iterable[str]) -> tuple[list[str], np.ndarray]:
    """Hand position, orientation and velocities from the joint positions, by forward kinematics.

    ``kinematics`` has ``joint_names`` and ``fk(q, hand) -> (pos[3], quat_wxyz[4])``
    (:class:`lfd_ros.core.kinematics.Kinematics`). Joints of the model without a
    ``joint/<J>/position`` feature are held at 0.

    Raises:
        FeatureError: no joint position feature matches the kinematic model's joints.
    """
    index = {n: i for i, n in enumerate(feature_names)}
    jn = list(kinematics.joint_names)
    cols = [index.get(f'joint/{j}/position') for j in jn]
    if all(c is None for c in cols):
        msg = "no joint position feature matches the kinematic model's joints"
        raise FeatureError(msg)
    q = np.zeros((len(t), len(jn)))
    for k, c in enumerate(cols):
        if c is not None:
            q[:, k] = features[:, c]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    names: list[str] = []
    blocks: list[np.ndarray] = []
    for hand in hands:
        pos = np.zeros((len(t), 3))
        quat = np.zeros((len(t), 4))
        for i in range(len(t)):
            p, r = kinematics.fk(q[i], hand)
            pos[i], quat[i] = np.asarray(p, dtype=float), np.asarray(r, dtype=float)
        quat = quaternion_continuity(quat)
        vel = np.gradient(pos, dt, axis=0) if len(t) > 1 else np.zeros_like(pos)
        omega = angular_velocity(quat, dt)
        prefix = f'{hand}_hand'
        names += ([f'{prefix}/position_{c}' for c in XYZ]
                  + [f'{prefix}/orientation_{c}' for c in WXYZ]
                  + [f'{prefix}/linear_velocity_{c}' for c in XYZ]
                  + [f'{prefix}/angular_velocity_{c}' for c in XYZ])
        blocks.append(np.hstack([pos, quat, vel, omega]))
    return names, (np.hstack(blocks) if blocks else np.zeros((len(t), 0)))


# --------------------------------------------------------------------------- normalization


class Normalizer:
    r"""Per-feature min-max normalization to [0, 1] across the demonstrations of a task.

    .. math:: \tilde x_f = \frac{x_f - \min_f}{\max_f - \min_f}

    with :math:`\min_f, \max_f` over every sample of every demonstration (the skill maps of the
    paper, sec. III-B). A feature is constant when
    :math:`\max_f - \min_f \le \epsilon + \rho \max(|\min_f|, |\max_f|)` (``eps``,
    ``rtol``): it is kept, mapped to 0, and marked in ``constant_``. The defaults (1e-6 in SI
    units, 1e-6 relative) treat a still joint's numerical drift (1e-9 in simulation) as
    constant instead of stretching it to [0, 1].
    """

    def __init__(self, *, eps: float = 1e-6, rtol: float = 1e-6) -> None:
        self.eps = float(eps)
        self.rtol = float(rtol)

    def fit(self, demos: Sequence[Demonstration]) -> Self:
        """Learn each feature's minimum and maximum over every sample of ``demos`` (the
        features of the first one).

        Raises:
            FeatureError: no demonstrations.
            DemoError: a demonstration lacks one of the first demonstration's features.
        """
        if not demos:
            msg = 'no demonstrations to normalize'
            raise FeatureError(msg)
        names = demos[0].feature_names
        # select() raises naming a feature a demonstration lacks
        stacked = [d.select(names).features if d.feature_names != names else d.features
                   for d in demos]
        lo = np.min([x.min(axis=0) if len(x) else np.full(len(names), np.inf)
                     for x in stacked], axis=0)
        hi = np.max([x.max(axis=0) if len(x) else np.full(len(names), -np.inf)
                     for x in stacked], axis=0)
        self.feature_names_ = names
        self.min_ = lo
        self.max_ = hi
        self.constant_ = ~(hi - lo > self.eps + self.rtol * np.maximum(np.abs(lo), np.abs(hi)))
        self.scale_ = np.where(self.constant_, 1.0, hi - lo)
        return self

    def transform(self, demo: Demonstration) -> Demonstration:
        x = demo.select(self.feature_names_).features if (
            demo.feature_names != self.feature_names_) else demo.features
        z = (x - self.min_) / self.scale_
        z[:, self.constant_] = 0.0
        return demo.with_features(z, self.feature_names_)

    def fit_transform(self, demos: Sequence[Demonstration]) -> list[Demonstration]:
        self.fit(demos)
        return [self.transform(d) for d in demos]

    def constant_features(self) -> tuple[str, ...]:
        return tuple(n for n, c in zip(self.feature_names_, self.constant_, strict=False) if c)


def normalize(demos: Sequence[Demonstration], *, eps: float = 1e-6, rtol: float = 1e-6
              ) -> tuple[list[Demonstration], np.ndarray]:
    """Normalized copies of ``demos`` and the ``(n_features,)`` constant-feature mask."""
    norm = Normalizer(eps=eps, rtol=rtol)
    out = norm.fit_transform(demos)
    return out, norm.constant_
