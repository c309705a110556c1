"""Number formatters of every swaylab page: one spelling of a percentage, a count, a length
and a duration. In: a number (or anything: a missing, non-finite or non-numeric value gives an
em dash). Out: text. Ratios are fractions of tau_max (0.8312 -> "83.1 %"), lengths m, times s.
"""

from __future__ import annotations

import math
from typing import Any

DASH = "—"
KGF_MM_N_PER_M = 9806.65
"""1 kgf/mm in N/m."""


def _finite(value: Any) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))


def pct(value: Any, digits: int = 1) -> str:
    """A ratio as a percentage, ``0.8312 -> '83.1 %'``; missing -> an em dash."""
    return f"{100.0 * value:.{digits}f} %" if _finite(value) else DASH


def num(value: Any, fmt: str = ".1f") -> str:
    """A number in ``fmt``; missing -> an em dash."""
    return format(value, fmt) if _finite(value) else DASH


def count(value: Any) -> str:
    """An integer count with thousands separated, ``12345 -> '12,345'``."""
    return f"{int(value):,}" if _finite(value) else DASH


def mm(value_m: Any, digits: int = 1) -> str:
    """A length in m shown in mm, ``0.0123 -> '12.3 mm'``."""
    return f"{1000.0 * value_m:.{digits}f} mm" if _finite(value_m) else DASH


def seconds(value_s: Any, digits: int = 1) -> str:
    """A duration in s, ``61.24 -> '61.2 s'``."""
    return f"{value_s:.{digits}f} s" if _finite(value_s) else DASH


def deg(value_rad: Any, digits: int = 1) -> str:
    """An angle in rad shown in degrees, ``0.125 -> '7.2°'``."""
    return f"{math.degrees(value_rad):.{digits}f}°" if _finite(value_rad) else DASH


def kgf_mm(value_n_per_m: Any) -> str:
    """A stiffness in N/m shown in kgf/mm with 3 decimals."""
    return num(value_n_per_m / KGF_MM_N_PER_M, ".3f") if _finite(value_n_per_m) else DASH
