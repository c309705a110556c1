"""The plan views of a long walk: every footfall plotted, only the notable ones labelled
(the highest and lowest ground; soft and hard ground), each label the footfall's own."""

from __future__ import annotations

from typing import Any

import numpy as np

from reports.figures import (
    LABEL_EXTREMES,
    LABEL_FOOTFALLS,
    RASTER_MARKERS,
    stiffness_map,
    terrain,
)


def _walk(n: int, soft: tuple[int, ...] = ()) -> dict[str, Any]:
    rng = np.random.default_rng(5)
    z = rng.uniform(-0.004, 0.004, n)
    feet = [{"leg": 1 + i % 6, "step": i, "t_down": float(i), "t_up": i + 0.5,
             "x_m": 0.4 * i, "y_m": float(i % 6), "ground_z_m": float(z[i]),
             "ground_z_sigma_m": 1e-4, "k_zz": 2.0e4 if i in soft else 4.0e4,
             "k_zz_sigma": 500.0, "ground": "soft" if i in soft else "normal"}
            for i in range(n)]
    return {"footfalls": feet}


def _labels(fig: Any) -> list[str]:
    return [t.get_text() for t in fig.figure.axes[0].texts]


def test_a_short_walk_labels_every_footfall() -> None:
    walk = _walk(LABEL_FOOTFALLS)
    assert len(_labels(terrain("reference", walk))) == LABEL_FOOTFALLS
    assert len(_labels(stiffness_map("reference", walk))) == LABEL_FOOTFALLS


def test_a_long_walk_labels_its_extremes_and_its_soft_ground() -> None:
    n = 5 * LABEL_FOOTFALLS
    walk = _walk(n, soft=(17, 123, 250))
    fig = terrain("reference", walk)
    assert len(fig.figure.axes[0].collections[0].get_offsets()) == n  # every footfall drawn
    z_mm = np.array([1000.0 * f["ground_z_m"] for f in walk["footfalls"]])
    order = np.argsort(z_mm)
    ends = [*order[:LABEL_EXTREMES], *order[-LABEL_EXTREMES:]]
    want = {f"{walk['footfalls'][i]['leg']}/{i}\n{z_mm[i]:+.1f}" for i in ends}
    assert set(_labels(fig)) == want
    assert f"only the {LABEL_EXTREMES} highest and lowest" in fig.caption
    labels = _labels(stiffness_map("reference", walk))
    assert sorted(lab.split("\n")[0] for lab in labels) == sorted(
        f"{walk['footfalls'][i]['leg']}/{i}" for i in (17, 123, 250))
    assert all(lab.endswith("2.04") for lab in labels)  # 2e4 N/m in kgf/mm


def _embedded_images(svg: str) -> list[Any]:
    """The PNG images an SVG embeds (base64 data URLs), as RGBA arrays."""
    import base64
    import io
    import re

    from matplotlib.image import imread

    return [imread(io.BytesIO(base64.b64decode(b64)), format="png") for b64 in
            re.findall(r'xlink:href="data:image/png;base64,\s*([A-Za-z0-9+/=\s]+)"', svg)]


def test_a_long_walk_draws_its_footfalls_as_one_image_layer_of_the_svg() -> None:
    """Hundreds of footfall markers: one raster layer in the SVG (the PDF renderer draws each
    vector marker on its own), holding every marker's colour; a short walk's stay vector."""
    short = terrain("reference", _walk(RASTER_MARKERS)).svg()
    assert short.count("<use") >= RASTER_MARKERS  # every marker an element
    assert not _embedded_images(short)[1:]  # at most the colour bar
    n = 5 * LABEL_FOOTFALLS
    walk = _walk(n)
    fig = terrain("reference", walk)
    svg = fig.svg()
    assert svg.count("<use") < 50  # axes ticks only
    assert len(fig.rows) == n  # the data: every footfall, in the CSV
    layers = [im for im in _embedded_images(svg) if im.shape[2] == 4 and im[..., 3].max() > 0]
    markers = max(layers, key=lambda im: float((im[..., 3] > 0).mean()))
    rgb = markers[..., :3][markers[..., 3] > 0.9]
    # the coolwarm ground colours: both blue-ish (low) and red-ish (high) footfalls are drawn
    assert ((rgb[:, 2] - rgb[:, 0]) > 0.3).any() and ((rgb[:, 0] - rgb[:, 2]) > 0.3).any()
    assert "<text" in svg  # labels and axes stay vector text
