"""The recorder on the real sim bridge: by default it records every topic the bridge publishes."""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import wait_for

from lfd_ros import topics
from lfd_ros.client import call as client_call
from lfd_ros.io.bags import bag_info, read_bag

rclpy = pytest.importorskip('rclpy')


def test_records_every_sim_bridge_topic(start_node: Callable[..., Any], ros_node: Any,
                                        tmp_path: Path) -> None:
    from lfd_msgs.srv import StartRecording, StopRecording

    from lfd_ros.nodes.recorder import DEFAULT_REGEX

    sim = start_node('lfd_ros.nodes.sim_bridge', '--ros-args', '-p', 'rate:=200.0')
    rec = start_node('lfd_ros.nodes.recorder', '--ros-args', '-p', f'bag_root:={tmp_path}')
    start = ros_node.create_client(StartRecording, topics.RECORDER_START)
    stop = ros_node.create_client(StopRecording, topics.RECORDER_STOP)

    def spin() -> None:
        rclpy.spin_once(ros_node, timeout_sec=0.05)

    def sim_topics() -> set[str]:
        found = set()
        for name, _ in ros_node.get_topic_names_and_types():
            pubs = ros_node.get_publishers_info_by_topic(name)
            if any(p.node_name == 'sim_bridge' for p in pubs):
                found.add(name)
        return found

    core = {topics.JOINT_STATES, topics.CLOCK, topics.OBJECT_POSE, topics.GOAL_POSE,
            topics.hand_pose('right'), topics.hand_twist('right'), topics.gripper_state('right')}
    wait_for(lambda: core <= sim_topics() and start.service_is_ready(), 60.0,
             step=spin, what='the sim bridge topics and the recorder')
    from lfd_ros.nodes.sim_bridge import ESTOP_APPLIED, TELEOP_APPLIED, TRAJECTORY_OUTCOME
    events = {TELEOP_APPLIED, ESTOP_APPLIED, TRAJECTORY_OUTCOME}   # not streams: on events only
    published = {t for t in sim_topics() if not t.startswith('/rosout')
                 and not t.startswith('/parameter_events') and t not in events
                 and t != topics.heartbeat('sim_bridge')}   # liveliness only, never published
    copies = {t for t in published if t.endswith(topics.THROTTLE_SUFFIX)}
    assert topics.throttled(topics.JOINT_STATES) in copies, published
    published -= copies          # the throttled copies: the same messages again, not recorded

    def call(client: Any, request: Any) -> Any:
        return client_call(ros_node, client, request, 20.0)

    res = call(start, StartRecording.Request(task='sim'))
    assert res.success, res.message
    t_end = time.monotonic() + 1.5
    wait_for(lambda: time.monotonic() > t_end, 10.0, step=spin, what='1.5 s of recording')
    res = call(stop, StopRecording.Request())
    assert res.success, res.message
    # complete: every topic from its first message on, nothing lost, and every topic began
    # within a few steps of the others (the reply came once all were matched and flowing)
    assert list(res.lost_counts) == [0] * len(res.topics), res.message
    assert list(res.published_counts) == list(res.message_counts)
    firsts = {}
    for m in read_bag(res.bag_path):
        firsts.setdefault(m.topic, m.timestamp)
    streams = [firsts[t] for t in published]
    assert max(streams) - min(streams) < 0.05e9, firsts
    info = bag_info(res.bag_path)
    recorded = {t for t, (_, n) in info.topics.items() if n > 0}
    pattern = re.compile(DEFAULT_REGEX)
    assert all(pattern.match(t) for t in published), published
    assert published <= recorded, published - recorded
    assert not copies & set(info.topics), set(info.topics)
    assert info.topics[topics.JOINT_STATES][1] > 50
    first = next(read_bag(res.bag_path, topics=[topics.JOINT_STATES]))
    assert len(first.data.name) == len(first.data.position) > 0
    # after the stop the recorder perceives the task parameters in a child process: nothing
    # moved the stick here, so the bag says that nothing could be perceived (and still reads)
    from lfd_ros.io.bags import custom_data
    meta = wait_for(lambda: custom_data(res.bag_path).get('perception_error'), 60.0,
                    what='the perceived task parameters in the bag')
    assert 'object' in str(meta), meta
    assert sum(1 for _ in read_bag(res.bag_path, topics=[topics.JOINT_STATES])) > 50
    assert sim.alive() and rec.alive()
