"""Figures of the report, built from a results document (matplotlib, Agg; no I/O here).

In: a validated results document (:mod:`reports.schema`). Out: :class:`ReportFigure` items,
each a matplotlib Figure with its name, title, caption (what it shows and how to read it) and
the rows of data it plots (saved beside it as CSV by :mod:`reports.write`):

* ``timeline_<walk>`` -- max torque ratio over the loaded legs' joints against time, estimated
  and measured (thesis Figs. 7.3, 7.6), lift-to-plant spans shaded and labelled with the leg;
* ``steps_<walk>`` -- per-step peaks: measured, estimated, predicted reference and predicted
  sway over the walk's footfalls (Fig. 7.6's comparison);
* ``approaches_<walk>`` -- every approach's predicted peak over the walk's footfalls
  (Fig. 6.18);
* ``springs`` -- the per-foot vertical stiffness with its 1-sigma interval;
* ``calibration_residuals`` -- the normalised residual of every sensor in every hold;
* ``terrain_<walk>`` -- plan view of the walk's footfalls coloured by their ground height;
* ``stiffness_<walk>`` -- the same coloured by the stiffness learned while walking, soft and
  hard ground marked;
* ``slips_<walk>`` -- plan view of the footfalls with every slip drawn as an arrow from the
  footfall it left (its length exaggerated, the distance written beside it);
* ``torque_bias_<walk>`` -- the per-joint torque-sensor bias with its 1-sigma interval,
  flagged sensors in red.

Colours, labels and the figure/SVG/PNG helpers are the rendering toolkit's
(:mod:`reports.render.style`, shared with the batch pages): SVG output is deterministic (fixed
hash salt, no date), so the same results give the same HTML and PDF bytes; its text is SVG text
(escaped by matplotlib), in DejaVu Sans. Legends sit above the plot, where they cover no bar.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from matplotlib.figure import Figure

from reports.compare import SOURCES, is_thesis_robot, leg_label, walks
from reports.render.formats import KGF_MM_N_PER_M
from reports.render.style import COLOURS, LABELS, legend_above, new_figure, png_bytes, svg_text

__all__ = ["ReportFigure", "build_figures", "close_all", "png_bytes", "svg_text"]

BAR_STEPS = 40
"""Walks with more steps plot their per-step peaks as lines, not bars."""
SPAN_COLOURS = {"lift": "#fde0c5", "swing": "#fcd0a1", "plant": "#fde0c5"}
LABEL_FOOTFALLS = 60
"""Plan views of walks with more footfalls label only the notable ones (the highest and
lowest ground, soft and hard ground): hundreds of labels are a blur, and each costs the
SVG, PNG and PDF renderers a text block (seconds on a 1-hour walk). Their markers are not
clipped (the axes hold every footfall): a clip group per marker doubled the SVG's nodes."""
RASTER_MARKERS = 100
"""A marker layer of more than this many markers (the footfalls of a long walk, the
calibration's residuals) is drawn as one image in the SVG (:data:`reports.render.style.
SVG_RASTER_DPI`; axes, labels and text stay vector): each vector marker is an SVG element
the PDF renderer draws on its own, about 1.5 ms each (a one-hour walk's two plan views and
the residuals held 1,400 of them, 2 s of the PDF). The PNG is unchanged; the data is in the
CSV beside the figure."""


def _dense(n: int) -> bool:
    """Whether a layer of ``n`` markers is drawn rasterized (:data:`RASTER_MARKERS`)."""
    return n > RASTER_MARKERS


LABEL_EXTREMES = 5
"""On a long walk the terrain map labels this many of the highest and of the lowest
footfalls."""


def _labelled(values: list[float], notable: list[bool]) -> list[bool]:
    """Which of the footfalls (values: their ground heights or NaN) a plan view labels:
    every one on a walk of at most ``LABEL_FOOTFALLS``, else the ``notable`` ones and the
    ``LABEL_EXTREMES`` highest and lowest finite ``values``."""
    if len(values) <= LABEL_FOOTFALLS:
        return [True] * len(values)
    finite = sorted((v, i) for i, v in enumerate(values) if math.isfinite(v))
    ends = {i for _, i in finite[:LABEL_EXTREMES] + finite[-LABEL_EXTREMES:]}
    return [bool(n) or i in ends for i, n in enumerate(notable)]


