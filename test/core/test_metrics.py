"""TCPDBench metrics: its doctests, and the covering against a slow set-based reference."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd_ros.core.errors import SegmentationError
from lfd_ros.core.metrics import covering, f_measure, f_measure_pr, true_positives


def test_f_measure_doctests() -> None:
    assert f_measure({1: [10, 20], 2: [11, 20], 3: [10], 4: [0, 5]}, [10, 20]) == 1.0
    assert f_measure({1: [], 2: [10], 3: [50]}, [10]) == 0.9090909090909091
    assert f_measure({1: [], 2: [10], 3: [50]}, []) == 0.8


def test_covering_doctests() -> None:
    assert covering({1: [10, 20], 2: [10], 3: [0, 5]}, [10, 20], 45) == 0.7962962962962963
    assert covering({1: [], 2: [10], 3: [40]}, [10], 45) == 0.7954144620811286
    assert covering({1: [], 2: [10], 3: [40]}, [], 45) == 0.8189300411522634


def test_true_positives_no_double_counting() -> None:
    assert true_positives({1, 10, 20, 23}, {3, 8, 20}) == {1, 10, 20}
    assert true_positives({1, 10, 20, 23}, {1, 3, 5, 8, 20}) == {1, 10, 20}
    assert true_positives(set(), {1, 2, 3}) == set()
    assert true_positives({1, 2, 3}, set()) == set()


def test_margin_and_pr() -> None:
    f, p, r = f_measure_pr({'a': [100]}, [90], margin=5)
    assert (p, r) == (0.5, 0.5) and f == 0.5
    assert f_measure({'a': [100]}, [90], margin=10) == 1.0


def _slow_partition(locs: list[int], n: int) -> list[set[int]]:
    parts, cur = [], set()
    cps = sorted(set(locs))
    for i in range(n):
        if i in cps and cur:
            parts.append(cur)
            cur = set()
        cur.add(i)
    parts.append(cur)
    return parts


def _slow_covering(ann: dict[int, list[int]], pred: list[int], n: int) -> float:
    px = _slow_partition(pred, n)
    cs = []
    for locs in ann.values():
        c = 0.0
        for r in _slow_partition(locs, n):
            c += len(r) * max(len(r & q) / len(r | q) for q in px)
        cs.append(c / n)
    return sum(cs) / len(cs)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 60).flatmap(lambda n: st.tuples(
    st.just(n),
    st.dictionaries(st.integers(0, 3), st.lists(st.integers(0, n - 1), max_size=5),
                    min_size=1, max_size=3),
    st.lists(st.integers(0, n - 1), max_size=6))))
def test_covering_matches_set_reference(case: tuple[int, dict[int, list[int]], list[int]]) -> None:
    n, ann, pred = case
    assert covering(ann, pred, n) == pytest.approx(_slow_covering(ann, pred, n), abs=1e-12)


def test_bad_inputs() -> None:
    with pytest.raises(SegmentationError, match='annotations'):
        f_measure({}, [1])
    with pytest.raises(SegmentationError, match='n_obs'):
        covering({1: [2]}, [1], 0)
