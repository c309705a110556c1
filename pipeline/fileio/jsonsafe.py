"""JSON-safe copies of results: what every stage's ``to_dict()`` and JSON writer uses.

In: nested dicts, lists, tuples, numpy arrays and scalars, Python numbers. Out: the same
structure in plain Python types (dict keys as str, tuples and arrays as lists), with every
non-finite float (NaN, inf) as None, so ``json.dumps(..., allow_nan=False)`` accepts it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np


def json_safe(x: Any) -> Any:
    """JSON-safe copy of ``x`` (see module docstring)."""
    if isinstance(x, Mapping):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, PurePath):
        return str(x)
    return x


def finite_or_none(x: Any) -> float | None:
    """``x`` as a finite float, or None (not a number, NaN or infinite)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None
