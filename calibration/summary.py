"""A calibration in a few lines of text (what ``swaylab calibrate`` prints).

In: a :class:`~calibration.result.Calibration`. Out: lines of text (kgf/mm and percent).
"""

from __future__ import annotations

import numpy as np

from calibration.result import Calibration
from pipeline.statics.springs import KGF_N


def summary_lines(cal: Calibration) -> list[str]:
    """Mode, model, fit quality, k_zz per foot with sigma, identifiability, warnings."""
    kgf_mm = KGF_N * 1000.0
    out = [f"{len(cal.holds)} holds, {cal.mode} mode, {cal.model} springs, chi2/dof "
           f"{cal.chi2 / max(cal.dof, 1):.3g}, rank {cal.rank}/{len(cal.parameter_names)}, "
           f"condition {cal.condition_number:.3g}"]
    k = cal.springs.k_zz_n_per_m
    for i in range(cal.n_legs):
        rel = 100.0 * cal.k_zz_sigma_n_per_m[i] / k[i]
        out.append(f"  leg{i + 1}: k_zz {k[i]:9.0f} N/m ({k[i] / kgf_mm:.3f} kgf/mm) "
                   f"+- {rel:.2f} % (bootstrap {100.0 * cal.bootstrap_sigma[i] / k[i]:.2f} %)")
    if cal.tangential == "fitted" and cal.k_xx_sigma is not None:
        kt = cal.springs.k_xx_n_per_m
        out.append("  k_xx = k_yy fitted: " + ", ".join(f"{v:.0f}" for v in kt) + " N/m")
    else:
        out.append("  k_xx = k_yy = k_zz (the holds do not identify the tangential springs)")
    if cal.model == "two_stage" and cal.springs.k_zz2_n_per_m is not None \
            and cal.springs.f_break_n is not None:
        out.append(f"  second stage k_zz2 {cal.springs.k_zz2_n_per_m[0]:.0f} N/m above "
                   f"{cal.springs.f_break_n[0]:.0f} N")
    lo = cal.loho_error
    out.append(f"  leave-one-hold-out: rms {lo.get('rms_normalised', np.nan):.3g} standard "
               f"errors (worst hold {lo.get('worst_hold')})")
    for name in cal.unidentified:
        out.append(f"  not identified: {name}")
    for w in cal.warnings:
        out.append(f"  warning: {w}")
    return out
