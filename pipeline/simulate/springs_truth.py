"""The simulator's true tire springs: per-foot random variation, two-stage Tweels.

In: a leg count L, a tire model (``"pneumatic"`` or ``"tweel"``), a relative spread, a numpy
Generator and the nominal stiffness (default ATHLETE's 4 kgf/mm; another robot's is its robot
file's ``[defaults] k_zz``). Out: a :class:`~pipeline.statics.springs.Springs`. Springs
files (the TOML that ``swaylab calibrate`` writes, or the JSON of a truth sidecar) are read
and written by :mod:`pipeline.fileio.springs_file`, the one springs reader and writer.

Pneumatic tires (ATHLETE's: 3-5 kgf/mm) or any robot's foot pads: each foot's k_xx, k_yy,
k_zz are drawn independently as k_nominal x (1 + spread x U(-1, 1)); with ATHLETE's 4 kgf/mm
the default spread 0.25 spans exactly 3-5 kgf/mm.
Tweels (two-stage): k_zz = 7.5 kgf/mm and k_zz2 = 40 kgf/mm, each x (1 + spread x U(-1, 1)),
break load 500 kgf, tangential stiffness equal to that foot's first stage.

"""

from __future__ import annotations

import numpy as np

from pipeline.simulate.errors import SimulationConfigError
from pipeline.statics.springs import ATHLETE_PNEUMATIC_K_N_PER_M, KGF_N, Springs

TIRE_MODELS: tuple[str, ...] = ("pneumatic", "tweel")
DEFAULT_SPREAD = 0.25
TWEEL_K1_N_PER_M = 7.5 * KGF_N * 1000.0
TWEEL_K2_N_PER_M = 40.0 * KGF_N * 1000.0
TWEEL_BREAK_N = 500.0 * KGF_N


def true_springs(n_legs: int, rng: np.random.Generator, *, model: str = "pneumatic",
                 spread: float = DEFAULT_SPREAD,
                 nominal_k_n_per_m: float = ATHLETE_PNEUMATIC_K_N_PER_M) -> Springs:
    """Random per-foot true springs (see module docstring). ``spread`` in [0, 0.9];
    ``nominal_k_n_per_m`` (N/m, > 0) the pneumatic model's centre."""
    if model not in TIRE_MODELS:
        raise SimulationConfigError(f"unknown tire model {model!r}; use one of {TIRE_MODELS}")
    if not (np.isfinite(spread) and 0.0 <= spread <= 0.9):
        raise SimulationConfigError(f"spring spread must lie in [0, 0.9], got {spread!r}")

    if not (np.isfinite(nominal_k_n_per_m) and nominal_k_n_per_m > 0):
        raise SimulationConfigError(f"nominal stiffness must be > 0 N/m, got "
                                    f"{nominal_k_n_per_m!r}")

    def draw(nominal: float) -> np.ndarray:
        return nominal * (1.0 + spread * rng.uniform(-1.0, 1.0, n_legs))

    if model == "pneumatic":
        k = nominal_k_n_per_m
        k_xx, k_yy, k_zz = draw(k), draw(k), draw(k)
        return Springs.create(n_legs, k_xx, k_yy, k_zz)
    k1, k2 = draw(TWEEL_K1_N_PER_M), draw(TWEEL_K2_N_PER_M)
    return Springs.create(n_legs, k1, k1, k1, k_zz2=k2, f_break_n=TWEEL_BREAK_N)
