"""Conditions shared by the specs (``param(check=...)``)."""

from __future__ import annotations

import math
from collections.abc import Sequence


def pose7_or_placeholder(values: Sequence[float]) -> bool:
    """``[0.0]`` (the placeholder: the scene's pose) or a pose ``[x, y, z, qw, qx, qy, qz]``:
    7 finite values with a non-zero quaternion."""
    v = list(values)
    if v == [0.0]:
        return True
    return (len(v) == 7 and all(math.isfinite(x) for x in v)
            and math.sqrt(sum(x * x for x in v[3:])) > 1e-9)


POSE7 = ('7 values [x, y, z, qw, qx, qy, qz] with a non-zero quaternion, or [0.0] '
         "(the scene's)")


def xyz_or_placeholder(values: Sequence[float]) -> bool:
    """``[0.0]`` (the placeholder) or 3 finite values."""
    v = list(values)
    return v == [0.0] or (len(v) == 3 and all(math.isfinite(x) for x in v))


XYZ = "3 values [x, y, z] in m, or [0.0] (the scene's)"
