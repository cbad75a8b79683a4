"""lfd_ros.core.dtw: the banded anti-diagonal kernel against the plain O(nm) recursion."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd_ros.core.dtw import (
    BACKENDS,
    DTW,
    DTWError,
    band_radius,
    c_available,
    dtw,
    dtw_batch,
    dtw_reference,
)

BANDS = [None, 0, 1, 3, 0.25]
FAST = ['numpy', pytest.param('c', marks=pytest.mark.skipif(not c_available(),
                                                           reason='no C compiler'))]


@pytest.mark.parametrize('backend', FAST)
@pytest.mark.parametrize('band', BANDS)
def test_fast_matches_reference_random(band: float | int | None, backend: str) -> None:
    rng = np.random.default_rng(42)
    for _ in range(40):
        n, m = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        x, y = rng.standard_normal(n), rng.standard_normal(m)
        if rng.random() < 0.3:  # many exact ties
            x, y = np.round(x), np.round(y)
        d0, p0 = dtw_reference(x, y, band=band)
        d1, p1 = dtw(x, y, band=band, backend=backend)
        assert d1 == pytest.approx(d0, rel=1e-12, abs=1e-12)
        np.testing.assert_array_equal(p1, p0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-5, 5), min_size=1, max_size=20),
       st.lists(st.floats(-5, 5), min_size=1, max_size=20),
       st.sampled_from(BANDS))
def test_fast_matches_reference_property(xs: list[float], ys: list[float],
                                         band: float | int | None) -> None:
    d0, p0 = dtw_reference(np.array(xs), np.array(ys), band=band)
    for backend in ['numpy'] + (['c'] if c_available() else []):
        d1, p1 = dtw(np.array(xs), np.array(ys), band=band, backend=backend)
        assert d1 == pytest.approx(d0, rel=1e-9, abs=1e-9)
        np.testing.assert_array_equal(p1, p0)


def test_path_is_a_valid_warping_path_inside_the_band() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.standard_normal(80), rng.standard_normal(60)
    d, path = dtw(x, y, band=5)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (79, 59)
    steps = np.diff(path, axis=0)
    assert ((steps >= 0) & (steps <= 1)).all() and (steps.sum(axis=1) >= 1).all()
    off = path[:, 1] - path[:, 0]
    assert off.min() >= -5 - 20 and off.max() <= 5
    assert d == pytest.approx(np.sqrt(((x[path[:, 0]] - y[path[:, 1]]) ** 2).sum()))


@pytest.mark.parametrize('backend', FAST)
def test_batch_rows_are_independent(backend: str) -> None:
    rng = np.random.default_rng(5)
    X, Y = rng.standard_normal((70, 50)), rng.standard_normal((70, 45))  # > one C block
    X[::3] = np.round(X[::3])
    res = dtw_batch(X, Y, band=0.2, backend=backend)
    for p in range(70):
        d0, p0 = dtw_reference(X[p], Y[p], band=0.2)
        assert res.distances[p] == pytest.approx(d0)
        np.testing.assert_array_equal(res.path(p), p0)


def test_dtaidistance_backend_same_distance() -> None:
    pytest.importorskip('dtaidistance')
    rng = np.random.default_rng(9)
    X, Y = rng.standard_normal((5, 120)), rng.standard_normal((5, 100))
    for band in [None, 10]:
        a = dtw_batch(X, Y, band=band)
        b = dtw_batch(X, Y, band=band, backend='dtaidistance')
        np.testing.assert_allclose(a.distances, b.distances, rtol=1e-9)


def test_identical_and_shifted_series() -> None:
    x = np.sin(np.linspace(0, 6, 200))
    assert dtw(x, x, band=0)[0] == 0.0
    core = np.sin(np.linspace(0, 6, 190))
    x = np.concatenate([np.full(10, core[0]), core])  # core delayed by 10 samples
    y = np.concatenate([core, np.full(10, core[-1])])
    assert dtw(x, y, band=12)[0] == pytest.approx(0.0, abs=1e-12)
    assert dtw(x, y, band=2)[0] > 0.1  # the band forbids the alignment


def test_estimator_and_errors() -> None:
    est = DTW(band=2).fit(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0]))
    xw, yw = est.warp(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0]))
    assert len(xw) == len(yw) == len(est.path_)
    with pytest.raises(ValueError, match='valid'):
        DTW(backend='nope')
    with pytest.raises(DTWError, match='empty'):
        dtw(np.zeros(0), np.zeros(3))
    with pytest.raises(DTWError, match='NaN'):
        dtw(np.array([np.nan, 1.0]), np.zeros(3))
    with pytest.raises(DTWError, match='band fraction'):
        band_radius(10, 10, 1.5)
    assert band_radius(100, 80, 0.1) == 10
    assert set(BACKENDS) >= {'numpy', 'c', 'auto', 'dtaidistance', 'reference'}


# ----------------------------------------------------------------- the kernel built at set-up

def _fresh(monkeypatch: pytest.MonkeyPatch, directory: object) -> None:
    """Load the kernel again, from ``directory``."""
    import lfd_ros.core.dtw as mod
    monkeypatch.setenv('LFD_DTW_KERNEL_DIR', str(directory))
    monkeypatch.setattr(mod, '_C_LIB', None)


@pytest.mark.skipif(shutil.which('cc') is None, reason='no C compiler')
def test_kernel_built_at_setup_is_loaded_and_matches_the_reference(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import lfd_ros.core.dtw as mod
    assert mod.main(['build', '--dir', str(tmp_path)]) == 0
    path = mod.kernel_path(tmp_path)
    assert path.exists()
    again, message = mod.build_kernel(tmp_path)        # up to date: nothing rebuilt
    assert again == path and 'up to date' in message
    _fresh(monkeypatch, tmp_path)
    assert c_available() and str(path) in mod.kernel_status()
    rng = np.random.default_rng(11)
    x, y = rng.standard_normal(40), rng.standard_normal(33)
    d0, p0 = dtw_reference(x, y, band=4)
    d1, p1 = dtw(x, y, band=4, backend='c')
    assert d1 == pytest.approx(d0, rel=1e-12)
    np.testing.assert_array_equal(p1, p0)


def test_nothing_is_compiled_at_run_time(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a kernel built at set-up, DTW runs on numpy and calls no compiler: ``$CC`` is
    a script that leaves a mark if it is ever run."""
    import lfd_ros.core.dtw as mod
    mark = tmp_path / 'compiler-was-run'
    cc = tmp_path / 'cc'
    cc.write_text(f'#!/bin/sh\ntouch {mark}\nexit 1\n')
    cc.chmod(0o755)
    monkeypatch.setenv('CC', str(cc))
    monkeypatch.setenv('PATH', str(tmp_path))
    empty = tmp_path / 'kernel'
    _fresh(monkeypatch, empty)
    assert not c_available()
    assert 'not built at set-up' in mod.kernel_status()
    x, y = np.arange(6.0), np.arange(8.0) * 0.5
    d_auto, p_auto = dtw(x, y, band=None)
    d_ref, p_ref = dtw_reference(x, y, band=None)
    assert d_auto == pytest.approx(d_ref) and np.array_equal(p_auto, p_ref)
    with pytest.raises(DTWError, match='make setup'):
        dtw(x, y, backend='c')
    assert not mark.exists() and not empty.exists()


def test_setup_step_without_a_compiler_says_so(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    import lfd_ros.core.dtw as mod
    path, message = mod.build_kernel(tmp_path, cc=str(tmp_path / 'no-such-cc'))
    assert path is None and 'no C compiler' in message and 'numpy' in message
    assert mod.main(['build', '--dir']) == 2
    assert 'usage' in capsys.readouterr().err
