"""lfd_ros.io.recording and lfd_ros.io.repair without ROS: names, drop counting, writer, repair."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import wait_for
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd_ros.io import bags
from lfd_ros.io.errors import BagError, RecordingError
from lfd_ros.io.recording import (
    SIDECAR,
    RecordingWriter,
    SequenceTracker,
    bag_path_for,
    check_name,
    stamp_gaps,
    stream_rates,
)
from lfd_ros.io.repair import repair_bag

JS = 'sensor_msgs/msg/JointState'


def cdr(i: int) -> bytes:
    js = bags.message_class(JS)
    header = bags.message_class('std_msgs/msg/Header')
    stamp = bags.message_class('builtin_interfaces/msg/Time')
    msg = js(header=header(stamp=stamp(sec=i // 1000, nanosec=(i % 1000) * 1_000_000),
                           frame_id=''),
             name=[f'J{k}' for k in range(44)], position=np.full(44, float(i)),
             velocity=np.zeros(44), effort=np.zeros(44))
    return bags.serialize(msg, JS)


def positions(bag: Path) -> list[float]:
    return [float(m.data.position[0]) for m in bags.read_bag(bag)]


# -- names -------------------------------------------------------------------------------
@pytest.mark.parametrize('bad', ['', 'a b', '../x', 'a/b', 'é', 'x.y'])
def test_bad_names_are_refused(bad: str) -> None:
    with pytest.raises(RecordingError, match='task name'):
        check_name(bad, 'task name')


def test_bag_paths_take_the_next_index(tmp_path: Path) -> None:
    path, demo = bag_path_for(tmp_path, 'stick')
    assert demo == '000' and path.parent == tmp_path / 'stick'
    path.mkdir(parents=True)
    (tmp_path / 'stick' / 'stick_007_20250101-000000').mkdir()
    (tmp_path / 'stick' / 'other_050_20250101-000000').mkdir()
    assert bag_path_for(tmp_path, 'stick')[1] == '008'
    path, demo = bag_path_for(tmp_path, 'stick', 'left-3')
    assert demo == 'left-3' and path.name.startswith('stick_left-3_')


# -- drop counting -------------------------------------------------------------------------
def test_sequence_tracker_counts_gaps() -> None:
    tracker = SequenceTracker()
    for seq in [5, 6, 7, 10, 11, 15]:
        tracker.update(seq)
    assert tracker.dropped_ == 2 + 3  # 8, 9 and 12, 13, 14; nothing before 5 is counted


def test_sequence_tracker_separates_publishers() -> None:
    tracker = SequenceTracker()
    a = [1000 + k for k in range(50) if k not in (10, 11, 30)]  # publisher started long ago
    b = [1 + k for k in range(50) if k != 20]
    for x, y in zip(a, b, strict=False):  # interleaved
        tracker.update(x)
        tracker.update(y)
    for rest in a[len(b):] + b[len(a):]:
        tracker.update(rest)
    assert tracker.dropped_ == 4


def test_sequence_tracker_unknown_numbers() -> None:
    tracker = SequenceTracker()
    for _ in range(3):
        tracker.update(0)
    assert tracker.dropped_ == 0 and tracker.unknown_ == 3


@settings(max_examples=50, deadline=None)
@given(st.lists(st.booleans(), min_size=2, max_size=300), st.integers(1, 10**6))
def test_sequence_tracker_matches_the_missing_count(kept: list[bool], first: int) -> None:
    seqs = [first + k for k, keep in enumerate(kept) if keep]
    tracker = SequenceTracker()
    for s in seqs:
        tracker.update(s)
    expected = (seqs[-1] - seqs[0] + 1 - len(seqs)) if seqs else 0  # interior gaps only
    assert tracker.dropped_ == expected


# -- writer ------------------------------------------------------------------------------
def test_writer_round_trip(tmp_path: Path) -> None:
    writer = RecordingWriter(flush_period=0.2)
    assert not writer.put('/joint_states', JS, 1, cdr(0))  # idle: not recorded
    path = writer.start(tmp_path / 'task' / 'demo', metadata={'task': 'task', 'demo_id': '0'})
    assert (path / SIDECAR).exists()
    for i in range(500):
        assert writer.put('/joint_states', JS, 10**9 + i * 10**6, cdr(i), seq=i + 1)
    writer.set_metadata(outcome={'success': True})
    summary = writer.stop()
    assert summary.counts == {'/joint_states': 500} and summary.dropped == 0
    assert summary.duration == pytest.approx(0.499)
    assert positions(path) == [float(i) for i in range(500)]
    meta = bags.custom_data(path)
    assert meta['task'] == 'task' and meta['outcome'] == {'success': True}
    assert meta['recording']['counts'] == {'/joint_states': 500}
    assert not (path / SIDECAR).exists()
    with pytest.raises(RecordingError, match='not recording'):
        writer.stop()


def test_writer_counts_publisher_gaps(tmp_path: Path) -> None:
    writer = RecordingWriter()
    writer.start(tmp_path / 'd', metadata={})
    for seq in [1, 2, 3, 7, 8]:
        writer.put('/a', JS, seq, cdr(seq), seq=seq)
    assert writer.stop().dropped == 3


def test_losses_are_counted_per_topic_by_cause(tmp_path: Path) -> None:
    """Sequence gaps (transport, publisher history) and samples the publisher skipped (gaps
    in a periodic stream's stamps, with consecutive sequence numbers) are both counted, per
    topic, once each; the metadata holds them with the expected and achieved rates."""
    writer = RecordingWriter()
    path = writer.start(tmp_path / 'd', metadata={})
    ms = 1_000_000
    seq_lost = set(range(100, 110))               # /a: 10 lost in transport
    for i in range(1, 501):                        # /a: 1 kHz, seq = index
        if i not in seq_lost:
            writer.put('/a', JS, 10**9 + i * ms, cdr(i), seq=i)
    k = 0
    for i in range(1, 501):                        # /b: 500 Hz, the publisher skips 5 steps
        if 200 <= i < 205:
            continue
        k += 1
        writer.put('/b', JS, 10**9 + 2 * i * ms, cdr(i), seq=k)
    assert writer.lost == {'/a': 10, '/b': 0}   # live: the sequence gaps only
    summary = writer.stop()
    assert summary.lost == {'/a': 10, '/b': 5}
    assert summary.published == {'/a': 500, '/b': 500}
    assert summary.skipped == {'/b': 5}
    rec = bags.custom_data(path)['recording']
    assert rec['lost'] == {'/a': 10, '/b': 5} and rec['skipped_by_publisher'] == {'/b': 5}
    assert rec['rates']['/a']['expected'] == pytest.approx(1000.0)
    assert rec['rates']['/b']['expected'] == pytest.approx(500.0)
    assert rec['rates']['/b']['achieved'] == pytest.approx(494 / 0.998, rel=1e-3)  # (n - 1) / span


def test_stamp_gaps_and_rates_of_streams() -> None:
    ms = 1_000_000
    regular = [i * 2 * ms for i in range(100)]
    assert stamp_gaps(regular) == 0
    holed = [t for i, t in enumerate(regular) if not 40 <= i < 43]
    assert stamp_gaps(holed) == 3
    events = [int(x) for x in np.cumsum(np.random.default_rng(0).exponential(1e8, 50))]
    assert stamp_gaps(events) == 0                 # not periodic: nothing is "missing"
    assert stamp_gaps(regular[:10]) == 0           # too short to judge
    rates = stream_rates({'/r': regular, '/e': events})
    assert rates['/r'] == {'achieved': pytest.approx(500.0), 'expected': pytest.approx(500.0)}
    assert 'expected' not in rates['/e']


def test_writer_backlog_limit_counts_what_it_drops(tmp_path: Path) -> None:
    writer = RecordingWriter(max_backlog=100, batch_period=0.5)
    writer.start(tmp_path / 'd', metadata={})
    data = cdr(1)
    n = 3000
    for i in range(n):
        writer.put('/a', JS, i, data, seq=i + 1)
    summary = writer.stop()
    assert summary.counts.get('/a', 0) + summary.dropped == n
    assert summary.dropped > 0  # 3000 messages in well under 0.5 s overflow a backlog of 100


def test_start_refuses_unwritable_or_full(tmp_path: Path) -> None:
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    with pytest.raises(RecordingError, match='cannot create'):
        RecordingWriter().start(blocker / 'task' / 'demo', metadata={})
    with pytest.raises(RecordingError, match='not enough free disk space'):
        RecordingWriter(min_free_bytes=2**62).start(tmp_path / 't' / 'd', metadata={})
    writer = RecordingWriter()
    writer.start(tmp_path / 't' / 'd', metadata={})
    with pytest.raises(RecordingError, match='already recording'):
        writer.start(tmp_path / 't' / 'e', metadata={})
    writer.stop()


def test_flush_puts_data_on_disk_within_the_period(tmp_path: Path) -> None:
    """A snapshot of the bag taken while recording (as a SIGKILL leaves it) is repairable."""
    writer = RecordingWriter(flush_period=0.3)
    path = writer.start(tmp_path / 't' / 'demo', metadata={'task': 't', 'demo_id': 'x'})
    for i in range(200):
        writer.put('/joint_states', JS, 10**9 + i * 10**6, cdr(i), seq=i + 1)
    mcap = path / f'{path.name}.mcap'
    t0 = time.monotonic()
    wait_for(lambda: mcap.stat().st_size > 200 * 1000, 1.0, what='the flushed chunk')
    assert time.monotonic() - t0 < 1.0
    snapshot = tmp_path / 'snap' / path.name
    shutil.copytree(path, snapshot)
    writer.stop()
    assert not (snapshot / 'metadata.yaml').exists()
    report = repair_bag(snapshot)
    assert report.repaired and report.messages == 200 and 'interrupted' in report.truncated
    assert positions(snapshot) == positions(path)
    assert bags.custom_data(snapshot)['demo_id'] == 'x'


@pytest.mark.parametrize('compress', [False, True])
def test_repair_of_a_cut_file_keeps_a_prefix(tmp_path: Path, compress: bool) -> None:
    rng = np.random.default_rng(4)
    writer = RecordingWriter(flush_period=0.05, compress=compress)
    path = writer.start(tmp_path / 't' / 'demo', metadata={'task': 't'})
    for i in range(600):
        writer.put('/joint_states', JS, 10**9 + i * 10**6, cdr(i), seq=i + 1)
        if i % 100 == 99:  # a few chunks
            time.sleep(0.1)
    writer.stop()
    mcap = path / f'{path.name}.mcap'
    data = mcap.read_bytes()
    for cut in sorted(rng.integers(100, len(data) - 1, size=4)):
        bag = tmp_path / f'cut{cut}' / path.name
        bag.mkdir(parents=True)
        (bag / f'{path.name}.mcap').write_bytes(data[:cut])
        report = repair_bag(bag, keep_original=True)
        got = positions(bag) if report.messages else []
        assert got == [float(i) for i in range(len(got))]  # a prefix, in order
        assert (bag / f'{path.name}.mcap.damaged').exists()
    # the whole file with only metadata.yaml missing is recovered completely
    whole = tmp_path / 'whole' / path.name
    whole.mkdir(parents=True)
    (whole / f'{path.name}.mcap').write_bytes(data)
    assert repair_bag(whole).messages == 600


def test_repair_refuses_what_is_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='not a bag directory'):
        repair_bag(tmp_path / 'missing')
    with pytest.raises(BagError, match='no .mcap file'):
        repair_bag(tmp_path)


FULL_DISK = r"""
import resource, signal, sys
sys.path[:0] = [sys.argv[2], sys.argv[3]]
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
from test_recording import cdr, JS
from lfd_ros.io.recording import RecordingWriter
writer = RecordingWriter(flush_period=0.05, min_free_bytes=0)
path = writer.start(sys.argv[1], metadata={'task': 't'})
resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))  # files may not grow past 300 kB
import time
for i in range(2000):
    writer.put('/joint_states', JS, i, cdr(i), seq=i + 1)
    if i % 200 == 0:
        time.sleep(0.06)
