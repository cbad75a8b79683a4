r"""Online modulation of a DMP: phase stopping, goal switching, obstacle avoidance.

Phase stopping, Eq. (9) of [1]_ after Ijspeert et al. [2]_ (Eq. 2.18): the phase and the
transformation system slow down as the tracking error between the measured position
:math:`\tilde y` and the desired :math:`y` grows,

.. math::

    \tau \dot x = -\frac{\alpha_x x}{1 + \alpha_e \|\tilde y - y\|^2},

and the same factor scales :math:`\dot y, \dot z`, so the desired motion holds while the robot
is blocked and resumes when the error vanishes. (The paper prints Eq. (9) as
:math:`\tau_x \dot x / \alpha_x = -1 + \alpha_y x |\tilde y - y|`, which does not reduce to Eq.
(3) at zero error; the form of [2]_ is used.)

Goal switching, Eq. (10) of [1]_: the goal follows a new target :math:`g_0` through a first
order filter, :math:`\tau_g \dot g = \alpha_g (g_0 - g)`, so that the acceleration stays
continuous and the velocity has no jump.

Obstacle avoidance: a repulsive potential field (Khatib; Saveriano et al. [4]_, Sec. 4.2) adds
:math:`C = -\nabla U` to :math:`\tau \dot z`, with
:math:`U(y) = \tfrac{\eta}{2}(1/d - 1/d_0)^2` for :math:`d = \|y - o\| < d_0`, else 0.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [2] A. J. Ijspeert et al., "Dynamical movement primitives", Neural Computation 25(2), 2013.
.. [4] M. Saveriano et al., "Dynamic movement primitives in robotics: a tutorial survey", 2023.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PhaseStopping:
    r"""Eq. (9): time-rate factor :math:`1 / (1 + \alpha_e \|\tilde y - y\|^2)`."""

    alpha_e: float = 1000.0

    def factor(self, measured: FloatArray | None, desired: FloatArray) -> float:
        if measured is None:
            return 1.0
        err = np.asarray(measured, dtype=float) - desired
        return float(1.0 / (1.0 + self.alpha_e * float(err @ err)))


@dataclass(frozen=True)
class GoalSwitching:
    r"""Eq. (10): :math:`\tau_g \dot g = \alpha_g (g_0 - g)`; ``tau_g`` in seconds."""

    alpha_g: float = 4.0
    tau_g: float = 1.0

    def rate(self, goal: FloatArray, target: FloatArray) -> FloatArray:
        return self.alpha_g * (target - goal) / self.tau_g


@dataclass(frozen=True)
class ObstacleAvoidance:
    r"""Repulsive potential :math:`U = \frac{\eta}{2} (1/d - 1/d_0)^2` around point obstacles.

    ``obstacles`` is (n_obstacles, k) in the coordinates ``dims`` of ``y`` (the first ``k``
    dimensions by default: the position of a Cartesian DMP).
    """

    obstacles: FloatArray
    eta: float = 1.0
    radius: float = 0.1
    dims: tuple[int, ...] | None = None

    def term(self, y: FloatArray) -> FloatArray:
        r""":math:`C(y) = -\nabla U(y) = \eta (1/d - 1/d_0) (y - o) / d^3`, over obstacles."""
        obstacles = np.atleast_2d(np.asarray(self.obstacles, dtype=float))
        k = obstacles.shape[1]
        dims = list(self.dims) if self.dims is not None else list(range(k))
        out = np.zeros_like(y)
        diff = y[dims][None, :] - obstacles
        d = np.linalg.norm(diff, axis=1)
        near = (d < self.radius) & (d > 1e-9)
        if np.any(near):
            dn = d[near][:, None]
            push = self.eta * (1.0 / dn - 1.0 / self.radius) * diff[near] / dn ** 3
            out[dims] = push.sum(axis=0)
        return out
