r"""DMPs from several demonstrations: time alignment, then weights conditioned on the start.

A DMP fitted to several demonstrations at once (or to their sample-by-sample mean) averages
shapes that are not in step: where one demonstration is already turning and another is not,
the average cuts the corner. And one set of weights ignores that the shape of a demonstration
depends on where it started. :class:`ConditionalDMP` fixes both:

1. **Time alignment** (:func:`align_demonstrations`): every demonstration is aligned with a
   reference (the medoid: the one with the least total DTW distance to the others) by dynamic
   time warping with the Euclidean local cost,
   :math:`D(i, j) = \lVert a_i - b_j\rVert + \min(D(i-1, j-1), D(i-1, j), D(i, j-1))`; the
   warping path, averaged per reference sample, smoothed (a moving average over 1/20 of the
   series) and made increasing, is a time warp :math:`\phi_k(s)`, and the demonstration is
   resampled at :math:`y_k(\phi_k(s))` on the reference's time grid (duration: the mean
   demonstrated duration).
2. **Per-demonstration weights**: one DMP fit (Eqs. (6)-(8) of the project's paper, see
   :class:`~lfd_ros.core.dmp.discrete.DMP`) per aligned demonstration, :math:`W_k`.
3. **Conditioning on the start** (ProMP-style, Paraschos et al. 2013): the weights are a
   linear function of the start offset, :math:`W_k \approx A + \sum_i B_i (y_{0,k} -
   \bar y_0)_i` (and of the goal offset when the goals differ), fitted by ridge regression
   whose strength :math:`\alpha` is chosen by leave-one-demonstration-out cross-validation of
   the rollouts: for each :math:`\alpha`, each demonstration in turn is left out, the weights
   are regressed on the others, the DMP is rolled out from the left-out start to its goal, and
   the mean squared position error against it, at the same times, is summed. This is the mean of
   the Gaussian of the weights given the start when weights and start are jointly Gaussian,
   with the covariance regularized. A rollout from a new start uses the weights predicted for
   it; with fewer than 3 demonstrations, or ``condition=False``, the mean of the aligned
   weights.

References
----------
.. [1] A. Paraschos, C. Daniel, J. Peters and G. Neumann, "Probabilistic movement
   primitives", NeurIPS 2013.
.. [2] H. Sakoe and S. Chiba, "Dynamic programming algorithm optimization for spoken word
   recognition", IEEE Trans. ASSP 26(1), 1978.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lfd_ros.core.dmp.discrete import DMP, Trajectory, as_demos, check_vector
from lfd_ros.core.dmp.errors import DMPError, NotFittedError

FloatArray = NDArray[np.float64]
ALPHAS = tuple(10.0 ** np.arange(-4, 4.5, 0.5))


def dtw_path(a: FloatArray, b: FloatArray) -> tuple[float, NDArray[np.int64]]:
    """``(total cost, forward path (length, 2))`` of DTW between ``a (n, d)`` and ``b (m, d)``
    with the Euclidean local cost (see the module docstring); anti-diagonals vectorized."""
    n, m = a.shape[0], b.shape[0]
    cost = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2))
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        acc[i, j] = cost[i - 1, j - 1] + np.minimum(np.minimum(acc[i - 1, j - 1],
                                                               acc[i - 1, j]), acc[i, j - 1])
    i, j = n, m
    path = [(n - 1, m - 1)]
    while (i, j) != (1, 1):
        cand = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min(cand, key=lambda s: acc[s])
        path.append((i - 1, j - 1))
    return float(acc[n, m]), np.array(path[::-1], dtype=np.int64)


def mean_dtw_distance(a: ArrayLike, b: ArrayLike) -> float:
    """DTW cost divided by the warping path's length: the mean distance of matched points."""
    a2 = np.asarray(a, dtype=float)
    a2 = a2.reshape(len(a2), -1)
    b2 = np.asarray(b, dtype=float)
    b2 = b2.reshape(len(b2), -1)
    total, path = dtw_path(a2, b2)
    return total / len(path)


def _subsample(y: FloatArray, max_len: int) -> tuple[FloatArray, int]:
    step = max(1, int(np.ceil(len(y) / max_len)))
    return y[::step], step


