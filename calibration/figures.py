"""Figures of a calibration, each with the table of the data it plots.

In: a :class:`~calibration.result.Calibration`. Out: per figure a matplotlib Figure and a
pandas DataFrame (what :mod:`calibration.output` writes as NAME.svg/.png and NAME.csv):
  residuals_per_hold : normalised residual (measured noise units) of every sensor, per hold,
                       fitted and left-one-hold-out;
  predicted_vs_measured : every hold mean against the model's prediction (m, or the IMU up
                       vector's tilt components in mrad), with the residual below;
  constants : fitted k_zz per foot (kgf/mm) with 1- and 2-sigma intervals and the
                       bootstrap sigma.
No file I/O here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from calibration.result import Calibration
from pipeline.statics.springs import KGF_N

KGF_MM = KGF_N * 1000.0
"""N/m per kgf/mm."""


def _kind(sensor: str) -> str:
    return sensor.split("_")[0]


def residuals_per_hold(cal: Calibration) -> tuple[Any, pd.DataFrame]:
    """Normalised residual of every hold and sensor (fit and leave-one-hold-out)."""
    table = pd.DataFrame(cal.residuals, columns=["hold", "sensor", "measured", "predicted",
                                                 "sigma", "normalised", "loho"])
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    for kind, marker in (("corner", "o"), ("tire", "s"), ("up", "^")):
        sel = table[table["sensor"].map(_kind) == kind]
        if len(sel):
            ax.scatter(sel["hold"], sel["normalised"], s=14, marker=marker, label=f"{kind} fit")
            ax.scatter(sel["hold"], sel["loho"], s=10, marker=marker, facecolors="none",
                       edgecolors="grey", label=f"{kind} left out")
    ax.axhline(0.0, color="k", lw=0.8)
    for lim in (-2, 2):
        ax.axhline(lim, color="k", lw=0.5, ls=":")
    ax.set_xlabel("hold")
    ax.set_ylabel("residual / standard error")
    ax.set_title(f"Residual per hold ({cal.mode} mode, chi2/dof "
                 f"{cal.chi2 / max(cal.dof, 1):.2f})")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return fig, table


def predicted_vs_measured(cal: Calibration) -> tuple[Any, pd.DataFrame]:
    """Every hold mean against its prediction, by sensor kind."""
    table = pd.DataFrame(cal.residuals, columns=["hold", "sensor", "measured", "predicted",
                                                 "sigma", "normalised", "loho"])
    table["kind"] = table["sensor"].map(_kind)
    kinds = [k for k in ("corner", "tire", "up") if (table["kind"] == k).any()]
    scale = {"corner": (1.0, "m"), "tire": (1e3, "mm"), "up": (1e3, "mrad")}
    residual_scale = {"corner": (1e3, "mm"), "tire": (1e3, "mm"), "up": (1e3, "mrad")}
    fig = Figure(figsize=(4.2 * max(len(kinds), 1), 7))
    for col, kind in enumerate(kinds):
        sel = table[table["kind"] == kind]
        f, unit = scale[kind]
        ax = fig.add_subplot(2, len(kinds), col + 1)
        ax.scatter(sel["measured"] * f, sel["predicted"] * f, s=10)
        lo = float(min(sel["measured"].min(), sel["predicted"].min()) * f)
        hi = float(max(sel["measured"].max(), sel["predicted"].max()) * f)
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"measured {kind} ({unit})")
        ax.set_ylabel(f"predicted ({unit})")
        fr, unit_r = residual_scale[kind]
        ax2 = fig.add_subplot(2, len(kinds), len(kinds) + col + 1)
        ax2.errorbar(sel["measured"] * f, (sel["predicted"] - sel["measured"]) * fr,
                     yerr=sel["sigma"] * fr, fmt=".", ms=3, lw=0.6)
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_xlabel(f"measured {kind} ({unit})")
        ax2.set_ylabel(f"predicted - measured ({unit_r})")
    fig.suptitle("Predicted vs measured hold means")
    fig.tight_layout()
    return fig, table.drop(columns=["kind"])


def constants(cal: Calibration) -> tuple[Any, pd.DataFrame]:
    """k_zz per foot with 1- and 2-sigma intervals and the bootstrap sigma, kgf/mm."""
    legs = np.arange(1, cal.n_legs + 1)
    k = cal.springs.k_zz_n_per_m
    table = pd.DataFrame({
        "leg": legs, "k_zz_n_per_m": k, "k_zz_sigma_n_per_m": cal.k_zz_sigma_n_per_m,
        "bootstrap_sigma_n_per_m": cal.bootstrap_sigma,
        "k_xx_n_per_m": cal.springs.k_xx_n_per_m, "k_yy_n_per_m": cal.springs.k_yy_n_per_m,
    })
    fig = Figure(figsize=(6.5, 6))
    ax = fig.add_subplot(2, 1, 1)
    ax.errorbar(legs, k / KGF_MM, yerr=2 * cal.k_zz_sigma_n_per_m / KGF_MM, fmt="none",
                ecolor="tab:blue", alpha=0.4, lw=6, label="2 sigma")
    ax.errorbar(legs, k / KGF_MM, yerr=cal.k_zz_sigma_n_per_m / KGF_MM, fmt="o",
                color="tab:blue", capsize=4, label="k_zz, 1 sigma")
    ax.set_xticks(legs)
    ax.set_ylabel("k_zz (kgf/mm)")
    ax.set_title(f"Fitted vertical tire stiffness ({cal.model}, {cal.mode} mode)")
    ax.legend(fontsize=8)
    # the intervals are small against the spread between tires: their size on its own
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    width = 0.35
    ax2.bar(legs - width / 2, 100 * cal.k_zz_sigma_n_per_m / k, width, label="1 sigma (fit)")
    ax2.bar(legs + width / 2, 100 * cal.bootstrap_sigma / k, width, label="bootstrap sigma")
    ax2.set_xlabel("leg")
    ax2.set_ylabel("sigma of k_zz (%)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig, table


FIGURES: dict[str, Callable[[Calibration], tuple[Any, pd.DataFrame]]] = {
    "residuals_per_hold": residuals_per_hold,
    "predicted_vs_measured": predicted_vs_measured,
    "constants": constants,
}
"""Figure name -> builder, in report order."""
