"""lfd_ros.io.demo_cache: a bag's features are read once, and again whenever the bag changes."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'core' / 'skills'))
from synthetic_task import grid_demos, write_bag  # noqa: E402

from lfd_ros.io import demo_cache  # noqa: E402
from lfd_ros.io.demos import load_demonstration  # noqa: E402


def same(a, b) -> bool:  # type: ignore[no-untyped-def]
    return (a.feature_names == b.feature_names and np.array_equal(a.features, b.features)
            and np.array_equal(a.t, b.t) and a.phase_names == b.phase_names
            and (a.phases is None) == (b.phases is None)
            and (a.phases is None or np.array_equal(a.phases, b.phases))
            and a.parameters == b.parameters and a.name == b.name)


def test_cached_features_equal_the_bag_and_follow_its_changes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / 'cache'
    monkeypatch.setenv('LFD_DEMO_CACHE', str(folder))
    d = grid_demos(2)[1]
    bag = write_bag(tmp_path / 'demo_1', d)
    first = load_demonstration(bag)
    assert len(list(folder.glob('*.npz'))) == 1
    again = load_demonstration(bag)
    assert same(first, again)
    # a cache entry is what is returned: a doctored one shows it (and proves the key is stable)
    [entry] = folder.glob('*.npz')
    with np.load(entry) as z:
        doctored = {k: z[k] for k in z.files}
    doctored['features'] = doctored['features'] + 1.0
    np.savez(entry, **doctored)
    assert np.allclose(load_demonstration(bag).features, first.features + 1.0)
    # the bag's data changes (a rewrite: new size or time): read again, a new entry
    data = [p for p in bag.iterdir() if p.name != 'metadata.yaml']
    st = data[0].stat()
    os.utime(data[0], ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert same(load_demonstration(bag), first)
    assert len(list(folder.glob('*.npz'))) == 2
    # another rate is another reading
    assert load_demonstration(bag, rate=50.0).n_samples < first.n_samples
    assert len(list(folder.glob('*.npz'))) == 3
    # an unreadable entry: the bag is read instead
    for p in folder.glob('*.npz'):
        p.write_bytes(b'not an npz')
    assert same(load_demonstration(bag), first)


def test_the_cache_can_be_turned_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('LFD_DEMO_CACHE', '0')
    assert demo_cache.cache_dir() is None
    bag = write_bag(tmp_path / 'demo_2', grid_demos(1)[0])
    assert load_demonstration(bag).n_samples > 0
    monkeypatch.setenv('LFD_DEMO_CACHE', str(tmp_path / 'c'))
    assert demo_cache.cache_dir() == tmp_path / 'c'


def test_pruning_keeps_the_newest(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(demo_cache, 'MAX_FILES', 5)
    monkeypatch.setattr(demo_cache, 'KEEP', 3)
    for i in range(6):
        p = tmp_path / f'{i}.npz'
        p.write_bytes(b'x')
        os.utime(p, ns=(i * 10**9, i * 10**9))
    demo_cache.prune(tmp_path)
    assert sorted(p.name for p in tmp_path.glob('*.npz')) == ['3.npz', '4.npz', '5.npz']
