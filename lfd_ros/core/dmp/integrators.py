r"""Integration of the transformation system, Eqs. (1)-(3) of [1]_.

``exact``: for the open-loop case (no coupling) the phase is known in closed form,
:math:`x(t) = \exp(-\alpha_x t / \tau)`, so the forcing term is a known input and the
transformation system is linear time-invariant in :math:`e = y - g`:

.. math::

    \frac{d}{dt}\begin{pmatrix} e \\ z \end{pmatrix} =
    \underbrace{\begin{pmatrix} 0 & 1/\tau \\ -\alpha_z\beta_z/\tau & -\alpha_z/\tau
    \end{pmatrix}}_{M} \begin{pmatrix} e \\ z \end{pmatrix} +
    \begin{pmatrix} 0 \\ 1/\tau \end{pmatrix} f(t).

It is discretized exactly with a first-order hold on ``f`` (Van Loan's block exponential), and
the resulting second-order linear recurrence is run for every dimension at once as an IIR filter
(``scipy.signal.lfilter``): with ``f = 0`` the result equals the analytic solution to rounding.

Step integrators (registry :data:`STEPPERS`, used online and with couplings):
``semi_implicit_euler`` (velocity first, then position) and ``rk4``.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

FloatArray = NDArray[np.float64]


@lru_cache(maxsize=64)
def _foh(alpha_z: float, beta_z: float, tau: float, dt: float) -> tuple[FloatArray, FloatArray,
                                                                        FloatArray]:
    """Exact first-order-hold discretization: (Ad, B0, B1) with s' = Ad s + B0 u_k + B1 u_k+1."""
    big = np.zeros((4, 4))
    big[0, 1] = 1.0 / tau
    big[1, 0] = -alpha_z * beta_z / tau
    big[1, 1] = -alpha_z / tau
    big[1, 2] = 1.0 / tau
    big[2, 3] = 1.0
    e = expm(big * dt)
    ad = e[:2, :2]
    g1 = e[:2, 2]
    g2 = e[:2, 3]
    b1 = g2 / dt
    b0 = g1 - b1
    return ad, b0, b1


def exact_rollout(e0: FloatArray, z0: FloatArray, forcing: FloatArray, *, alpha_z: float,
                  beta_z: float, tau: float, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact rollout of ``e = y - g`` and ``z`` at ``t_k = k dt`` given ``f(t_k)`` (n, d)."""
    from scipy.signal import lfilter  # here, not at import: 0.6 s of every node's start

    ad, b0, b1 = _foh(float(alpha_z), float(beta_z), float(tau), float(dt))
    tr = ad[0, 0] + ad[1, 1]
    det = ad[0, 0] * ad[1, 1] - ad[0, 1] * ad[1, 0]
    den = np.array([1.0, -tr, det])
    k = np.array([[-ad[1, 1], ad[0, 1]], [ad[1, 0], -ad[0, 0]]])
    kb1 = k @ b1
    kb0 = k @ b0
    u = np.asarray(forcing, dtype=float)
    n = u.shape[0]
    s0 = np.stack([e0, z0])                       # (2, d)
    v = s0 - b1[:, None] * u[0][None, :]          # free-response initial state (see module doc)
    av = ad @ v
    out = []
    for c in range(2):
        b = np.array([b1[c], b0[c] + kb1[c], kb0[c]])
        forced = lfilter(b, den, u, axis=0)
        free_in = np.zeros_like(u)
        free_in[0] = v[c]
        if n > 1:
            free_in[1] = av[c] - tr * v[c]
        out.append(forced + lfilter([1.0], den, free_in, axis=0))
    return out[0], out[1]


Derivative = Callable[[FloatArray], FloatArray]


def semi_implicit_euler(state: FloatArray, deriv: Derivative, dt: float, n_pos: int) -> FloatArray:
    """Symplectic Euler on the packed state ``[x, y (n_pos), z (n_pos), rest...]``.

    ``z`` (velocity) is updated first and the position uses the new velocity.
    """
    d = deriv(state)
    new = state + dt * d
    # position with the updated velocity: y' = y + dt * (dy/dt evaluated with z_new)
    d_new = deriv(new)
    new[1:1 + n_pos] = state[1:1 + n_pos] + dt * d_new[1:1 + n_pos]
    return new


def rk4(state: FloatArray, deriv: Derivative, dt: float, n_pos: int) -> FloatArray:
    """Classical fourth-order Runge-Kutta step on the packed state."""
    k1 = deriv(state)
    k2 = deriv(state + 0.5 * dt * k1)
    k3 = deriv(state + 0.5 * dt * k2)
    k4 = deriv(state + dt * k3)
    return state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


STEPPERS: dict[str, Callable[[FloatArray, Derivative, float, int], FloatArray]] = {
    'semi_implicit_euler': semi_implicit_euler,
    'rk4': rk4,
}
INTEGRATORS = ('exact', *STEPPERS)
