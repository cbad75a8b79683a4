r"""Unit quaternions (w, x, y, z), vectorized over leading axes.

The logarithm of Sec. II-B of [1]_ (Ude et al. [3]_):

.. math::

    \operatorname{Log}^q(q) = \begin{cases} \arccos(\nu) \frac{u}{\|u\|} & u \neq 0 \\
    0 & \text{otherwise} \end{cases}, \qquad q = \nu + u,

and its inverse :math:`\operatorname{Exp}^q(r) = \cos\|r\| + \sin\|r\| \frac{r}{\|r\|}`.
:math:`2 \operatorname{Log}^q(q_2 * \bar q_1)` is the rotation vector taking ``q1`` to ``q2``.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [3] A. Ude et al., "Orientation in Cartesian space dynamic movement primitives", ICRA 2014.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def normalize(q: ArrayLike) -> FloatArray:
    q = np.asarray(q, dtype=float)
    result: FloatArray = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return result


def conjugate(q: ArrayLike) -> FloatArray:
    q = np.array(q, dtype=float)
    q[..., 1:] *= -1.0
    return q


def multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a * b`` (broadcasting)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def log(q: ArrayLike) -> FloatArray:
    r""":math:`\operatorname{Log}^q` of Sec. II-B of [1]_, on the shorter arc (``w >= 0``)."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0.0, -q, q)
    u = q[..., 1:]
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    # arccos(nu) computed as atan2(|u|, nu): equal on S^3, accurate near the identity
    angle = np.arctan2(n, q[..., :1])
    scale = np.where(n > 1e-12, angle / np.where(n > 1e-12, n, 1.0), 1.0)
    return u * scale


def exp(r: ArrayLike) -> FloatArray:
    r""":math:`\operatorname{Exp}^q(r) = (\cos\|r\|, \sin\|r\| r / \|r\|)`."""
    r = np.asarray(r, dtype=float)
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    sinc = np.where(n > 1e-12, np.sin(n) / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.concatenate([np.cos(n), r * sinc], axis=-1)


def error(goal: ArrayLike, q: ArrayLike) -> FloatArray:
    r"""Rotation vector from ``q`` to ``goal``: :math:`e = 2 \operatorname{Log}^q(g * \bar q)`."""
    return 2.0 * log(multiply(goal, conjugate(q)))


def from_error(goal: ArrayLike, e: ArrayLike) -> FloatArray:
    r"""Inverse of :func:`error`: :math:`q = \overline{\operatorname{Exp}^q(e/2)} * g`."""
    return multiply(conjugate(exp(0.5 * np.asarray(e, dtype=float))), goal)


def make_continuous(q: ArrayLike) -> FloatArray:
    """Flip signs along axis 0 so that consecutive quaternions lie in the same hemisphere."""
    q = np.array(q, dtype=float)
    dots = np.einsum('ij,ij->i', q[1:], q[:-1])
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0))
    q[1:] *= flips[:, None]
    return q


def angle_between(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Rotation angle (rad) between unit quaternions ``a`` and ``b``."""
    d = np.abs(np.sum(normalize(a) * normalize(b), axis=-1))
    result: FloatArray = 2.0 * np.arccos(np.clip(d, -1.0, 1.0))
    return result