def align_demonstrations(t: Sequence[ArrayLike], y: Sequence[ArrayLike], *,
                         reference: int | None = None, max_len: int = 400
                         ) -> tuple[FloatArray, list[FloatArray], int]:
    """``(t_common, aligned positions, reference index)``: each demonstration time-warped onto
    the reference's grid (see the module docstring). DTW runs on at most ``max_len`` samples
    of each (subsampled), the warp is interpolated back to full rate.

    Raises:
        DMPError: ``reference`` is not the index of a demonstration.
    """
    demos = as_demos(list(t), list(y))
    k = len(demos)
    subs = [_subsample(yj, max_len) for _, yj in demos]
    paths: dict[tuple[int, int], NDArray[np.int64]] = {}
    if reference is None:
        reference = _medoid(subs, paths)
    if not 0 <= reference < k:
        msg = f'reference {reference} out of range for {k} demonstrations'
        raise DMPError(msg)
    t_ref, y_ref = demos[reference]
    n_ref = len(t_ref)
    dur = float(np.mean([tj[-1] for tj, _ in demos]))
    t_common = t_ref / t_ref[-1] * dur
    ref_sub, ref_step = subs[reference]
    out = []
    for j, (_tj, yj) in enumerate(demos):
        if j == reference:
            out.append(yj.copy())
            continue
        if (j, reference) in paths:
            p = paths[(j, reference)]
        elif (reference, j) in paths:
            p = paths[(reference, j)][:, ::-1]
        else:
            p = dtw_path(subs[j][0], ref_sub)[1]
        out.append(_warped(yj, p, subs[j][1], len(ref_sub), ref_step, n_ref))
    return t_common, out, reference


def _medoid(subs: Sequence[tuple[FloatArray, int]],
            paths: dict[tuple[int, int], NDArray[np.int64]]) -> int:
    """The demonstration of least total DTW cost to the others (0 for one or two), the pairs'
    paths kept in ``paths``."""
    k = len(subs)
    if k <= 2:
        return 0
    dist = np.zeros((k, k))
    for a in range(k):
        for b in range(a + 1, k):
            c, p = dtw_path(subs[a][0], subs[b][0])
            dist[a, b] = dist[b, a] = c / len(p)
            paths[(a, b)] = p
    return int(np.argmin(dist.sum(axis=1)))


