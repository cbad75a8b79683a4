r"""Gaussian basis functions of the forcing term, Eqs. (4), (5) and (8) of [1]_.

.. math::

    \Psi_i(x) = \exp(-h_i (x - c_i)^2), \qquad
    c_i = \exp\left(-\alpha_x \frac{i - 1}{N - 1}\right), \qquad
    f(x) = \frac{\sum_i w_i \Psi_i(x)}{\sum_i \Psi_i(x)} x.

The centres are the paper's: equally spaced in time over ``[0, tau]``. Widths (registry
:data:`WIDTHS`):

- ``'paper'``: one width shared by every basis function, from the paper's expression
  :math:`\sigma^2 = \frac{1}{N(N-1)}\sum_{i=1}^{N-1}(c_{i+1} - c_i)^2` read as a variance,
  :math:`h = 1/\sigma^2`. (The paper prints :math:`h = \sigma^2`; taken literally that is
  about ``2e-5`` for N = 50, every :math:`\Psi_i` is then ~1 and the basis degenerates: a
  width ``h`` multiplies a squared phase difference, so it must be an inverse variance.)
- ``'survey'``: one width per function, :math:`h_i = 1/(c_{i+1} - c_i)^2`, :math:`h_N = h_{N-1}`
  (Saveriano et al. 2023 [4]_).

The paper's Eq. (8) prints the phase ``x`` in the denominator and ``x_1`` on every row; the
design matrix used here is the one consistent with Eq. (4),
:math:`\Phi_{ki} = \Psi_i(x_k) x_k / \sum_j \Psi_j(x_k)`.

References
----------
.. [1] Task learning through teleoperation (the project's paper), Sec. II-B.
.. [4] M. Saveriano et al., "Dynamic movement primitives in robotics: a tutorial survey", 2023.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp.errors import DMPError
from lfd_ros.core.errors import ChoiceError

FloatArray = NDArray[np.float64]


def centres(n_basis: int, alpha_x: float) -> FloatArray:
    r""":math:`c_i = \exp(-\alpha_x (i-1)/(N-1))`, :math:`i = 1..N` (Sec. II-B of [1]_).

    Raises:
        DMPError: ``n_basis`` < 2.
    """
    if n_basis < 2:
        msg = f'n_basis must be at least 2, got {n_basis}'
        raise DMPError(msg)
    return np.exp(-alpha_x * np.arange(n_basis) / (n_basis - 1))


def _paper_widths(c: FloatArray) -> FloatArray:
    n = c.shape[0]
    sigma2 = np.sum(np.diff(c) ** 2) / (n * (n - 1))
    return np.full(c.shape, 1.0 / sigma2)


def _survey_widths(c: FloatArray) -> FloatArray:
    d = np.diff(c) ** 2
    return 1.0 / np.append(d, d[-1])


WIDTHS: dict[str, Callable[[FloatArray], FloatArray]] = {
    'paper': _paper_widths,
    'survey': _survey_widths,
}


@dataclass(frozen=True)
class BasisFunctions:
    """The N normalized Gaussian basis functions of one DMP (shared by all its dimensions)."""

    c: FloatArray
    h: FloatArray

    @classmethod
    def make(cls, n_basis: int, alpha_x: float, widths: str = 'paper') -> BasisFunctions:
        """``n_basis`` functions with centres :func:`centres` and the ``widths`` rule.

        Raises:
            ChoiceError: unknown ``widths`` (the message lists the valid ones; a ``ValueError``
                too).
            DMPError: ``n_basis`` < 2.
        """
        if widths not in WIDTHS:
            msg = f'unknown widths {widths!r}; valid: {sorted(WIDTHS)}'
            raise ChoiceError(msg)
        c = centres(n_basis, alpha_x)
        return cls(c=c, h=WIDTHS[widths](c))

    @property
    def n_basis(self) -> int:
        return int(self.c.shape[0])

    def psi(self, x: FloatArray) -> FloatArray:
        r"""Eq. (5): :math:`\Psi_i(x)`, shape (n_samples, n_basis)."""
        x = np.asarray(x, dtype=float).reshape(-1, 1)
        return np.exp(-self.h * (x - self.c) ** 2)

    def design(self, x: FloatArray) -> FloatArray:
        r"""Rows of Eq. (8): :math:`\Psi_i(x_k) x_k / \sum_j \Psi_j(x_k)`, (n_samples, n_basis)."""
        x = np.asarray(x, dtype=float).reshape(-1)
        psi = self.psi(x)
        result: FloatArray = psi * (x / np.maximum(psi.sum(axis=1), 1e-300))[:, None]
        return result
