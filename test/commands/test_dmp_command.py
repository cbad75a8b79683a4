"""``lfd dmp`` on plain demonstration files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np


def lfd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'lfd_ros.cli', *args], capture_output=True,
                          text=True, timeout=60)


def write_demo(path: Path, shift: float, n: int = 400) -> np.ndarray:
    t = np.linspace(0, 1.0, n)
    s = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    y = np.column_stack([shift + s, 2 * s - shift, 0.5 * np.sin(np.pi * s) ** 2])
    np.savetxt(path, np.column_stack([t, y]), delimiter=',', header='t,a,b,c', comments='')
    return y


def test_fits_and_writes_rollout_from_mean_start_to_mean_goal(tmp_path: Path) -> None:
    y1 = write_demo(tmp_path / 'd1.csv', 0.0)
    y2 = write_demo(tmp_path / 'd2.csv', 0.2)
    out = tmp_path / 'out.csv'
    r = lfd('dmp', str(tmp_path / 'd1.csv'), str(tmp_path / 'd2.csv'), '--basis', '30',
            '--out', str(out))
    assert r.returncode == 0, r.stderr
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    np.testing.assert_allclose(data[0, 1:], (y1[0] + y2[0]) / 2, atol=1e-9)
    np.testing.assert_allclose(data[-1, 1:], (y1[-1] + y2[-1]) / 2, atol=0.02)
    mean = (y1 + y2) / 2
    assert np.max(np.abs(data[:, 1:] - mean)) < 0.01 * np.ptp(mean, axis=0).max() + 1e-3
    r = lfd('dmp', str(tmp_path / 'd1.csv'), '--out', str(out), '--start', '1', '1', '1',
            '--goal', '2', '3', '4')
    assert r.returncode == 0, r.stderr
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    np.testing.assert_allclose(data[0, 1:], [1, 1, 1])


def test_bad_input_is_one_readable_line(tmp_path: Path) -> None:
    write_demo(tmp_path / 'd1.csv', 0.0)
    r = lfd('dmp', str(tmp_path / 'd1.csv'), '--out', str(tmp_path / 'o.csv'), '--goal', '1')
    assert r.returncode == 2
    assert 'goal has 1 values, the DMP has 3 dimensions' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = lfd('dmp', str(tmp_path / 'missing.csv'), '--out', str(tmp_path / 'o.csv'))
    assert r.returncode == 2 and 'no such file' in r.stderr


def test_npy_in_and_out_and_conditional_follows_the_start(tmp_path: Path) -> None:
    """Demonstrations whose shape depends on their start: the conditional DMP (default) rolled
    out from a new start is closer to the matching demonstration than the joint fit."""
    t = np.linspace(0, 1.0, 300)
    s = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    files = []
    for k, a in enumerate((-1.0, -0.5, 0.0, 0.5, 1.0)):
        y = np.column_stack([a * (1 - s), a * np.sin(np.pi * s) + s])
        np.save(tmp_path / f'd{k}.npy', np.column_stack([t, y]))
        files.append(str(tmp_path / f'd{k}.npy'))
    a = 0.75
    truth = np.column_stack([a * (1 - s), a * np.sin(np.pi * s) + s])
    err = {}
    for method in ('conditional', 'joint'):
        out = tmp_path / f'{method}.npy'
        r = lfd('dmp', *files, '--out', str(out), '--method', method, '--start',
                str(truth[0, 0]), str(truth[0, 1]), '--goal', str(truth[-1, 0]),
                str(truth[-1, 1]))
        assert r.returncode == 0, r.stderr
        data = np.load(out)
        assert data.shape == (300, 3) and not (tmp_path / f'{method}.npy.part').exists()
        np.testing.assert_allclose(data[0, 1:], truth[0], atol=1e-9)
        err[method] = float(np.max(np.abs(data[:, 1:] - truth)))
    assert err['conditional'] < 0.05 < err['joint'], err
    np.save(tmp_path / 'bad.npy', np.arange(5.0))
    r = lfd('dmp', str(tmp_path / 'bad.npy'), '--out', str(tmp_path / 'o.csv'))
    assert r.returncode == 2 and 'time column' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
