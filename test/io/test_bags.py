"""Round trips of rosbag2 bags through lfd_ros.io.bags: standard and lfd_msgs types, both
storages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from lfd_ros.io import bags
from lfd_ros.io.errors import BagError

STORAGES = ['mcap', 'sqlite3']


def joint_state(i: int) -> object:
    js = bags.message_class('sensor_msgs/msg/JointState')
    header = bags.message_class('std_msgs/msg/Header')
    time = bags.message_class('builtin_interfaces/msg/Time')
    return js(header=header(stamp=time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000),
                            frame_id=''),
              name=['R_SHOULDER_P', 'R_ELBOW_P'],
              position=np.array([0.1 * i, -0.2 * i]), velocity=np.array([1.0, 2.0]),
              effort=np.array([0.5, -0.5]))


def changepoint(i: int) -> object:
    cp = bags.message_class('lfd_msgs/msg/ChangepointEvent')
    header = bags.message_class('std_msgs/msg/Header')
    time = bags.message_class('builtin_interfaces/msg/Time')
    dur = bags.message_class('builtin_interfaces/msg/Duration')
    return cp(header=header(stamp=time(sec=i, nanosec=0), frame_id='world'), sample_index=i,
              probability=0.25 * i, map_run_length=3 * i, features=['a', f'f{i}'],
              model='ar1', delay_samples=i, detection_latency=dur(sec=0, nanosec=1000 * i),
              source='detector')


@pytest.mark.parametrize('storage', STORAGES)
@pytest.mark.parametrize('compress', [False, True])
def test_round_trip(tmp_path: Path, storage: str, compress: bool) -> None:
    path = tmp_path / 'demo'
    msgs = [('/joint_states', 'sensor_msgs/msg/JointState', 1_000_000 * i, joint_state(i))
            for i in range(50)]
    msgs += [('/lfd/changepoints', 'lfd_msgs/msg/ChangepointEvent', 10 * i + 5, changepoint(i))
             for i in range(1, 4)]
    meta = {'task': 'stick_grasp', 'demo_id': '3', 'parameters': {'object_pose': [0.1] * 7}}
    bags.write_bag(path, msgs, storage=storage, compress=compress, metadata=meta)

    info = bags.bag_info(path)
    assert info.storage == storage
    assert info.message_count == 53
    assert info.topics == {'/joint_states': ('sensor_msgs/msg/JointState', 50),
                           '/lfd/changepoints': ('lfd_msgs/msg/ChangepointEvent', 3)}
    assert info.custom_data == meta
    assert bags.custom_data(path) == meta

    read = list(bags.read_bag(path))
    assert [m.timestamp for m in read] == sorted(m[2] for m in msgs)
    js = [m.data for m in read if m.topic == '/joint_states']
    assert len(js) == 50
    np.testing.assert_array_equal(js[7].position, joint_state(7).position)  # bit-exact
    assert js[7].name == ['R_SHOULDER_P', 'R_ELBOW_P']
    cps = [m.data for m in read if m.topic == '/lfd/changepoints']
    assert [c.sample_index for c in cps] == [1, 2, 3]
    assert cps[2].features == ['a', 'f3'] and cps[2].model == 'ar1'
    assert cps[1].detection_latency.nanosec == 2000


def test_metadata_yaml_is_rosbag2_version_9(tmp_path: Path) -> None:
    path = bags.write_bag(tmp_path / 'b', [('/joint_states', 'sensor_msgs/msg/JointState', 1,
                                            joint_state(1))], metadata={'task': 't'})
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['b.mcap']
    assert meta['custom_data'] == {'lfd': '{"task": "t"}'}
    topic = meta['topics_with_message_count'][0]['topic_metadata']
    assert topic['type'] == 'sensor_msgs/msg/JointState' and topic['type_description_hash']
    assert (path / 'b.mcap').read_bytes()[:8] == b'\x89MCAP0\r\n'


def test_raw_bytes_are_written_unchanged(tmp_path: Path) -> None:
    raw = bags.serialize(changepoint(2), 'lfd_msgs/ChangepointEvent')
    path = bags.write_bag(tmp_path / 'raw', [('/cp', 'lfd_msgs/msg/ChangepointEvent', 7, raw)])
    (msg,) = list(bags.read_bag(path, raw=True))
    assert msg.data == raw
    assert bags.deserialize(msg.data, 'lfd_msgs/msg/ChangepointEvent').probability == 0.5


def test_topic_filter(tmp_path: Path) -> None:
    msgs = [('/a', 'sensor_msgs/msg/JointState', i, joint_state(i)) for i in range(3)]
    msgs += [('/b', 'sensor_msgs/msg/JointState', 10 + i, joint_state(i)) for i in range(2)]
    path = bags.write_bag(tmp_path / 'f', msgs)
    assert [m.topic for m in bags.read_bag(path, topics=['/b'])] == ['/b', '/b']


def test_find_bags(tmp_path: Path) -> None:
    for name in ('demo_1', 'demo_0'):
        bags.write_bag(tmp_path / 'task' / name, [('/a', 'sensor_msgs/msg/JointState', 1,
                                                    joint_state(1))])
    assert [p.name for p in bags.find_bags(tmp_path / 'task')] == ['demo_0', 'demo_1']
    assert bags.find_bags(tmp_path / 'task' / 'demo_1') == [tmp_path / 'task' / 'demo_1']


def test_errors_name_the_problem(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='does not exist'):
        list(bags.read_bag(tmp_path / 'nope'))
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'metadata.yaml').write_text('not: [a bag')
    with pytest.raises(BagError, match='cannot read bag'):
        bags.bag_info(tmp_path / 'junk')
    with pytest.raises(BagError, match='unknown message type'):
        bags.message_class('lfd_msgs/msg/NoSuchThing')
    with pytest.raises(ValueError, match="valid: \\['mcap', 'sqlite3'\\]"):
        bags.BagWriter(tmp_path / 'x', storage='rosbag1')
    path = bags.write_bag(tmp_path / 'once', [])
    with pytest.raises(BagError, match='already exists'):
        bags.write_bag(path, [])
