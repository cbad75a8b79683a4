r"""Hazard functions :math:`H(r)`: the prior probability that a run of length ``r`` ends.

Only the constant hazard of Eq. (5) of [1]_ (a geometric prior on segment lengths with mean
``lam`` samples) is offered; the recursion in :mod:`lfd_ros.core.bocpd.recursion` exploits its
constancy (the change-point mass is then :math:`H \cdot \pi^{(0)}(x_t)`, no sum needed).

References
----------
.. [1] R. P. Adams and D. J. C. MacKay, "Bayesian online changepoint detection",
   arXiv:0710.3742, 2007.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from lfd_ros.core.bocpd.errors import HyperparameterError


class Hazard(Protocol):
    """A hazard: ``log_h`` and ``log_1mh`` are :math:`\\log H` and :math:`\\log(1 - H)`."""

    log_h: float
    log_1mh: float


@dataclass(frozen=True)
class ConstantHazard:
    r"""Constant hazard :math:`H(r) = 1/\lambda` (Eq. (5) of [1]_), ``lam`` > 1 samples."""

    lam: float = 250.0

    def __post_init__(self) -> None:
        if not (self.lam > 1.0 and math.isfinite(self.lam)):
            msg = f'hazard lam (expected segment length in samples) must be > 1, got {self.lam}'
            raise HyperparameterError(msg)

    @property
    def log_h(self) -> float:
        return -math.log(self.lam)

    @property
    def log_1mh(self) -> float:
        return math.log1p(-1.0 / self.lam)


HAZARDS: dict[str, type[ConstantHazard]] = {'constant': ConstantHazard}


def make_hazard(name: str, *, lam: float) -> ConstantHazard:
    """The hazard registered as ``name``; ``ValueError`` listing the valid names otherwise.

    Raises:
        HyperparameterError: an unknown hazard ``name`` (the message lists the valid ones; a
            ``ValueError`` too).
    """
    try:
        cls = HAZARDS[name]
    except KeyError:
        msg = f'unknown hazard {name!r}; valid: {sorted(HAZARDS)}'
        raise HyperparameterError(msg) from None
    return cls(lam=lam)
