"""The one Jinja2 environment of swaylab's pages: the report (``report.html``) and the batch
pages (``batch/index.html``, ``batch/log.html``), all in ``reports/templates`` (package data).

In: a template name and its values. Out: HTML text. Autoescaping is on for every value (log
strings -- topics, frame_ids, joint names, warnings, paths -- are shown as text); undefined
names are errors; the formatters of :mod:`reports.render.formats` are filters and the labels
and colours of :mod:`reports.render.style` are globals, so every page says a number and names
a source the same way.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import jinja2

from reports.render import formats, style


@cache
def environment() -> jinja2.Environment:
    """The environment (built once per process; Jinja environments are thread-safe)."""
    env = jinja2.Environment(loader=jinja2.PackageLoader("reports", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters.update(pct=formats.pct, num=formats.num, count=formats.count, mm=formats.mm,
                       seconds=formats.seconds, kgf_mm=formats.kgf_mm, deg=formats.deg)
    env.globals.update(labels=style.SHORT_LABELS, long_labels=style.LABELS,
                       colours=style.COLOURS)
    return env


def render(name: str, **values: Any) -> str:
    """The template ``name`` rendered with ``values`` (raises jinja2.TemplateError)."""
    return environment().get_template(name).render(**values)
