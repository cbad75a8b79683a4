"""Observation models: the vectorized recursions against closed-form marginal likelihoods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import gammaln, multigammaln

from lfd_ros.core.bocpd import MODELS, make_model
from lfd_ros.core.bocpd.errors import HyperparameterError, InputShapeError


def sequential_log_ml(model: object, x: np.ndarray) -> float:
    """Sum of one-row predictive densities: log p(x_1..x_n) by the chain rule."""
    model.initialize(x.shape[1], 4)  # type: ignore[attr-defined]
    tot = 0.0
    for xi in x:
        tot += float(model.log_predictive(xi, 1)[0])  # type: ignore[attr-defined]
        model.update(xi, 1)  # type: ignore[attr-defined]
        model.observe(xi)  # type: ignore[attr-defined]
    return tot


def ng_log_ml(x: np.ndarray, mu0: float, k0: float, a0: float, b0: float) -> float:
    """Closed-form Normal-Gamma marginal likelihood per dimension (Murphy 2007, Eq. (95))."""
    n = len(x)
    tot = 0.0
    for col in x.T:
        xb = col.mean()
        kn, an = k0 + n, a0 + n / 2
        bn = b0 + 0.5 * ((col - xb) ** 2).sum() + k0 * n * (xb - mu0) ** 2 / (2 * kn)
        tot += (gammaln(an) - gammaln(a0) + a0 * math.log(b0) - an * math.log(bn)
                + 0.5 * math.log(k0 / kn) - n / 2 * math.log(2 * math.pi))
    return tot


def test_independent_matches_closed_form() -> None:
    x = np.random.default_rng(0).normal(0.4, 0.7, (40, 3))
    m = make_model('independent', kappa0=0.5, alpha0=2.0, beta0=0.3)
    assert sequential_log_ml(m, x) == pytest.approx(ng_log_ml(x, 0.0, 0.5, 2.0, 0.3), rel=1e-10)


def test_niw_matches_closed_form() -> None:
    d = 3
    x = np.random.default_rng(1).normal(0.5, 0.7, (30, d))
    m = make_model('niw', kappa0=0.5, psi0=0.3, nu0=d + 2)
    n, k0, nu0, p0 = len(x), 0.5, d + 2, 0.3 * np.eye(d)
    xb = x.mean(0)
    s = (x - xb).T @ (x - xb)
    kn, nun = k0 + n, nu0 + n
    pn = p0 + s + k0 * n / kn * np.outer(xb, xb)
    ref = (-n * d / 2 * math.log(math.pi) + multigammaln(nun / 2, d) - multigammaln(nu0 / 2, d)
           + nu0 / 2 * np.linalg.slogdet(p0)[1] - nun / 2 * np.linalg.slogdet(pn)[1]
           + d / 2 * math.log(k0 / kn))
    assert sequential_log_ml(m, x) == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize('cross', [True, False])
def test_bvar_matches_batch_regression(cross: bool) -> None:
    """BVAR-NIG marginal likelihood against the batch NIG formula on the same regressors."""
    rng = np.random.default_rng(2)
    x = rng.normal(0, 1, (50, 2))
    p, lam0, a0, b0 = 2, 0.5, 1.5, 0.2
    m = make_model('bvar', lags=p, prior_precision=lam0, a0=a0, b0=b0, cross_lags=cross)
    got = sequential_log_ml(m, x)
    # regressors: 1 and the p previous samples (zeros before the start)
    pad = np.vstack([np.zeros((p, 2)), x])
    lagged = [pad[p - i - 1:len(pad) - i - 1] for i in range(p)]
    n = len(x)
    ref = 0.0
    for j in range(2):
        own = [lag[:, j:j + 1] for lag in lagged]
        z = np.hstack([np.ones((n, 1))] + (lagged if cross else own))
        k = z.shape[1]
        v0 = np.eye(k) / lam0
        vn = np.linalg.inv(np.linalg.inv(v0) + z.T @ z)
        y = x[:, j]
        mn = vn @ (z.T @ y)
        an = a0 + n / 2
        bn = b0 + 0.5 * (y @ y - mn @ np.linalg.inv(vn) @ mn)
        ref += (0.5 * (np.linalg.slogdet(vn)[1] - np.linalg.slogdet(v0)[1])
                + a0 * math.log(b0) - an * math.log(bn) + gammaln(an) - gammaln(a0)
                - n / 2 * math.log(2 * math.pi))
    assert got == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize('name', sorted(MODELS))
def test_rows_are_independent_runs(name: str) -> None:
    """Row i of a vectorized model equals a fresh model run over that row's samples."""
    d = 1 if name == 'normal' else 2
    x = np.random.default_rng(3).normal(0, 1, (12, d))
    m = make_model(name)
    m.initialize(d, 2)
    n = 0
    for t, xi in enumerate(x):
        lp = m.log_predictive(xi, n + 1)
        if t == len(x) - 1:
            break
        m.update(xi, n + 1)
        m.observe(xi)
        n += 1
        m.reset_row(n)
    # compress: keep rows 0, 3, 7 (runs that started at samples 0, 3, 7)
    for row, s in ((0, 0), (3, 3), (7, 7), (n, t)):
        ref = make_model(name)
        ref.initialize(d, 2)
        if name == 'bvar':              # same lag history as the stream
            for xi in x[:s]:
                ref.observe(xi)
        val = 0.0
        for xi in x[s:t]:
            ref.log_predictive(xi, 1)
            ref.update(xi, 1)
            ref.observe(xi)
        val = float(ref.log_predictive(x[t], 1)[0])
        assert lp[row] == pytest.approx(val, rel=1e-9, abs=1e-9)


def test_registry_and_hyperparameter_errors() -> None:
    with pytest.raises(ValueError, match='valid'):
        make_model('gaussian_process')
    with pytest.raises(HyperparameterError, match='kappa0'):
        make_model('independent', kappa0=-1.0)
    with pytest.raises(HyperparameterError, match='bad hyperparameters'):
        make_model('niw', lags=2)
    with pytest.raises(InputShapeError, match='univariate'):
        make_model('normal').initialize(3)