def _warped(yj: FloatArray, p: NDArray[np.int64], step: int, m_sub: int, ref_step: int,
            n_ref: int) -> FloatArray:
    """Demonstration ``yj`` resampled onto the reference's ``n_ref`` samples along the DTW
    path ``p`` of their subsamples (steps ``step``, ``ref_step``; ``m_sub`` reference
    subsamples): a smoothed, monotone warp."""
    # mean demonstration index per reference sample, in full-rate indices
    sums = np.bincount(p[:, 1], weights=p[:, 0] * step, minlength=m_sub)
    cnts = np.bincount(p[:, 1], minlength=m_sub)
    warp_sub = sums / np.maximum(cnts, 1)
    warp = np.interp(np.arange(n_ref), np.arange(m_sub) * ref_step, warp_sub)
    w = max(3, n_ref // 20) | 1
    pad = np.pad(warp, (w // 2, w // 2), mode='edge')
    warp = np.convolve(pad, np.ones(w) / w, mode='valid')
    warp = np.clip(warp, 0, len(yj) - 1)
    warp[0], warp[-1] = 0.0, len(yj) - 1.0
    warp = np.maximum.accumulate(warp)
    idx = np.arange(len(yj))
    return np.column_stack([np.interp(warp, idx, yj[:, d]) for d in range(yj.shape[1])])


def _loo_error(probe: DMP, x1: FloatArray, wflat: FloatArray, pen: FloatArray, alpha: float,
               ts: Sequence[FloatArray], ys: Sequence[FloatArray]) -> float:
    """The leave-one-out error of the ridge strength ``alpha``: for each demonstration, fit on
    the others, roll out from its start to its goal, compare positions at the same phase."""
    k = len(ys)
    nb, d = probe.n_basis, ys[0].shape[1]
    err = 0.0
    for j in range(k):
        keep = np.arange(k) != j
        a = x1[keep]
        beta_j = np.linalg.solve(a.T @ a + alpha * pen, a.T @ wflat[keep])
        w_j = (x1[j] @ beta_j).reshape(nb, d)
        probe.set_weights(w_j, y0=ys[j][0], g=ys[j][-1], tau=float(ts[j][-1]))
        n_j = len(ys[j])
        dt_j = float(ts[j][-1]) / (n_j - 1)
        roll = probe.rollout(ys[j][0], ys[j][-1], dt=dt_j).y[:n_j]
        err += float(np.mean(np.sum((roll - ys[j][:len(roll)]) ** 2, axis=1)))
    return err


class ConditionalDMP:
    """A DMP learned from several demonstrations: aligned in time, weights conditioned on the
    start (and goal) offset. See the module docstring.

    Args:
        n_basis, alpha_z, alpha_x, widths, regularization: of the underlying
            :class:`~lfd_ros.core.dmp.discrete.DMP`.
        align: time-align the demonstrations first (off by default: on LASA the DTW-warped
            demonstrations made the rollouts worse, see ``benchmarks/bench_handwriting.py``).
        condition: regress the weights on the start/goal offsets (needs >= 3 demonstrations).

    Raises:
        DMPError: ``alphas`` is empty or holds a negative ridge strength.
    """

    def __init__(self, n_basis: int = 50, *, alpha_z: float = 25.0, alpha_x: float = 4.6,
                 widths: str = 'paper', regularization: float = 1e-8, align: bool = False,
                 condition: bool = True, alphas: Sequence[float] = ALPHAS) -> None:
        self.dmp = DMP(n_basis, alpha_z=alpha_z, alpha_x=alpha_x, widths=widths,
                       regularization=regularization)
        self.align = align
        self.condition = condition
        self.alphas = tuple(float(a) for a in alphas)
        if not self.alphas or min(self.alphas) < 0:
            msg = f'alphas must be non-negative ridge strengths, got {alphas}'
            raise DMPError(msg)

    def fit(self, t: Sequence[ArrayLike] | ArrayLike, y: Sequence[ArrayLike] | ArrayLike
            ) -> Self:
        demos = as_demos(t, y)
        ts = [tj for tj, _ in demos]
        ys = [yj for _, yj in demos]
        if self.align and len(demos) > 1:
            t_common, ys, self.reference_ = align_demonstrations(ts, ys)
            ts = [t_common] * len(ys)
        else:
            self.reference_ = 0
        weights = np.stack([DMP(self.dmp.n_basis, alpha_z=self.dmp.alpha_z,
                                alpha_x=self.dmp.alpha_x, widths=self.dmp.widths,
                                regularization=self.dmp.regularization).fit(tj, yj).weights_
                            for tj, yj in zip(ts, ys, strict=False)])            # (k, N, d)
        k, nb, d = weights.shape
        starts = np.array([yj[0] for yj in ys])
        goals = np.array([yj[-1] for yj in ys])
        feats = np.hstack([starts, goals])
        self.feat_mean_ = feats.mean(axis=0)
        sd = feats.std(axis=0)
        self.feat_scale_ = np.where(sd > 1e-9 * max(1.0, float(np.abs(feats).max())), sd, 0.0)
        self.tau_ = float(np.mean([tj[-1] for tj in ts]))
        wflat = weights.reshape(k, -1)
        self.w_mean_ = wflat.mean(axis=0)
        self.coef_ = np.zeros((feats.shape[1], nb * d))
        self.alpha_ = float('inf')
        use = self.feat_scale_ > 0
        if self.condition and k >= 3 and use.any():
            x = (feats[:, use] - self.feat_mean_[use]) / self.feat_scale_[use]
            x1 = np.hstack([np.ones((k, 1)), x])
            best: tuple[float, float | None, np.ndarray | None] = (np.inf, None, None)
            pen = np.eye(x1.shape[1])
            pen[0, 0] = 0.0
            probe = DMP(nb, alpha_z=self.dmp.alpha_z, alpha_x=self.dmp.alpha_x,
                        widths=self.dmp.widths)
            for alpha in self.alphas:
                err = _loo_error(probe, x1, wflat, pen, alpha, ts, ys)
                if err < best[0]:
                    beta = np.linalg.solve(x1.T @ x1 + alpha * pen, x1.T @ wflat)
                    best = (err, alpha, beta)
            _, alpha_best, beta_best = best
            assert alpha_best is not None and beta_best is not None  # self.alphas is not empty
            self.alpha_, beta = alpha_best, beta_best
            self.w_mean_ = beta[0]
            coef = np.zeros((feats.shape[1], nb * d))
            coef[use] = beta[1:] / self.feat_scale_[use][:, None]
            self.coef_ = coef
        self.n_dims_ = d
        self.n_demonstrations_ = k
        self.dmp.set_weights(self.w_mean_.reshape(nb, d), y0=starts.mean(axis=0),
                             g=goals.mean(axis=0), tau=self.tau_, n_demonstrations=k)
        return self

    def weights_for(self, start: ArrayLike | None = None, goal: ArrayLike | None = None
                    ) -> FloatArray:
        """The weights ``(n_basis, n_dims)`` predicted for this start and goal.

        Raises:
            NotFittedError: not fitted yet (call ``fit`` first).
        """
        if not hasattr(self, 'w_mean_'):
            msg = 'this ConditionalDMP is not fitted yet: call fit(t, y) first'
            raise NotFittedError(msg)
        d = self.n_dims_
        s = check_vector('start', start, d)
        g = check_vector('goal', goal, d)
        f = self.feat_mean_.copy()
        if s is not None:
            f[:d] = s
        if g is not None:
            f[d:] = g
        w = self.w_mean_ + (f - self.feat_mean_) @ self.coef_
        result: FloatArray = w.reshape(self.dmp.n_basis, d)
        return result

    def rollout(self, start: ArrayLike | None = None, goal: ArrayLike | None = None, *,
                duration: float | None = None, dt: float = 0.001, **kw: object) -> Trajectory:
        """Roll out with the weights predicted for ``start`` and ``goal`` (defaults: the
        demonstrations' means); other arguments as :meth:`DMP.rollout`."""
        w = self.weights_for(start, goal)
        self.dmp.weights_ = w
        try:
            return self.dmp.rollout(start, goal, duration=duration, dt=dt,
                                    **kw)  # type: ignore[arg-type]
        finally:
            self.dmp.weights_ = self.w_mean_.reshape(self.dmp.n_basis, self.n_dims_)


__all__ = ['ConditionalDMP', 'align_demonstrations', 'dtw_path', 'mean_dtw_distance']
