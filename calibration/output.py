"""Writing a calibration: the springs file (docs/formats.md) and the ``--report`` directory.

In: a :class:`~calibration.result.Calibration` and target paths. Out: ``springs.toml``
(:func:`pipeline.fileio.springs_file.springs_file_text`, written atomically) and, for the
report, SVG + PNG figures (residual per hold, predicted vs measured, the constants with their
intervals), each with its data as CSV, plus ``calibration.json`` (:meth:`Calibration.to_dict`).
Figures are drawn by :mod:`calibration.figures`; this module only writes files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from calibration.errors import UnidentifiedError
from calibration.result import Calibration
from pipeline.fileio.outputs import OutputDir, check_output_file, write_text_atomic
from pipeline.fileio.springs_file import SPRINGS, springs_file_text

if TYPE_CHECKING:
    from pipeline.robot.model import Robot


def springs_text(cal: Calibration, robot: Robot | None = None) -> str:
    """The springs file text of ``cal`` (values, 1-sigma, the ``[fit]`` summary with the
    ``[fit.robot]`` record of ``robot`` and, in imu mode, the ``[imu]`` table with the fitted
    mounting)."""
    comment = (f"tire springs fitted by swaylab calibrate ({cal.mode} mode, {cal.model} model, "
               f"{len(cal.holds)} holds)")
    return springs_file_text(cal.springs, sigma=cal.sigma_dict(), fit=cal.fit_summary(),
                             comment=comment, imu_mounting_rotvec_rad=cal.imu_mount_rad,
                             imu_mounting_sigma_rad=cal.imu_mount_sigma_rad, robot=robot)


def write_springs(cal: Calibration, path: str | Path, *, overwrite: bool = False,
                  allow_unidentified: bool = False, robot: Robot | None = None) -> Path:
    """Write ``cal``'s springs file at ``path`` (temp name + rename). Refuses a result whose
    constants the holds do not identify unless ``allow_unidentified``."""
    if not cal.identifiable and not allow_unidentified:
        raise UnidentifiedError("not writing per-foot springs the holds do not identify ("
                                + "; ".join(cal.unidentified) + "); pass --allow-unidentified "
                                "to write them anyway", calibration=cal)
    p = check_output_file(path, kind="toml", what=SPRINGS, overwrite=overwrite)
    return write_text_atomic(p, springs_text(cal, robot))


def write_calibration_report(cal: Calibration, directory: str | Path, *,
                             overwrite: bool = False) -> Path:
    """The ``--report`` directory: ``calibration.json`` and, per figure NAME,
    ``NAME.svg``, ``NAME.png`` and ``NAME.csv`` (the plotted data)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from calibration.figures import FIGURES

    with OutputDir(directory, command="calibrate", overwrite=overwrite) as out:
        out.file("calibration.json").write_text(
            json.dumps(cal.to_dict(), indent=1, allow_nan=False) + "\n", encoding="utf-8")
        for name, build in FIGURES.items():
            fig, table = build(cal)
            try:
                for ext in ("svg", "png"):
                    fig.savefig(out.file(f"{name}.{ext}"), dpi=120)
            finally:
                plt.close(fig)
            table.to_csv(out.file(f"{name}.csv"), index=False)
    return Path(directory)

