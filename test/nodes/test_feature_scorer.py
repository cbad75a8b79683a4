"""The feature_scorer node in its own process over real DDS: scoring, selection, bad requests."""

from __future__ import annotations

from pathlib import Path

import rclpy
from conftest import wait_for
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from synthetic_demos import write_demo_bag

from lfd_msgs.msg import FeatureSelection
from lfd_msgs.srv import ScoreFeatures

from lfd_ros import topics
from lfd_ros.client import call


def make_bags(root: Path) -> None:
    for i in range(3):
        write_demo_bag(root / 'stick' / f'demo_{i}', demo_id=f'demo_{i}', duration=3.0,
                       rate=100.0, amp=0.3 + 0.05 * i, freq=0.25 + 0.03 * i)
    write_demo_bag(root / 'single' / 'demo_0', duration=2.0, rate=100.0)
    write_demo_bag(root / 'mixed' / 'a', demo_id='a', duration=2.0, rate=100.0, robot='jvrc1')
    write_demo_bag(root / 'mixed' / 'b', demo_id='b', duration=2.0, rate=100.0, robot='kaleido')
    write_demo_bag(root / 'nan' / 'a', demo_id='a', duration=2.0, rate=100.0)
    write_demo_bag(root / 'nan' / 'b', demo_id='b', duration=2.0, rate=100.0, nan_at=1.0)
    write_demo_bag(root / 'missing' / 'a', demo_id='a', duration=2.0, rate=100.0)
    write_demo_bag(root / 'missing' / 'b', demo_id='b', duration=2.0, rate=100.0,
                   with_cartesian=False)


def test_score_service_and_transient_local_selection(tmp_path: Path, start_node,
                                                     ros_node) -> None:
    root = tmp_path / 'bags'
    make_bags(root)
    write_demo_bag(tmp_path / 'outside' / 'a', duration=2.0, rate=100.0)
    (root / 'escape').symlink_to(tmp_path / 'outside')  # a symlink out of the root
    proc = start_node('lfd_ros.nodes.feature_scorer', '--ros-args', '-p',
                      f'bag_roots:=["{root}"]', '-p', 'n_surrogates:=10', '-p',
                      'seed:=3')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    client = node.create_client(ScoreFeatures, topics.SCORE_FEATURES)
    wait_for(client.service_is_ready, 30, step=spin, what='the score service')

    reply = call(node, client, ScoreFeatures.Request(task_folder='stick'))
    assert reply.success, reply.message
    assert 'stick_grasp' in reply.message
    names = [s.name for s in reply.scores]
    weighted = [s.weighted_score for s in reply.scores]
    assert weighted == sorted(weighted, reverse=True)  # ranked, best first
    assert len(names) == len(set(names)) > 20
    top = names[:4]
    assert 'right_hand/gripper_opening' in top and 'right_hand/grip_force' in top
    sel = reply.selection
    assert sel.method == 'threshold' and sel.threshold == 0.9 and sel.task == 'stick_grasp'
    assert sel.features[0] == names[0]
    assert {s.name for s in reply.scores if s.selected} == set(sel.features)
    assert next(s for s in reply.scores if s.name == 'joint/L_ELBOW_P/position').constant
    assert any(w.startswith('permutation selection') for w in reply.warnings)

    # a subscriber arriving after the fact still gets the selection (transient local)
    got: list[FeatureSelection] = []
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(FeatureSelection, topics.FEATURE_SELECTION, got.append, qos)
    wait_for(lambda: got, 20, step=spin, what='the latched FeatureSelection')
    assert list(got[-1].features) == list(sel.features)

    # explicit bag paths and the permutation method
    reply = call(node, client, ScoreFeatures.Request(
        bag_paths=['stick/demo_0', 'stick/demo_2'], method='permutation', threshold=0.2))
    assert reply.success, reply.message
    assert reply.selection.method == 'permutation' and reply.selection.threshold == 0.2

    bad = [
        (ScoreFeatures.Request(task_folder='../outside'), '".."'),
        (ScoreFeatures.Request(task_folder=str(tmp_path / 'outside')), 'outside the bag roots'),
        (ScoreFeatures.Request(task_folder='escape'), 'outside the bag roots'),
        (ScoreFeatures.Request(bag_paths=['stick/demo_0', 'escape/a']), 'outside the bag roots'),
        (ScoreFeatures.Request(task_folder='nope'), 'does not exist'),
        (ScoreFeatures.Request(), 'give bag_paths or a task_folder'),
        (ScoreFeatures.Request(task_folder='single'), 'at least 2'),
        (ScoreFeatures.Request(task_folder='mixed'), 'different robots'),
        (ScoreFeatures.Request(task_folder='nan'), 'NaN'),
        (ScoreFeatures.Request(task_folder='missing'), 'lacks'),
        (ScoreFeatures.Request(task_folder='stick', method='vote'), 'valid'),
    ]
    for request, expected in bad:
        reply = call(node, client, request)
        assert not reply.success and expected in reply.message, (request, reply.message)
    assert proc.alive(), proc.output()
    code = proc.stop()
    assert code == 0, (code, proc.output())


