r"""The observation-model plug-in interface: conjugate models vectorized over run lengths.

A model holds, for each live run-length hypothesis (a *row*), the sufficient statistics of the
posterior given that run's samples, in arrays whose first axis is the row. Row ``n - 1`` of the
``n`` rows passed to :meth:`ObservationModel.log_predictive` is always the prior (the run that
would start at the current sample). One step of the recursion is::

    lp = model.log_predictive(x, n)   # (n,) log pi(x_t | run stats), last = prior predictive
    model.update(x, n)                # rows 0..n-1 absorb x_t (reuses what log_predictive cached)

Rows past the live ones always hold the prior (the arrays are filled with it when allocated,
and :meth:`compress` refills what it frees), so growing by one run costs nothing;
:meth:`ensure_capacity` grows the arrays. :meth:`compress` keeps a subset of rows (pruning).
Rows are ordered oldest run first.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from lfd_ros.core.bocpd.errors import InputShapeError


class ObservationModel(ABC):
    """Base of the conjugate observation models (see the module docstring for the protocol)."""

    name: ClassVar[str] = ''

    def __init__(self) -> None:
        self.n_features_: int = 0
        self.capacity_: int = 0
        self._rows: dict[str, np.ndarray] = {}
        self._prior: dict[str, np.ndarray] = {}

    # --- to implement ---------------------------------------------------------------------
    @abstractmethod
    def _prior_rows(self, n_features: int) -> dict[str, np.ndarray]:
        """The prior's statistics: name -> array of one row's shape."""

    @abstractmethod
    def log_predictive(self, x: np.ndarray, n: int) -> np.ndarray:
        """Log predictive density of ``x`` under rows ``0..n-1`` (shape ``(n,)``)."""

    @abstractmethod
    def update(self, x: np.ndarray, n: int) -> None:
        """Rows ``0..n-1`` absorb ``x`` (called right after :meth:`log_predictive` on ``x``)."""

    def empirical_prior(self, data: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Set the prior's hyperparameters from the first samples ``data`` (n, d)."""

    def observe(self, x: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Called once per accepted sample after :meth:`update` (lag buffers)."""

    # --- shared machinery -----------------------------------------------------------------
    def initialize(self, n_features: int, capacity: int = 64) -> None:
        """Allocate ``capacity`` rows for ``n_features`` features, row 0 the prior.

        Raises:
            InputShapeError: ``n_features`` < 1.
        """
        if n_features < 1:
            msg = f'{self.name}: need at least one feature, got {n_features}'
            raise InputShapeError(msg)
        self._check_features(n_features)
        self.n_features_ = n_features
        self._prior = {k: (v if np.issubdtype(np.asarray(v).dtype, np.integer)
                           else np.asarray(v, dtype=float))
                       for k, v in self._prior_rows(n_features).items()}
        self.capacity_ = max(2, int(capacity))
        self._rows = {k: np.empty((self.capacity_,) + np.shape(v), dtype=np.asarray(v).dtype)
                      for k, v in self._prior.items()}
        for k, v in self._prior.items():
            self._rows[k][:] = v

    def prior(self) -> dict[str, np.ndarray]:
        """The prior's statistics of one row (name -> array), after :meth:`initialize`."""
        return {k: np.array(v) for k, v in self._prior.items()}

    def _check_features(self, n_features: int) -> None:  # noqa: B027 - optional hook
        """Raise if the model cannot handle ``n_features`` (default: any)."""

    def reset_row(self, i: int) -> None:
        """Row ``i`` becomes the prior (growing the arrays if needed)."""
        if i >= self.capacity_:
            self._grow(max(2 * self.capacity_, i + 1))
        for k, v in self._prior.items():
            self._rows[k][i] = v

    def ensure_capacity(self, rows: int) -> None:
        """At least ``rows`` rows allocated (the new ones hold the prior)."""
        if rows > self.capacity_:
            self._grow(max(2 * self.capacity_, rows))

    def _grow(self, capacity: int) -> None:
        for k, v in self._rows.items():
            new = np.empty((capacity,) + v.shape[1:], dtype=v.dtype)
            new[:self.capacity_] = v
            new[self.capacity_:] = self._prior[k]
            self._rows[k] = new
        self.capacity_ = capacity

    def compress(self, keep: np.ndarray, n: int | None = None) -> None:
        """Keep rows ``keep`` (ascending) of the ``n`` live ones as rows ``0..len(keep)-1``;
        the freed rows get the prior again."""
        m = len(keep)
        end = self.capacity_ if n is None else n
        for k, v in self._rows.items():
            v[:m] = v[keep]
            v[m:end] = self._prior[k]
