r"""Dynamic time warping with a Sakoe–Chiba band: distance and warping path.

For series :math:`x \in \mathbb{R}^n`, :math:`y \in \mathbb{R}^m` the cumulative cost is
(Eq. (5) of [1]_, with the squared difference as local cost, as in [2]_)

.. math::

    D(i, j) = (x_i - y_j)^2 + \min\{D(i-1, j-1),\ D(i-1, j),\ D(i, j-1)\},
    \qquad D(0, 0) = (x_0 - y_0)^2,

over the cells of the Sakoe–Chiba band of radius :math:`r` (Eq. (16) of [1]_), widened by the
length difference so the end cell is always reachable:

.. math::

    -r - \max(0, n - m) \;\le\; j - i \;\le\; r + \max(0, m - n),

and the DTW distance is :math:`\sqrt{D(n-1, m-1)}` (the same cells and value as
``dtaidistance.dtw.distance(x, y, window=r + 1)``). The warping path is recovered by
backtracking from :math:`(n-1, m-1)` to :math:`(0, 0)`, taking on ties the diagonal step, then
:math:`(i-1, j)`, then :math:`(i, j-1)`.

Backends (:data:`BACKENDS`):

- ``numpy``: the recursion swept along anti-diagonals :math:`i + j = k`, whose cells only depend
  on diagonals :math:`k-1` and :math:`k-2`, vectorized over the cells of a diagonal *and* over a
  batch of series pairs of equal lengths (the features of one pair of demonstrations), so the
  Python loop runs :math:`n + m - 1` times per batch.
- ``c``: the same recursion in C, row by row over the band with the innermost loop over blocks
  of 64 pairs (vectorizable, the two band rows stay in cache). The source is in this module; it
  is compiled at set-up (``make setup`` runs ``python -m lfd_ros.core.dtw build``, with ``$CC``
  or ``cc``) into ``_dtw_kernel_<version>.so`` beside this module (``$LFD_DTW_KERNEL_DIR``
  instead), and loaded with ctypes, which releases the GIL, so threads run it in parallel.
  Nothing is compiled at run time: without the built kernel (no compiler at set-up) this
  backend raises :class:`DTWError` saying so, and :func:`kernel_status` tells why.
- ``auto`` (default): ``c`` when its kernel was built, else ``numpy``.
- ``dtaidistance``: the C implementation of [2]_, one call per series pair.
- ``reference``: the plain :math:`O(nm)` double loop (tests only).

References
----------
.. [1] H. Sakoe and S. Chiba, "Dynamic programming algorithm optimization for spoken word
   recognition", IEEE Trans. ASSP 26(1), 1978.
.. [2] W. Meert et al., DTAIDistance, https://github.com/wannesm/dtaidistance, v2.5.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import numpy as np

from lfd_ros.core.errors import ChoiceError, CoreError


class DTWError(CoreError):
    """Bad input to DTW (empty or non-finite series, bad band, unknown backend)."""


@dataclass(frozen=True)
class BatchDTW:
    """DTW of ``n_pairs`` series pairs of equal lengths ``(n, m)``.

    ``ii[p, :lengths[p]]`` and ``jj[p, :lengths[p]]`` hold the warping path of pair ``p`` from
    the end cell back to ``(0, 0)`` (backtracking order); :meth:`path` gives it forward.
    ``moments`` (``c`` backend, else None): per pair, the sums along the path of
    :math:`a = x_i - x_0`, :math:`b = y_j - y_0`, :math:`a^2`, :math:`b^2`, :math:`ab`.
    """

    distances: np.ndarray  # (n_pairs,)
    ii: np.ndarray  # (n_pairs, max_length) int
    jj: np.ndarray
    lengths: np.ndarray  # (n_pairs,) int
    moments: np.ndarray | None = None  # (n_pairs, 5)

    def path(self, p: int) -> np.ndarray:
        """Warping path of pair ``p``, ``(length, 2)`` from ``(0, 0)`` to ``(n-1, m-1)``."""
        k = int(self.lengths[p])
        return np.stack([self.ii[p, :k][::-1], self.jj[p, :k][::-1]], axis=1)


def band_radius(n: int, m: int, band: float | int | None) -> int | None:
    """Band radius in samples: None (no band), an int (samples) or a float in (0, 1]
    (fraction of the longer series).

    Raises:
        DTWError: a band fraction outside (0, 1], or a negative band radius.
    """
    if band is None:
        return None
    if isinstance(band, (int, np.integer)) and not isinstance(band, bool):
        if band < 0:
            msg = f'band radius must be >= 0, got {band}'
            raise DTWError(msg)
        return int(band)
    frac = float(band)
    if not 0.0 < frac <= 1.0:
        msg = f'band fraction must be in (0, 1], got {frac}'
        raise DTWError(msg)
    return int(math.ceil(frac * max(n, m)))


def _offsets(n: int, m: int, r: int | None) -> tuple[int, int]:
    """Lowest and highest allowed ``j - i``."""
    if r is None:
        return -(n - 1), m - 1
    return -r - max(0, n - m), r + max(0, m - n)


def _check_pair(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if X.ndim == 1:
        X = X[None, :]
    if Y.ndim == 1:
        Y = Y[None, :]
    if X.ndim != 2 or Y.ndim != 2 or X.shape[0] != Y.shape[0]:
        msg = (f'expected two batches (n_pairs, n) and (n_pairs, m) of series, got shapes '
               f'{X.shape} and {Y.shape}')
        raise DTWError(msg)
    if X.shape[1] == 0 or Y.shape[1] == 0:
        msg = f'cannot align an empty series (lengths {X.shape[1]} and {Y.shape[1]})'
        raise DTWError(msg)
    if not (np.isfinite(X).all() and np.isfinite(Y).all()):
        msg = 'DTW input contains NaN or inf'
        raise DTWError(msg)
    return X, Y


# --------------------------------------------------------------------------- reference


def dtw_reference(x: np.ndarray, y: np.ndarray, *, band: float | int | None = None
                  ) -> tuple[float, np.ndarray]:
    """Plain :math:`O(nm)` DTW: ``(distance, path (length, 2))``. Slow: for tests."""
    X, Y = _check_pair(x, y)
    xs, ys = X[0].tolist(), Y[0].tolist()
    n, m = len(xs), len(ys)
    lo, hi = _offsets(n, m, band_radius(n, m, band))
    inf = math.inf
    D = [[inf] * m for _ in range(n)]
    for i in range(n):
        for j in range(m):
            if not lo <= j - i <= hi:
                continue
            c = (xs[i] - ys[j]) ** 2
            if i == 0 and j == 0:
                D[i][j] = c
                continue
            best = min(D[i - 1][j - 1] if i and j else inf, D[i - 1][j] if i else inf,
                       D[i][j - 1] if j else inf)
            D[i][j] = c + best
    i, j = n - 1, m - 1
    path = [(i, j)]
    while i or j:
        diag = D[i - 1][j - 1] if i and j else inf
        up = D[i - 1][j] if i else inf
        left = D[i][j - 1] if j else inf
        if diag <= min(up, left):
            i, j = i - 1, j - 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
        path.append((i, j))
    return math.sqrt(D[n - 1][m - 1]), np.array(path[::-1], dtype=int)


# --------------------------------------------------------------------------- numpy


def _numpy_batch(X: np.ndarray, Y: np.ndarray, r: int | None) -> BatchDTW:
    n, m = X.shape[1], Y.shape[1]
    distances, dirs, los = _numpy_fill(X, Y, r)
    ii, jj, lengths = _numpy_backtrack(dirs, los, n, m)
    return BatchDTW(distances=distances, ii=ii, jj=jj, lengths=lengths)


def _numpy_fill(X: np.ndarray, Y: np.ndarray,
                r: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cumulative-cost recursion of every pair at once, anti-diagonal by anti-diagonal:
    the distances ``(d,)``, each cell's step (0 diagonal, 1 up, 2 left;
    ``(n + m - 1, width, d)``) and each anti-diagonal's first row."""
    d, n = X.shape
    m = Y.shape[1]
    lo_off, hi_off = _offsets(n, m, r)
    # layouts (sample, pair): the cells of one diagonal are one contiguous block
    Xt = np.ascontiguousarray(X.T)
    Yrt = np.ascontiguousarray(Y[:, ::-1].T)
    inf = np.inf
    # diagonal buffers indexed by i + 1 (position 0 is the i = -1 guard)
    bufs = [np.full((n + 2, d), inf) for _ in range(3)]
    n_diag = n + m - 1
    ks = np.arange(n_diag)
    # cells (i, k - i) with lo_off <= k - 2 i <= hi_off and inside the grid
    los = np.maximum.reduce([np.zeros(n_diag, dtype=np.int64), ks - m + 1, -((hi_off - ks) // 2)])
    his = np.minimum.reduce([np.full(n_diag, n - 1, dtype=np.int64), ks, (ks - lo_off) // 2])
    width = max(int((his - los).max()) + 1, 1)
    dirs = np.zeros((n_diag, width, d), dtype=np.uint8)
    c = np.empty((width, d))
    m1 = np.empty((width, d))
    flag = np.empty((width, d), dtype=bool)
    for k in range(n_diag):
        lo, hi = int(los[k]), int(his[k])
        L = hi - lo + 1
        cur, prev1, prev2 = bufs[k % 3], bufs[(k - 1) % 3], bufs[(k - 2) % 3]
        if L <= 0:
            cur.fill(inf)
            continue
        cc = c[:L]
        np.subtract(Xt[lo:hi + 1], Yrt[m - 1 - k + lo:m - k + hi], out=cc)
        np.multiply(cc, cc, out=cc)
        out = cur[lo + 1:hi + 2]
        if k == 0:
            out[:] = cc
        else:
            up = prev1[lo:hi + 1]        # (i - 1, j)
            left = prev1[lo + 1:hi + 2]  # (i, j - 1)
            diag = prev2[lo:hi + 1]      # (i - 1, j - 1)
            mm = m1[:L]
            fl = flag[:L]
            dk = dirs[k, :L]
            np.minimum(up, left, out=mm)
            # 0: diagonal, 1: up, 2: left (ties: diagonal, then up)
            np.greater(up, left, out=fl)
            np.add(fl, 1, out=dk, casting='unsafe')
            np.greater(diag, mm, out=fl)
            np.multiply(dk, fl, out=dk)
            np.minimum(mm, diag, out=mm)
            np.add(cc, mm, out=out)
        cur[lo] = inf
        cur[hi + 2] = inf
    distances = np.sqrt(bufs[(n_diag - 1) % 3][n])
    return distances, dirs, los


def _numpy_backtrack(dirs: np.ndarray, los: np.ndarray, n: int,
                     m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorized backtracking of every pair at once from the steps of :func:`_numpy_fill`:
    the paths' rows and columns ``(d, length)`` (padded) and each path's length."""
    d = dirs.shape[2]
    max_len = n + m - 1
    ii = np.zeros((d, max_len), dtype=np.int64)
    jj = np.zeros((d, max_len), dtype=np.int64)
    lengths = np.zeros(d, dtype=np.int64)
    i = np.full(d, n - 1, dtype=np.int64)
    j = np.full(d, m - 1, dtype=np.int64)
    cols = np.arange(d)
    active = np.ones(d, dtype=bool)
    step = 0
    while True:
        ii[:, step] = i
        jj[:, step] = j
        lengths += active
        active &= (i > 0) | (j > 0)
        if not active.any():
            break
        diag_k = i + j  # each pair's anti-diagonal
        code = dirs[diag_k, i - los[diag_k], cols]
        i = i - (active & (code != 2))
        j = j - (active & (code != 1))
        step += 1
    return ii[:, :step + 1], jj[:, :step + 1], lengths


# --------------------------------------------------------------------------- dtaidistance


def _dtaidistance_batch(X: np.ndarray, Y: np.ndarray, r: int | None) -> BatchDTW:
    try:
        from dtaidistance import dtw as dtai
    except ImportError:
        msg = 'the dtaidistance backend needs the dtaidistance package'
        raise DTWError(msg) from None
    d, n = X.shape
    window = None if r is None else r + 1
    paths = []
    dist = np.empty(d)
    for p in range(d):
        path, dd = dtai.warping_path_fast(np.ascontiguousarray(X[p]), np.ascontiguousarray(Y[p]),
                                          include_distance=True, window=window)
        paths.append(np.asarray(path, dtype=np.int64)[::-1])
        dist[p] = dd
    lengths = np.array([len(p) for p in paths], dtype=np.int64)
    ii = np.zeros((d, int(lengths.max())), dtype=np.int64)
    jj = np.zeros_like(ii)
    for p, path in enumerate(paths):
        ii[p, :len(path)] = path[:, 0]
        jj[p, :len(path)] = path[:, 1]
    return BatchDTW(distances=dist, ii=ii, jj=jj, lengths=lengths)


def _reference_batch(X: np.ndarray, Y: np.ndarray, r: int | None) -> BatchDTW:
    results = [dtw_reference(x, y, band=r) for x, y in zip(X, Y, strict=False)]
    lengths = np.array([len(p) for _, p in results], dtype=np.int64)
    ii = np.zeros((len(results), int(lengths.max())), dtype=np.int64)
    jj = np.zeros_like(ii)
    for p, (_, path) in enumerate(results):
        ii[p, :len(path)] = path[::-1, 0]
        jj[p, :len(path)] = path[::-1, 1]
    return BatchDTW(distances=np.array([dd for dd, _ in results]), ii=ii, jj=jj,
                    lengths=lengths)


# --------------------------------------------------------------------------- compiled C

_C_SOURCE = r"""
#include <stdlib.h>
#include <math.h>
#include <stdint.h>
/* Banded DTW of d series pairs at once: Xt (n x d) and Yt (m x d), pair p in column p. Row by
   row over the band, the innermost loop runs over the pairs (contiguous, vectorizable). Keeps D
   of the current and previous rows and the step into each band cell (0 diagonal, 1 up, 2 left;
   ties in this order); then backtracks each pair from (n-1, m-1) to (0, 0).
   Returns 0, or -1 if out of memory. */
int dtw_batch(const double *Xt, const double *Yt, int64_t d, int64_t n, int64_t m,
              int64_t lo_off, int64_t hi_off, double *dist, int64_t *ii, int64_t *jj,
              int64_t *lengths, double *mom) {
    const int64_t B = 64;
    int64_t W = hi_off - lo_off + 1, cap = n + m - 1;
    double *prev = malloc(sizeof(double) * W * B), *cur = malloc(sizeof(double) * W * B);
    double *infs = malloc(sizeof(double) * d);
    uint8_t *dirs = malloc((size_t)n * (size_t)W * (size_t)d);
    if (!prev || !cur || !infs || !dirs) {
        free(prev); free(cur); free(infs); free(dirs); return -1;
    }
    for (int64_t p = 0; p < d; ++p) infs[p] = INFINITY;
    /* blocks of B pairs keep the two band rows in cache */
    for (int64_t p0 = 0; p0 < d; p0 += B) {
    int64_t db = d - p0 < B ? d - p0 : B;
    for (int64_t q = 0; q < W * db; ++q) prev[q] = INFINITY;
    for (int64_t i = 0; i < n; ++i) {
        int64_t base = i + lo_off;               /* j of band slot 0 in row i */
        int64_t jlo = base < 0 ? 0 : base;
        int64_t jhi = i + hi_off > m - 1 ? m - 1 : i + hi_off;
        const double *x = Xt + i * d + p0;
        for (int64_t q = 0; q < (jlo - base) * db; ++q) cur[q] = INFINITY;
        for (int64_t q = (jhi - base + 1) * db; q < W * db; ++q) cur[q] = INFINITY;
        for (int64_t j = jlo; j <= jhi; ++j) {
            int64_t k = j - base;
            const double *y = Yt + j * d + p0;
            /* previous row: column j is slot k + 1, column j - 1 is slot k */
            const double *restrict up = (i > 0 && k + 1 < W) ? prev + (k + 1) * db : infs;
            const double *restrict dg = (i > 0 && j > 0) ? prev + k * db : infs;
            const double *restrict lf = (j > jlo) ? cur + (k - 1) * db : infs;
            double *restrict out = cur + k * db;
            uint8_t *restrict code = dirs + ((size_t)i * (size_t)W + (size_t)k) * (size_t)d + p0;
            if (i == 0 && j == 0) {
                for (int64_t p = 0; p < db; ++p) {
                    double c = x[p] - y[p];
                    out[p] = c * c;
                    code[p] = 0;
                }
                continue;
            }
            for (int64_t p = 0; p < db; ++p) {
                double c = x[p] - y[p];
                double u = up[p], l = lf[p], g = dg[p];
                double mm = u <= l ? u : l;
                uint8_t cd = u <= l ? 1 : 2;
                cd = g <= mm ? 0 : cd;
                mm = g <= mm ? g : mm;
                out[p] = c * c + mm;
                code[p] = cd;
            }
        }
        double *t = prev; prev = cur; cur = t;
    }
    const double *last = prev + ((m - 1) - (n - 1 + lo_off)) * db;
    for (int64_t p = 0; p < db; ++p) dist[p0 + p] = sqrt(last[p]);
    }
    for (int64_t p = 0; p < d; ++p) {
        int64_t i = n - 1, j = m - 1, L = 0;
        int64_t *pi = ii + p * cap, *pj = jj + p * cap;
        /* moments of the aligned values along the path, shifted by the first values */
        double x0 = Xt[p], y0 = Yt[p], sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
        for (;;) {
            pi[L] = i; pj[L] = j; ++L;
            double a = Xt[i * d + p] - x0, b = Yt[j * d + p] - y0;
            sa += a; sb += b; saa += a * a; sbb += b * b; sab += a * b;
            if (i == 0 && j == 0) break;
            uint8_t cd = dirs[((size_t)i * (size_t)W + (size_t)(j - (i + lo_off))) * (size_t)d
                              + (size_t)p];
            if (cd != 2) --i;
            if (cd != 1) --j;
        }
        lengths[p] = L;
        mom[5 * p] = sa; mom[5 * p + 1] = sb; mom[5 * p + 2] = saa; mom[5 * p + 3] = sbb;
        mom[5 * p + 4] = sab;
    }
    free(prev); free(cur); free(infs); free(dirs);
    return 0;
}
"""

_C_LIB: object = None
_C_STATUS = ''


def kernel_tag() -> str:
    """Version of the compiled kernel: a hash of :data:`_C_SOURCE` and the machine type."""
    import hashlib
    import platform
    return hashlib.sha1((_C_SOURCE + platform.machine()).encode()).hexdigest()[:12]


def kernel_dir() -> Path:
    """Where set-up puts the compiled kernel: ``$LFD_DTW_KERNEL_DIR``, else beside this module."""
    env = os.environ.get('LFD_DTW_KERNEL_DIR')
    return Path(env) if env else Path(__file__).resolve().parent


def kernel_path(directory: Path | None = None) -> Path:
    """The compiled kernel of this source version (it may not exist)."""
    return (directory or kernel_dir()) / f'_dtw_kernel_{kernel_tag()}.so'


def build_kernel(directory: Path | None = None, cc: str | None = None) -> tuple[Path | None, str]:
    """Compile :data:`_C_SOURCE` into :func:`kernel_path` (set-up only: nothing compiles at run
    time). Returns ``(path, message)``, path None when there is no C compiler or it fails (DTW
    then uses the numpy backend). Up to date: nothing is done."""
    import shutil
    import subprocess
    import tempfile
    out = kernel_path(directory)
    if out.exists():
        return out, f'DTW kernel up to date: {out}'
    name = cc or os.environ.get('CC') or 'cc'
    exe = shutil.which(name) or (shutil.which('gcc') if cc is None and 'CC' not in os.environ
                                 else None)
    if exe is None:
        return None, (f'no C compiler ({name!r} not found): the DTW kernel is not built and DTW '
                      'uses its numpy backend (about 5x slower, bench_dtw.py); install one (e.g. '
                      '"apt-get install gcc") and re-run "make setup"')
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        src = Path(tmp) / 'dtw.c'
        src.write_text(_C_SOURCE)
        lib = Path(tmp) / 'dtw.so'
        base = [exe, '-O3', '-std=c99', '-shared', '-fPIC', '-o', str(lib), str(src), '-lm']
        err = ''
        for cmd in (base[:2] + ['-march=native'] + base[2:], base):
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
            except (OSError, subprocess.SubprocessError) as exc:
                err = str(exc)
                continue
            if proc.returncode == 0:
                break
            err = (proc.stderr.strip().splitlines() or [f'exit {proc.returncode}'])[-1]
        else:
            return None, (f'compiling the DTW kernel with {exe} failed ({err}): DTW uses its '
                          'numpy backend')
        os.replace(lib, out)
    for old in out.parent.glob('_dtw_kernel_*.so'):         # earlier source versions
        if old != out:
            old.unlink(missing_ok=True)
    return out, f'DTW kernel built: {out}'


def _compiled() -> object | None:
    """The C kernel built at set-up, loaded with ctypes (None: not built; never compiled here)."""
    global _C_LIB, _C_STATUS
    if _C_LIB is not None:
        return _C_LIB or None
    import ctypes
    _C_LIB = False
    path = kernel_path()
    if not path.exists():
        _C_STATUS = (f'the C DTW kernel was not built at set-up ({path.name} missing in '
                     f'{path.parent}): run "make setup" with a C compiler '
                     '(or "python -m lfd_ros.core.dtw build")')
        return None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        _C_STATUS = f'the C DTW kernel {path} does not load ({exc}): re-run "make setup"'
        return None
    f = lib.dtw_batch
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags='C_CONTIGUOUS')
    ip = np.ctypeslib.ndpointer(dtype=np.int64, flags='C_CONTIGUOUS')
    i64 = ctypes.c_int64
    f.argtypes = [dp, dp, i64, i64, i64, i64, i64, dp, ip, ip, ip, dp]
    f.restype = ctypes.c_int
    _C_LIB = lib
    _C_STATUS = f'C DTW kernel {path}'
    return lib


def c_available() -> bool:
    """Whether the C backend can be used (its kernel was built at set-up)."""
    return _compiled() is not None


def kernel_status() -> str:
    """One line: the C kernel in use, or why the numpy backend is used instead."""
    _compiled()
    return _C_STATUS


def _c_batch(X: np.ndarray, Y: np.ndarray, r: int | None) -> BatchDTW:
    lib = _compiled()
    if lib is None:
        msg = f'{kernel_status()}; or use backend="numpy"'
        raise DTWError(msg)
    d, n = X.shape
    m = Y.shape[1]
    lo_off, hi_off = _offsets(n, m, r)
    cap = n + m - 1
    dist = np.empty(d)
    ii = np.zeros((d, cap), dtype=np.int64)
    jj = np.zeros((d, cap), dtype=np.int64)
    lengths = np.empty(d, dtype=np.int64)
    moments = np.empty((d, 5))
    status = lib.dtw_batch(  # type: ignore[attr-defined]
        np.ascontiguousarray(X.T), np.ascontiguousarray(Y.T), d, n, m, lo_off, hi_off, dist,
        ii, jj, lengths, moments)
    if status != 0:
        msg = f'out of memory aligning series of lengths {n} and {m}'
        raise DTWError(msg)
    k = int(lengths.max())
    return BatchDTW(distances=dist, ii=ii[:, :k], jj=jj[:, :k], lengths=lengths,
                    moments=moments)


#: backend name -> ``(X (n_pairs, n), Y (n_pairs, m), radius | None) -> BatchDTW``
BACKENDS: dict[str, Callable[[np.ndarray, np.ndarray, int | None], BatchDTW]] = {
    'numpy': _numpy_batch,
    'c': _c_batch,
    'dtaidistance': _dtaidistance_batch,
    'reference': _reference_batch,
}


def _auto_batch(X: np.ndarray, Y: np.ndarray, r: int | None) -> BatchDTW:
    return (_c_batch if c_available() else _numpy_batch)(X, Y, r)


BACKENDS['auto'] = _auto_batch


def _backend(name: str) -> Callable[[np.ndarray, np.ndarray, int | None], BatchDTW]:
    try:
        return BACKENDS[name]
    except KeyError:
        msg = f'unknown DTW backend {name!r}; valid: {sorted(BACKENDS)}'
        raise ChoiceError(msg) from None


def dtw_batch(X: np.ndarray, Y: np.ndarray, *, band: float | int | None = None,
              backend: str = 'auto') -> BatchDTW:
    """DTW of each row of ``X (n_pairs, n)`` with the same row of ``Y (n_pairs, m)``."""
    fn = _backend(backend)
    X, Y = _check_pair(X, Y)
    return fn(X, Y, band_radius(X.shape[1], Y.shape[1], band))


def dtw(x: np.ndarray, y: np.ndarray, *, band: float | int | None = None,
        backend: str = 'auto') -> tuple[float, np.ndarray]:
    """DTW distance and forward path ``(length, 2)`` of two 1-D series."""
    res = dtw_batch(np.asarray(x, dtype=float)[None, :], np.asarray(y, dtype=float)[None, :],
                    band=band, backend=backend)
    return float(res.distances[0]), res.path(0)


def dtw_distance(x: np.ndarray, y: np.ndarray, *, band: float | int | None = None,
                 backend: str = 'auto') -> float:
    return dtw(x, y, band=band, backend=backend)[0]


class DTW:
    """DTW as an estimator: ``DTW(band=0.1).fit(x, y).distance_``, ``.path_``.

    Args:
        band: Sakoe–Chiba radius: None (no band), int (samples), float (fraction of the
            longer series).
        backend: a key of :data:`BACKENDS`.
    """

    def __init__(self, *, band: float | int | None = 0.1, backend: str = 'auto') -> None:
        _backend(backend)
        self.band = band
        self.backend = backend

    def fit(self, x: np.ndarray, y: np.ndarray) -> Self:
        self.distance_, self.path_ = dtw(x, y, band=self.band, backend=self.backend)
        return self

    def warp(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``x`` and ``y`` resampled along the fitted path (equal lengths)."""
        return np.asarray(x)[self.path_[:, 0]], np.asarray(y)[self.path_[:, 1]]


def main(argv: list[str] | None = None) -> int:
    """``python -m lfd_ros.core.dtw build [--dir DIR]``: compile the C kernel (set-up step).

    Exit 0 also without a compiler (one line saying DTW uses numpy then); 2 on bad usage."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] != 'build' or len(args) not in (1, 3) or (
            len(args) == 3 and args[1] != '--dir'):
        print('usage: python -m lfd_ros.core.dtw build [--dir DIR]', file=sys.stderr)
        return 2
    directory = Path(args[2]) if len(args) == 3 else None
    current = kernel_path(directory).exists()
    path, message = build_kernel(directory)
    if not current:                                 # silent when already up to date
        print(f'setup: {message}', file=sys.stdout if path else sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
