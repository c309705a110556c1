"""The simulator's true tire springs: per-foot random variation, two-stage Tweels, JSON I/O.

In: a leg count, a tire model (``"pneumatic"`` or ``"tweel"``), a relative spread and a numpy
Generator; or a springs JSON file. Out: a :class:`~pipeline.statics.springs.Springs` and its
JSON-safe dict (the ``springs`` block of ``NAME.truth.json``).

Pneumatic tires (ATHLETE's: 3-5 kgf/mm): each foot's k_xx, k_yy, k_zz are drawn independently
as 4 kgf/mm x (1 + spread x U(-1, 1)); the default spread 0.25 spans exactly 3-5 kgf/mm.
Tweels (two-stage): k_zz = 7.5 kgf/mm and k_zz2 = 40 kgf/mm, each x (1 + spread x U(-1, 1)),
break load 500 kgf, tangential stiffness equal to that foot's first stage.

Springs JSON (N/m, N): ``{"model": "linear"|"two-stage", "k_xx": [L], "k_yy": [L],
"k_zz": [L], "k_zz2": [L], "f_break_n": [L]}`` (the last two only for two-stage; scalars are
broadcast to every leg). A whole ``NAME.truth.json`` is accepted too (its ``springs`` block).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import SpringsError
from pipeline.simulate.errors import SimulationConfigError, SpringsFileError
from pipeline.statics.springs import ATHLETE_PNEUMATIC_K_N_PER_M, KGF_N, Springs

TIRE_MODELS: tuple[str, ...] = ("pneumatic", "tweel")
DEFAULT_SPREAD = 0.25
TWEEL_K1_N_PER_M = 7.5 * KGF_N * 1000.0
TWEEL_K2_N_PER_M = 40.0 * KGF_N * 1000.0
TWEEL_BREAK_N = 500.0 * KGF_N


def true_springs(n_legs: int, rng: np.random.Generator, *, model: str = "pneumatic",
                 spread: float = DEFAULT_SPREAD) -> Springs:
    """Random per-foot true springs (see module docstring). ``spread`` in [0, 0.9]."""
    if model not in TIRE_MODELS:
        raise SimulationConfigError(f"unknown tire model {model!r}; use one of {TIRE_MODELS}")
    if not (np.isfinite(spread) and 0.0 <= spread <= 0.9):
        raise SimulationConfigError(f"spring spread must lie in [0, 0.9], got {spread!r}")

    def draw(nominal: float) -> np.ndarray:
        return nominal * (1.0 + spread * rng.uniform(-1.0, 1.0, n_legs))

    if model == "pneumatic":
        k = ATHLETE_PNEUMATIC_K_N_PER_M
        k_xx, k_yy, k_zz = draw(k), draw(k), draw(k)
        return Springs.create(n_legs, k_xx, k_yy, k_zz)
    k1, k2 = draw(TWEEL_K1_N_PER_M), draw(TWEEL_K2_N_PER_M)
    return Springs.create(n_legs, k1, k1, k1, k_zz2=k2, f_break_n=TWEEL_BREAK_N)


def springs_to_dict(springs: Springs) -> dict[str, Any]:
    """JSON-safe dict (N/m, N) of ``springs``; the inverse of :func:`springs_from_dict`."""
    out: dict[str, Any] = {
        "model": springs.model,
        "k_xx": springs.k_xx_n_per_m.tolist(),
        "k_yy": springs.k_yy_n_per_m.tolist(),
        "k_zz": springs.k_zz_n_per_m.tolist(),
    }
    if springs.k_zz2_n_per_m is not None and springs.f_break_n is not None:
        out["k_zz2"] = springs.k_zz2_n_per_m.tolist()
        out["f_break_n"] = springs.f_break_n.tolist()
    return out


def springs_from_dict(d: dict[str, Any], n_legs: int, source: str = "springs") -> Springs:
    """Springs from a dict of the JSON format; raises SpringsFileError naming ``source``."""
    if "springs" in d and isinstance(d["springs"], dict):
        d = d["springs"]
    missing = [k for k in ("k_xx", "k_yy", "k_zz") if k not in d]
    if missing:
        raise SpringsFileError(f"{source}: missing {', '.join(missing)} (N/m per leg)")
    model = d.get("model", "two-stage" if "k_zz2" in d else "linear")
    if model not in ("linear", "two-stage"):
        raise SpringsFileError(f"{source}: model must be 'linear' or 'two-stage', got {model!r}")
    if model == "two-stage" and ("k_zz2" not in d or "f_break_n" not in d):
        raise SpringsFileError(f"{source}: a two-stage spring needs k_zz2 and f_break_n")
    try:
        if model == "two-stage":
            return Springs.create(n_legs, d["k_xx"], d["k_yy"], d["k_zz"],
                                  k_zz2=d["k_zz2"], f_break_n=d["f_break_n"])
        return Springs.create(n_legs, d["k_xx"], d["k_yy"], d["k_zz"])
    except SpringsError as err:
        raise SpringsFileError(f"{source}: {err}") from err
    except (TypeError, ValueError) as err:
        raise SpringsFileError(f"{source}: spring constants must be numbers ({err})") from err


def load_springs_file(path: str | Path, n_legs: int) -> Springs:
    """Springs from a JSON file (see module docstring)."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except OSError as err:
        raise SpringsFileError(f"cannot read springs file {p}: {err.strerror}") from err
    except json.JSONDecodeError as err:
        raise SpringsFileError(f"springs file {p} is not valid JSON: {err}") from err
    if not isinstance(d, dict):
        raise SpringsFileError(f"springs file {p}: expected a JSON object")
    return springs_from_dict(d, n_legs, str(p))