print('error during:', writer.error)
print('recording after error:', writer.recording)
summary = writer.stop()
print('summary error:', summary.error)
print('written:', sum(summary.counts.values()))
"""


def test_a_full_disk_is_reported_not_raised(tmp_path: Path) -> None:
    """Writes that fail (here: a file size limit, EFBIG) stop the recording with an error."""
    import subprocess
    import sys
    bag = tmp_path / 't' / 'demo'
    here = Path(__file__).parent
    out = subprocess.run([sys.executable, '-c', FULL_DISK, str(bag), str(here), str(here.parent)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = dict(line.split(': ', 1) for line in out.stdout.strip().splitlines())
    assert 'File too large' in lines['error during']
    assert lines['recording after error'] == 'False'
    assert 'File too large' in lines['summary error']
    written = int(lines['written'])
    assert 0 < written < 2000
    report = repair_bag(bag)  # what reached the disk is recoverable
    assert 0 < report.messages <= written
    assert positions(bag) == [float(i) for i in range(report.messages)]


def test_unknown_type_leaves_out_the_topic_only(tmp_path: Path) -> None:
    writer = RecordingWriter()
    path = writer.start(tmp_path / 'd', metadata={})
    for i in range(20):
        writer.put('/odd', 'nope_msgs/msg/Thing', i, b'\x00\x01\x00\x00', seq=i + 1)
        writer.put('/joint_states', JS, i, cdr(i), seq=i + 1)
    summary = writer.stop()
    assert summary.error == '' and summary.counts == {'/joint_states': 20}
    assert bags.custom_data(path)['recording']['skipped_topics'] == ['/odd']
    assert positions(path) == [float(i) for i in range(20)]


@pytest.mark.parametrize('compress', [False, True])
def test_bags_are_standard_mcap(tmp_path: Path, compress: bool) -> None:
    """What other tools (Foxglove, ros2 bag) rely on: profile ros2, ros2msg schemas, a summary."""
    from mcap.reader import make_reader

    writer = RecordingWriter(flush_period=0.05, compress=compress)
    path = writer.start(tmp_path / 'd', metadata={'task': 't'})
    for i in range(300):
        writer.put('/joint_states', JS, 10**9 + i, cdr(i), seq=i + 1)
        if i == 150:
            time.sleep(0.1)  # at least two chunks
    writer.stop()
    with (path / 'd.mcap').open('rb') as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 300
        assert len(summary.chunk_indexes) >= 2
        assert {c.compression for c in summary.chunk_indexes} == {'zstd' if compress else ''}
        (schema,) = summary.schemas.values()
        assert schema.name == JS and schema.encoding == 'ros2msg'
        (channel,) = summary.channels.values()
        assert channel.message_encoding == 'cdr' and channel.topic == '/joint_states'
        assert sum(1 for _ in reader.iter_messages()) == 300
