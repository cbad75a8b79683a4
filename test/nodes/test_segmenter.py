"""The segmenter node in its own process over real DDS: live detection, segment_bag, reset."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import rclpy
from conftest import wait_for
from geometry_msgs.msg import PoseStamped
from segment_bags import write_stick_grasp_bag
from std_srvs.srv import Trigger

from lfd_msgs.msg import ChangepointEvent, Segment
from lfd_msgs.srv import SegmentBag

from lfd_ros import topics
from lfd_ros.client import call
from lfd_ros.core.bocpd.segmentation import OnlineSegmenter, SegmenterConfig
from lfd_ros.core.metrics import f_measure

FEATURES = '["right_hand/position_x", "right_hand/position_y", "right_hand/position_z"]'


def _stamp_s(event: ChangepointEvent) -> float:
    return event.header.stamp.sec + event.header.stamp.nanosec * 1e-9


def test_live_stream_detection_and_services(tmp_path: Path, start_node, ros_node) -> None:
    root = tmp_path / 'bags'
    write_stick_grasp_bag(root / 'stick' / 'demo_0', seed=0)
    proc = start_node('lfd_ros.nodes.segmenter', '--ros-args', '-p', f'features:={FEATURES}',
                      '-p', 'detector:=bocpd', '-p',
                      f'bag_roots:=["{root}"]', '-p', 'follow_recorder:=false')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.01)  # noqa: E731
    events: list[ChangepointEvent] = []
    segments: list[Segment] = []
    node.create_subscription(ChangepointEvent, topics.CHANGEPOINTS, events.append, 50)
    node.create_subscription(Segment, topics.SEGMENTS, segments.append, 50)
    pub = node.create_publisher(PoseStamped, topics.hand_pose('right'), 50)
    reset = node.create_client(Trigger, topics.SEGMENTER_RESET)
    wait_for(reset.service_is_ready, 30, step=spin, what='the reset service')
    wait_for(lambda: pub.get_subscription_count() > 0, 30, step=spin,
             what='the segmenter subscribing to the hand pose')

    # a live stream: 100 Hz stamps, the hand jumps by 10 cm at sample 200 of 400
    rng = np.random.default_rng(0)
    change = 200
    for i in range(400):
        msg = PoseStamped()
        t_ns = 10 * 10**9 + i * 10**7
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
        base = np.array([0.3, -0.2, 0.9]) + (0.1 if i >= change else 0.0)
        p = base + rng.normal(0, 0.002, 3)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, p)
        msg.pose.orientation.w = 1.0
        pub.publish(msg)
        pace = time.monotonic() + 0.004               # ~250 Hz: a live stream, not a burst
        while time.monotonic() < pace:
            rclpy.spin_once(node, timeout_sec=0.001)
    # Judged by the event's stamp (the change is at 12.0 s), not by its sample index: the
    # index counts from the first sample the node received, and the first few samples of a
    # stream can be lost while DDS discovery completes on the segmenter's side (the publisher
    # matched the subscription before the subscription matched the publisher).
    change_s = 10.0 + change / 100.0
    near = lambda e: abs(_stamp_s(e) - change_s) <= 0.05  # noqa: E731
    wait_for(lambda: any(near(e) for e in events), 90, step=spin,
             what='a changepoint event near 12.0 s (sample 200)')
    ev = next(e for e in events if near(e))
    assert ev.delay_samples >= 5 and ev.map_run_length >= ev.delay_samples
    assert list(ev.features) == ['right_hand/position_x', 'right_hand/position_y',
                                 'right_hand/position_z']
    assert -5 <= change - ev.sample_index <= 100     # index = 200 - samples lost at the start
    assert ev.detection_latency.sec > 0 or ev.detection_latency.nanosec > 0
    assert not [e for e in events if _stamp_s(e) < change_s - 0.1]   # no false alarm before
    wait_for(lambda: segments, 10, step=spin, what='a closed segment')
    assert segments[0].start_index == 0 and segments[0].end_index == ev.sample_index

    reply = call(node, reset, Trigger.Request())
    assert reply.success, reply.message
    # the node may still be catching up under load: at least the detecting sample was seen
    n_seen = int(reply.message.split('after ')[1].split(' samples')[0])
    assert ev.sample_index + ev.delay_samples < n_seen <= 400

    seg = node.create_client(SegmentBag, topics.SEGMENT_BAG)
    wait_for(seg.service_is_ready, 10, step=spin, what='the segment_bag service')
    req = SegmentBag.Request(bag_path='stick/demo_0', preprocess=True,
                             features=['right_hand/linear_velocity_x',
                                       'right_hand/linear_velocity_y',
                                       'right_hand/linear_velocity_z',
                                       'right_hand/gripper_opening', 'right_hand/grip_force'])
    reply = call(node, seg, req)
    assert reply.success, reply.message
    assert reply.has_ground_truth and reply.f1 > 0.5 and reply.covering > 0.5
    idx = [c.sample_index for c in reply.changepoints]
    assert idx == sorted(idx) and len(idx) >= 4
    assert [s.start_index for s in reply.segments][1:] == idx

    for bad, what in (('../outside', '..'), ('stick/nope', 'does not exist')):
        reply = call(node, seg, SegmentBag.Request(bag_path=bad))
        assert not reply.success and what in reply.message
    reply = call(node, seg, SegmentBag.Request(bag_path='stick/demo_0', features=['joint/X']))
    assert not reply.success and 'joint/X' in reply.message
    assert proc.alive(), proc.output()


def test_segmenter_on_a_replayed_bag_with_sim_time(tmp_path: Path, start_node,
                                                   ros_node) -> None:
    """``lfd replay`` -> segmenter (use_sim_time): detections near the bag's phase changes."""
    import subprocess
    import sys
    bag, demo = write_stick_grasp_bag(tmp_path / 'demo_0', seed=0)
    sel = ('["right_hand/linear_velocity_x", "right_hand/linear_velocity_y", '
           '"right_hand/linear_velocity_z", "right_hand/gripper_opening", '
           '"right_hand/grip_force"]')
    proc = start_node('lfd_ros.nodes.segmenter', '--ros-args', '-p', f'features:={sel}',
                      '-p', 'use_sim_time:=true', '-p', 'follow_recorder:=false')
    node = ros_node
    events: list[ChangepointEvent] = []
    node.create_subscription(ChangepointEvent, topics.CHANGEPOINTS, events.append, 50)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.02)  # noqa: E731
    reset = node.create_client(Trigger, topics.SEGMENTER_RESET)
    wait_for(reset.service_is_ready, 30, step=spin, what='the segmenter')
    replay = subprocess.Popen([sys.executable, '-m', 'lfd_ros.cli', 'replay', str(bag),
                               '--rate', '2', '--delay', '2'], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    try:
        wait_for(lambda: replay.poll() is not None, 120, step=spin, what='the replay')
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            spin()
    finally:
        if replay.poll() is None:
            replay.kill()
    assert replay.returncode == 0, replay.communicate()[0]
    reply = call(node, reset, Trigger.Request())          # the end of the demonstration
    assert reply.success, reply.message
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        spin()
    # the live sensory filter: final changepoints, 1.5 s late or at the reset, near the truth
    final = [e for e in events if e.source == 'sensory']
    events = [e for e in events if e.source == 'detector']
    assert final, 'no changepoint from the live sensory filter'
    stamps = [round((e.header.stamp.sec + e.header.stamp.nanosec * 1e-9 - 3.0) * 100.0)
              for e in final]
    f1 = f_measure({0: demo.phase_boundaries()}, stamps, margin=25)
    assert f1 >= 0.8, (stamps, demo.phase_boundaries())
    assert all(e.delay_samples >= 150 for e in final[:-2])
    assert events, 'no changepoint event from the replayed bag'
    # stamps are the bag's (sim) time, 100 Hz apart per sample; the segmenter counts samples
    # from the first one it received (discovery may cost it the first few), so the offset is
    # one constant for every event, at or after the bag's start
    offsets = []
    for e in events:
        t = e.header.stamp.sec + e.header.stamp.nanosec * 1e-9
        offsets.append(t - e.sample_index / 100.0)
        assert 3.0 - 0.02 <= t <= 3.0 + demo.duration + 0.02
        assert e.model in ('ar(1)', 'ar(2)', 'ar(3)')
    assert max(offsets) - min(offsets) < 0.02 and min(offsets) >= 3.0 - 0.02, offsets
    # exactly as live: the node's detections are those of the same online segmenter fed the
    # same samples in-process (from the first one the node received, none lost after it)
    lost = round((float(np.mean(offsets)) - 3.0) * 100.0)
    names = json.loads(sel)
    online = OnlineSegmenter(SegmenterConfig(), rate=100.0, n_features=len(names),
                             feature_names=names)
    expected = [d.index for row in demo.select(names).features[lost:]
                for d, _ in online.update(row)]
    assert [e.sample_index for e in events] == expected, (lost, expected)
    truth = demo.phase_boundaries()
    near = [c for c in truth if any(abs(i + lost - c) <= 25 for i in expected)]
    assert near, (expected, truth)
    assert proc.alive(), proc.output()


def test_demonstrations_are_bounded_by_the_recorder(start_node, ros_node) -> None:
    """Default ``follow_recorder``: no sensor subscription until a recording starts (the
    recorder's status); the stream runs while it records; its stop ends the stream (the
    pending changepoints become final) and drops the subscriptions."""
    from lfd_msgs.msg import RecorderStatus
    proc = start_node('lfd_ros.nodes.segmenter', '--ros-args', '-p', f'features:={FEATURES}',
                      '-p', 'detector:=bocpd')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.01)  # noqa: E731
    events: list[ChangepointEvent] = []
    node.create_subscription(ChangepointEvent, topics.CHANGEPOINTS, events.append, 50)
    status = node.create_publisher(RecorderStatus, topics.RECORDER_STATUS, 10)
    pub = node.create_publisher(PoseStamped, topics.hand_pose('right'), 50)
    wait_for(lambda: status.get_subscription_count() > 0, 30, step=spin,
             what='the segmenter subscribing to the recorder status')
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        spin()
    assert pub.get_subscription_count() == 0            # not recording: not listening

    def say(recording: bool) -> None:
        msg = RecorderStatus(recording=recording, task='stick', demo_id='000',
                             bag_path='/tmp/x' if recording else '')
        status.publish(msg)
    say(True)
    wait_for(lambda: pub.get_subscription_count() > 0, 30, step=spin,
             what='the segmenter subscribing when the recording starts')
    rng = np.random.default_rng(1)
    change = 200
    for i in range(400):
        msg = PoseStamped()
        t_ns = 20 * 10**9 + i * 10**7
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
        p = np.array([0.3, -0.2, 0.9]) + (0.1 if i >= change else 0.0) + rng.normal(0, 0.002, 3)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, p)
        msg.pose.orientation.w = 1.0
        pub.publish(msg)
        pace = time.monotonic() + 0.004
        while time.monotonic() < pace:
            rclpy.spin_once(node, timeout_sec=0.001)
    wait_for(lambda: any(abs(e.sample_index - change) <= 5 for e in events), 90, step=spin,
             what='a changepoint event near sample 200')
    say(False)
    wait_for(lambda: pub.get_subscription_count() == 0, 30, step=spin,
             what='the segmenter dropping its subscriptions when the recording stops')
    wait_for(lambda: 'recording stopped: stream of' in proc.output(), 10, step=spin,
             what='the segmenter logging the end of the stream')
    assert proc.alive(), proc.output()