def test_selection_among_candidates(tmp_path: Path, start_node, ros_node) -> None:
    """``candidates`` (the features the robot in use streams): the selection, replied and
    published, is made among them; a warning names the selected features that are not."""
    root = tmp_path / 'bags'
    for i in range(3):
        write_demo_bag(root / 'stick' / f'demo_{i}', demo_id=f'demo_{i}', duration=3.0,
                       rate=100.0, amp=0.3 + 0.05 * i, freq=0.25 + 0.03 * i)
    proc = start_node('lfd_ros.nodes.feature_scorer', '--ros-args', '-p',
                      f'bag_roots:=["{root}"]', '-p', 'n_surrogates:=10')
    node = ros_node
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    client = node.create_client(ScoreFeatures, topics.SCORE_FEATURES)
    wait_for(client.service_is_ready, 30, step=spin, what='the score service')
    full = call(node, client, ScoreFeatures.Request(task_folder='stick'))
    assert full.success, full.message
    names = [s.name for s in full.scores]
    # another robot's stream: none of these joints, only the task-space features
    candidates = [n for n in names if not n.startswith(('joint/', 'imu/'))
                  and n != full.selection.features[0]] + ['joint/R_UTHUMB/position']
    reply = call(node, client, ScoreFeatures.Request(task_folder='stick',
                                                     candidates=candidates))
    assert reply.success, reply.message
    sel = list(reply.selection.features)
    assert sel and set(sel) <= set(candidates)
    assert [s.name for s in reply.scores] == names          # every feature still ranked
    assert {s.name for s in reply.scores if s.selected} == set(sel)
    absent = [f for f in full.selection.features if f not in candidates]
    warning = next(w for w in reply.warnings if 'not candidates' in w)
    assert all(f in warning for f in absent) and ', '.join(sel) in warning

    got: list[FeatureSelection] = []
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(FeatureSelection, topics.FEATURE_SELECTION, got.append, qos)
    wait_for(lambda: got and list(got[-1].features) == sel, 20, step=spin,
             what='the published selection among the candidates')

    for request, expected in [
            (ScoreFeatures.Request(task_folder='stick', candidates=['joint/NOPE/position']),
             'none of the'),
            (ScoreFeatures.Request(task_folder='stick', candidates=['']), 'candidates[0]')]:
        reply = call(node, client, request)
        assert not reply.success and expected in reply.message, reply.message
    assert proc.alive(), proc.output()
    assert proc.stop() == 0, proc.output()

    # the start-up scoring (``task_folder``) with the ``candidates`` parameter: the same
    # selection among them, published latched
    listed = ', '.join(f'"{c}"' for c in candidates)
    proc = start_node('lfd_ros.nodes.feature_scorer', '--ros-args', '-p',
                      f'bag_roots:=["{root}"]', '-p', 'n_surrogates:=10', '-p',
                      'task_folder:=stick', '-p', f'candidates:=[{listed}]')
    later: list[FeatureSelection] = []
    node.create_subscription(FeatureSelection, topics.FEATURE_SELECTION, later.append, qos)
    wait_for(lambda: later and list(later[-1].features) == sel, 30, step=spin,
             what='the start-up selection among the candidates')
    assert proc.alive(), proc.output()
    assert proc.stop() == 0, proc.output()