@dataclass
class ReportFigure:
    """One figure: ``name`` (file stem), ``title``, ``caption``, the Figure and its data rows."""

    name: str
    title: str
    caption: str
    figure: Figure
    rows: list[dict[str, Any]] = field(default_factory=list)
    _svg: str | None = field(default=None, repr=False)

    def svg(self) -> str:
        """The SVG text with ids prefixed by the name (rendered once, then kept)."""
        if self._svg is None:
            self._svg = svg_text(self.figure, self.name)
        return self._svg

    def keep_svg(self, text: str) -> None:
        """Keep ``text`` as the SVG (this figure's, rendered by another process)."""
        self._svg = text


def _pct(v: Any) -> float:
    return 100.0 * float(v) if isinstance(v, int | float) and not isinstance(v, bool) \
        else math.nan


def _limit_line(ax: Any, doc: Mapping[str, Any]) -> None:
    ax.axhline(100.0 * doc["run"]["thresholds"]["fail_ratio"], color=COLOURS["limit"], lw=0.8,
               ls="--")


def _axes(width_in: float, height_in: float) -> tuple[Figure, Any]:
    fig = new_figure(width_in, height_in)
    return fig, fig.add_subplot(1, 1, 1)


def timeline(doc: Mapping[str, Any], role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Max torque ratio vs time, estimated and measured (Figs. 7.3, 7.6)."""
    s = walk["series"] or {"t": [], "estimated_max_ratio": [], "measured_max_ratio": []}
    fig, ax = _axes(10, 3.6)
    if len(walk["steps"]) <= BAR_STEPS:  # a long walk: spans and labels would be a blur
        for m in walk["moves"]:
            if m["kind"] in SPAN_COLOURS and m["t_start"] is not None \
                    and m["t_end"] is not None:
                ax.axvspan(m["t_start"], m["t_end"], color=SPAN_COLOURS[m["kind"]], lw=0)
        for st in walk["steps"]:
            if st["t_start"] is not None:
                ax.text(st["t_start"], 2, f"↑{st['leg']}", fontsize=7, va="bottom")
    ax.plot(s["t"], [_pct(v) for v in s["measured_max_ratio"]], lw=0.6,
            color=COLOURS["measured"], label=LABELS["measured"])
    ax.plot(s["t"], [_pct(v) for v in s["estimated_max_ratio"]], lw=1.0,
            color=COLOURS["estimated"], label=LABELS["estimated"])
    _limit_line(ax, doc)
    ax.set_xlabel("time, s (joint-state clock)")
    ax.set_ylabel("max torque ratio, % τmax")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    legend_above(fig, ax, ncol=2)
    rows = [{"t_s": t, "estimated_max_ratio": e, "measured_max_ratio": m}
            for t, e, m in zip(s["t"], s["estimated_max_ratio"], s["measured_max_ratio"],
                               strict=True)]
    return ReportFigure(
        f"timeline_{role}", f"{role} walk: torque ratio over time",
        f"The largest torque ratio over the joints of the loaded legs at every sample of the "
        f"{role} walk (thesis Figs. 7.3 and 7.6): black is the model at the logged pose, red "
        "the torque sensors after their bias is removed. Shaded spans are a foot's lift, swing "
        "and plant, labelled with the leg that steps (short walks only); the dashed line is "
        "100 % τmax, above "
        "which a joint saturates. Each point is the peak of its time bin, so no peak is lost.",
        fig, rows)


def step_peaks(doc: Mapping[str, Any], role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Per-step peaks of the four sources as grouped bars."""
    steps = walk["steps"]
    fig, ax = _axes(10, 3.6)
    width = 0.2
    for k, src in enumerate(SOURCES):
        ys = [_pct(st[f"{src}_peak"]) for st in steps]
        if len(steps) <= BAR_STEPS:
            xs = [st["step"] + (k - 1.5) * width for st in steps]
            ax.bar(xs, ys, width, color=COLOURS[src], label=LABELS[src])
        else:  # a long walk: one line per source
            ax.plot([st["step"] for st in steps], ys, lw=0.8, color=COLOURS[src],
                    label=LABELS[src])
    _limit_line(ax, doc)
    if len(steps) <= BAR_STEPS:
        ax.set_xticks([st["step"] for st in steps],
                      [f"{st['step']}\n↑{st['leg']}" for st in steps], fontsize=7)
    ax.set_xlabel("step (leg lifted)")
    ax.set_ylabel("peak torque ratio, % τmax")
    ax.grid(alpha=0.3, axis="y")
    legend_above(fig, ax, ncol=4)
    rows = [{"step": st["step"], "leg": st["leg"], **{f"{s}_peak": st[f"{s}_peak"]
                                                       for s in SOURCES}} for st in steps]
    return ReportFigure(
        f"steps_{role}", f"{role} walk: peak torque ratio per step",
        f"For each step of the {role} walk (a foot's lift, swing and plant with the body "
        "shift before it), the highest torque ratio reached: measured by the torque sensors, "
        "estimated by the model at the logged pose, and predicted by the planner for the "
        "reference and the sway gait over the same footfalls. Bars above the dashed 100 % line "
        "saturate; the gap between the grey and blue bars is what sway saves on that step.",
        fig, rows)


def approach_peaks(doc: Mapping[str, Any], role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Each approach's predicted peak (Fig. 6.18)."""
    apps = walk["approaches"]
    fig, ax = _axes(7, 3.2)
    ax.barh([a["name"] for a in apps][::-1], [_pct(a["peak"]) for a in apps][::-1],
            color="tab:blue")
    ax.axvline(100.0 * doc["run"]["thresholds"]["fail_ratio"], color=COLOURS["limit"], lw=0.8,
               ls="--")
    ax.set_xlabel("peak torque ratio over the walk, % τmax")
    ax.grid(alpha=0.3, axis="x")
    rows = [{k: a[k] for k in ("name", "peak", "peak_step", "critical_joint",
                               "friction_needed", "payload_capacity_kg")} for a in apps]
    return ReportFigure(
        f"approaches_{role}", f"{role} walk: peak torque ratio by approach",
        f"The planner's predicted peak over the {role} walk's own footfalls for the reference "
        "gait and every optimisation (thesis Fig. 6.18): sway moves the body, the null-space "
        "LPs redistribute the contact forces, the combined ones do both. Shorter is better; "
        "the dashed line is saturation.", fig, rows)


def terrain(role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Plan view of every footfall coloured by its ground height (mm), labelled leg/step."""
    feet = [f for f in walk["footfalls"] if f["x_m"] is not None and f["y_m"] is not None]
    fig, ax = _axes(7, 4.2)
    mm = [1000.0 * f["ground_z_m"] if f["ground_z_m"] is not None else math.nan for f in feet]
    lim = max([abs(v) for v in mm if math.isfinite(v)] + [1.0])
    sc = ax.scatter([f["x_m"] for f in feet], [f["y_m"] for f in feet], c=mm, cmap="coolwarm",
                    vmin=-lim, vmax=lim, s=60, edgecolors="k", linewidths=0.5, clip_on=False,
                    rasterized=_dense(len(feet)))
    for f, v, show in zip(feet, mm, _labelled(mm, [False] * len(feet)), strict=True):
        if show:
            ax.annotate(f"{f['leg']}/{f['step']}\n{v:+.1f}", (f["x_m"], f["y_m"]), fontsize=6,
                        xytext=(5, 3), textcoords="offset points")
    fig.colorbar(sc, ax=ax, label="ground height, mm")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, m ({W})")
    ax.set_ylabel("y, m ({W})")
    ax.grid(alpha=0.3)
    rows = [{k: f[k] for k in ("leg", "step", "t_down", "t_up", "x_m", "y_m", "ground_z_m",
                               "ground_z_sigma_m")} for f in walk["footfalls"]]
    return ReportFigure(
        f"terrain_{role}", f"{role} walk: ground height under every footfall",
        f"Plan view of the {role} walk's footfalls (label: leg/step, step 0 the first stance; "
        "height in mm), each coloured by the height of the ground under the tire, measured when "
        "the foot took load; z = 0 is the plane through the first stance (of each walk, "
        "in its own frame, when the log holds several; level, or the slope the walk's ground "
        "row gives). Thesis §5.3.5 tolerates bumps of "
        "10-15 mm at the sway gait's critical step."
        + (f" With {len(feet)} footfalls only the {LABEL_EXTREMES} highest and lowest are "
           "labelled (every one is in the CSV)." if len(feet) > LABEL_FOOTFALLS else ""),
        fig, rows)


def stiffness_map(role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Plan view of every footfall coloured by the stiffness learned while walking (kgf/mm),
    soft ground marked with a down triangle, hard with an up one, unknown hollow."""
    feet = [f for f in walk["footfalls"] if f["x_m"] is not None and f["y_m"] is not None]
    fig, ax = _axes(7, 4.2)
    known = [f for f in feet if f.get("k_zz") is not None]
    k = [f["k_zz"] / KGF_MM_N_PER_M for f in known]
    marker = {"soft": "v", "hard": "^", "normal": "o"}
    lo, hi = (min(k), max(k)) if k else (0.0, 1.0)
    sc = None
    for kind, m in marker.items():
        sel = [(f, v) for f, v in zip(known, k, strict=True) if f.get("ground") == kind]
        if sel:
            sc = ax.scatter([f["x_m"] for f, _ in sel], [f["y_m"] for f, _ in sel],
                            c=[v for _, v in sel], cmap="viridis", vmin=lo, vmax=hi + 1e-9,
                            marker=m, s=90 if kind != "normal" else 60, edgecolors="k",
                            linewidths=0.8 if kind != "normal" else 0.4, label=kind,
                            clip_on=False, rasterized=_dense(len(sel)))
    unknown = [f for f in feet if f.get("k_zz") is None]
    if unknown:
        ax.scatter([f["x_m"] for f in unknown], [f["y_m"] for f in unknown], s=60,
                   facecolors="none", edgecolors="0.5", label="unknown", clip_on=False,
                   rasterized=_dense(len(unknown)))
    for f, show in zip(feet, _labelled([math.nan] * len(feet),
                                       [f.get("ground") in ("soft", "hard") for f in feet]),
                       strict=True):
        if not show:
            continue
        text = f"{f['leg']}/{f['step']}"
        if f.get("k_zz") is not None:
            text += f"\n{f['k_zz'] / KGF_MM_N_PER_M:.2f}"
        ax.annotate(text, (f["x_m"], f["y_m"]), fontsize=6, xytext=(5, 3),
                    textcoords="offset points")
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="k_zz, kgf/mm")
    ax.legend(fontsize=7, loc="best")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, m ({W})")
    ax.set_ylabel("y, m ({W})")
    ax.grid(alpha=0.3)
    rows = [{k_: f.get(k_) for k_ in ("leg", "step", "t_down", "t_up", "x_m", "y_m", "k_zz",
                                      "k_zz_sigma", "ground")} for f in walk["footfalls"]]
    return ReportFigure(
        f"stiffness_{role}", f"{role} walk: ground stiffness under every footfall",
        f"Plan view of the {role} walk's footfalls (label: leg/step and k in kgf/mm), each "
        "coloured by its effective vertical stiffness (tire and ground in series) learned from "
        "how the body settled as the load moved between the feet (thesis §7.5.2); a down "
        "triangle is soft ground, an up triangle hard (more than 3 sigma from the springs "
        "used), hollow circles footfalls whose load never changed enough to learn it from."
        + (f" With {len(feet)} footfalls only the soft and hard ones are labelled (every one "
           "is in the CSV)." if len(feet) > LABEL_FOOTFALLS else ""),
        fig, rows)


def _slip_origin(walk: Mapping[str, Any], slip: Mapping[str, Any]) -> tuple[float, float] | None:
    """Where the slipping foot stood: its footfall whose stance holds the slip's start."""
    for f in walk["footfalls"]:
        if f["leg"] == slip["leg"] and f["x_m"] is not None and f["y_m"] is not None \
                and f["t_down"] - 1e-6 <= slip["t_start"] <= f["t_up"] + 1e-6:
            return float(f["x_m"]), float(f["y_m"])
    return None


def slips_map(role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Plan view of the footfalls (grey) with each slip an arrow from its footfall along its
    (dx, dy) in {W}, scaled up so that the longest is 0.3 m, labelled leg, mm and time."""
    feet = [f for f in walk["footfalls"] if f["x_m"] is not None and f["y_m"] is not None]
    fig, ax = _axes(7, 4.2)
    ax.scatter([f["x_m"] for f in feet], [f["y_m"] for f in feet], s=40, color="0.8",
               edgecolors="0.5", linewidths=0.5, clip_on=False, rasterized=_dense(len(feet)))
    slips = [(s, _slip_origin(walk, s)) for s in walk["slips"]]
    longest = max([float(s["distance_m"] or 0.0) for s, _ in slips] + [1e-3])
    scale = 0.3 / longest
    for s, xy in slips:
        if xy is None:
            continue
        ax.annotate("", xy=(xy[0] + scale * s["dx_m"], xy[1] + scale * s["dy_m"]), xytext=xy,
                    arrowprops={"arrowstyle": "-|>", "color": COLOURS["measured"], "lw": 1.5})
        ax.scatter([xy[0]], [xy[1]], s=90, facecolors="none", edgecolors=COLOURS["measured"],
                   linewidths=1.2)
        ax.annotate(f"leg {s['leg']}: {1000 * float(s['distance_m'] or 0.0):.0f} mm\n"
                    f"t = {s['t_start']:.1f} s", xy, fontsize=7, xytext=(0, -10), ha="center",
                    va="top", textcoords="offset points", color=COLOURS["measured"])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, m ({W})")
    ax.set_ylabel("y, m ({W})")
    ax.grid(alpha=0.3)
    rows = [{**s, "x_m": None if xy is None else xy[0], "y_m": None if xy is None else xy[1]}
            for s, xy in slips]
    return ReportFigure(
        f"slips_{role}", f"{role} walk: where loaded feet slid",
        f"Plan view of the {role} walk's footfalls (grey) and every slip found (thesis §7.5.4): "
        "an arrow from the footfall the foot slid from (ringed), along the direction it slid "
        "in {W}, "
        f"drawn {scale:.0f} times its length (the longest at 0.3 m), labelled with the leg, "
        "the distance and the time the slide began.", fig, rows)


def springs_figure(doc: Mapping[str, Any]) -> ReportFigure:
    """k_zz per foot with 1-sigma error bars (kgf/mm)."""
    sp = doc["springs"]
    legs = list(range(1, len(sp["k_zz"]) + 1))
    k = [v / KGF_MM_N_PER_M for v in sp["k_zz"]]
    sig = [0.0 if s is None else s / KGF_MM_N_PER_M for s in (sp["k_zz_sigma"] or [None] * len(k))]
    fig, ax = _axes(6, 3)
    ax.errorbar(legs, k, yerr=sig, fmt="o", capsize=4, color="k")
    ax.set_xticks(legs, [f"leg {leg_label(doc, i)}" for i in legs])
    ax.set_ylabel("k_zz, kgf/mm")
    ax.grid(alpha=0.3)
    rows = [{"leg": i, "k_zz_n_per_m": sp["k_zz"][i - 1],
             "k_zz_sigma_n_per_m": (sp["k_zz_sigma"] or [None] * len(k))[i - 1]} for i in legs]
    return ReportFigure(
        "springs", "tire spring constants",
        f"Vertical stiffness of each tire ({sp['source']}), with its 1-σ interval where the "
        "calibration gives one; 1 kgf/mm = 9806.65 N/m"
        + (", ATHLETE's pneumatic tires are 3-5 kgf/mm" if is_thesis_robot(doc) else "")
        + ". Points whose intervals do not overlap are feet the fit tells apart.",
        fig, rows)


def residuals_figure(doc: Mapping[str, Any]) -> ReportFigure:
    """Normalised residual per hold, one marker per sensor."""
    res = doc["calibration"]["residuals"]
    holds = sorted({r["hold"] for r in res}, key=str)
    pos = {h: i for i, h in enumerate(holds)}
    fig, ax = _axes(8, 3)
    ax.plot([pos[r["hold"]] for r in res], [r["normalised"] for r in res], "o", ms=3,
            color="k", rasterized=_dense(len(res)))
    for y in (-3, 3):
        ax.axhline(y, color=COLOURS["limit"], lw=0.8, ls="--")
    ax.set_xticks(range(len(holds)), [str(h) for h in holds], fontsize=7)
    ax.set_xlabel("hold")
    ax.set_ylabel("residual / σ")
    ax.grid(alpha=0.3)
    return ReportFigure(
        "calibration_residuals", "calibration residuals",
        "For every still hold of the calibration run and every sensor, measured minus the "
        "spring-mass model's prediction with the fitted springs, divided by the measurement's "
        "noise. A good fit scatters within ±3 (dashed); a hold far outside points at a sensor "
        "or a pose the model does not explain.", fig, [dict(r) for r in res])


def bias_figure(role: str, walk: Mapping[str, Any]) -> ReportFigure:
    """Per-joint torque-sensor bias ± sigma; flagged joints in red."""
    sens = walk["sensors"]
    names = sens["joint_names"]
    flagged = set(sens["flagged"])
    fig, ax = _axes(10, 3.2)
    xs = list(range(len(names)))
    sig = [0.0 if s is None else s for s in sens["bias_sigma_nm"]]
    bias = [math.nan if b is None else b for b in sens["bias_nm"]]
    ax.errorbar(xs, bias, yerr=sig, fmt="o", ms=3, capsize=2, color="k")
    bad = [i for i, n in enumerate(names) if n in flagged]
    if bad:
        ax.plot(bad, [bias[i] for i in bad], "o", ms=6, color=COLOURS["measured"],
                label="flagged")
        ax.legend(fontsize=7)
    ax.set_xticks(xs, [str(i + 1) for i in xs], fontsize=6)
    ax.set_xlabel("joint (index in the report's sensor table)")
    ax.set_ylabel("bias, N·m")
    ax.grid(alpha=0.3)
    rows = [{"joint": n, "bias_nm": b, "bias_sigma_nm": s, "flagged": n in flagged}
            for n, b, s in zip(names, sens["bias_nm"], sens["bias_sigma_nm"], strict=True)]
    return ReportFigure(
        f"torque_bias_{role}", f"{role} walk: torque-sensor biases",
        "The constant offset of every joint's torque sensor, estimated from the walk's still "
        "periods against the model, with its 1-σ standard error; joints are numbered as in "
        "the sensor table. Red points are sensors whose residual exceeds their noise after "
        "the bias is removed: broken or mis-scaled, their measured torque is not trusted.",
        fig, rows)


def build_figures(doc: Mapping[str, Any]) -> list[ReportFigure]:
    """Every figure the results support, in report order."""
    figs = []
    if doc.get("springs") is not None:
        figs.append(springs_figure(doc))
    if doc.get("calibration") and doc["calibration"].get("residuals"):
        figs.append(residuals_figure(doc))
    for role, walk in walks(doc):
        if walk["series"]:
            figs.append(timeline(doc, role, walk))
        if walk["steps"]:
            figs.append(step_peaks(doc, role, walk))
        if walk["approaches"]:
            figs.append(approach_peaks(doc, role, walk))
        if walk.get("footfalls"):
            figs.append(terrain(role, walk))
        if any(f.get("k_zz") is not None for f in walk.get("footfalls") or []):
            figs.append(stiffness_map(role, walk))
        if walk.get("slips") and walk.get("footfalls"):
            figs.append(slips_map(role, walk))
        if walk["sensors"] and walk["sensors"]["joint_names"]:
            figs.append(bias_figure(role, walk))
    return figs


def close_all(figs: list[ReportFigure]) -> None:
    """Release the figures' artists (they are not pyplot's: nothing else holds them)."""
    for f in figs:
        f.figure.clear()
