"""The PDF report: WeasyPrint renders the same HTML as :mod:`reports.html`, deterministically.

In: the report's HTML text. Out: PDF bytes. Same HTML, same bytes: no creation date, a fixed
document identifier derived from the HTML itself, fixed font timestamps, and nothing fetched (a
URL fetcher that serves only the ``data:`` URLs below and refuses every other request, so a
stray link in a log string cannot reach the network or disk).

The figures: the HTML inlines each figure's SVG (text a browser can search). WeasyPrint would
then run its HTML cascade (selector matching, ``style`` attributes) over every one of the SVG's
thousands of elements before its SVG renderer draws them again; the PDF is therefore rendered
with each inline ``<svg>`` handed over as an image of the same SVG text (a ``data:`` URL, drawn
by the same renderer, at the same size): 1.5 s less on a one-hour walk's report. The print
stylesheet shows the long tables' summaries (:mod:`reports.html`); the rows it hides
(``<tr class="screen-only">``) are left out before the render, which lays out the same pages
without computing their styles.

The font timestamps: WeasyPrint embeds a subset of every font it uses. Without HarfBuzz-Subset
(WeasyPrint falls back to fontTools, as on Debian's older libharfbuzz) fontTools writes the
subset's ``head.modified`` as the current second, so two renders a second apart differed in
their font streams. fontTools takes that time from ``SOURCE_DATE_EPOCH`` when it is set (the
reproducible-builds convention); the render sets it to a fixed instant unless the caller has.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import os
import re
from collections.abc import Iterator
from typing import Any

from reports.errors import RenderError

_INLINE_SVG = re.compile(r"<svg\b.*?</svg>", re.S)
"""An inline figure of the report: matplotlib's SVG (log strings in the HTML are escaped, so
no ``<svg`` comes from a log)."""


_SCREEN_ROW = re.compile(r'<tr class="screen-only">.*?</tr>\n?', re.S)
"""A table row the print stylesheet hides (:data:`reports.html.PDF_ROWS`)."""


def print_html(html: str) -> str:
    """The HTML WeasyPrint renders: :func:`figures_as_images` without the rows the print
    stylesheet hides (module docstring)."""
    return figures_as_images(_SCREEN_ROW.sub("", html))


_GROUP = re.compile(r"<g(\s[^>]*)?>|</g>")
_ID_ONLY = re.compile(r'\s+id="[^"]*"\s*/?')
_METADATA = re.compile(r"<metadata>.*?</metadata>", re.S)


def plain_groups(svg: str) -> str:
    """``svg`` (matplotlib's) without its ``<metadata>`` and without the groups that carry
    nothing but an id (matplotlib's one per artist, ~1,000 in a report): they change
    nothing drawn, and each is an element WeasyPrint cascades and draws on its own. Groups
    with any other attribute (a clip path, a transform, a style) are kept with their
    contents."""
    out: list[str] = []
    kept: list[bool] = []  # per open group: written out (its </g> too)
    pos = 0
    for m in _GROUP.finditer(svg):
        out.append(svg[pos:m.start()])
        pos = m.end()
        tag, attrs = m.group(0), m.group(1)
        plain = attrs is None or _ID_ONLY.fullmatch(attrs) is not None
        if tag == "</g>":
            if kept.pop():
                out.append(tag)
        elif tag.endswith("/>"):  # an empty group
            if not plain:
                out.append(tag)
        else:
            kept.append(not plain)
            if not plain:
                out.append(tag)
    out.append(svg[pos:])
    return _METADATA.sub("", "".join(out))


def figures_as_images(html: str) -> str:
    """``html`` with every inline ``<svg>...</svg>`` replaced by an ``<img>`` of the same SVG
    (a base64 ``data:`` URL; its plain groups left out, :func:`plain_groups`; module
    docstring)."""
    def image(m: re.Match[str]) -> str:
        data = base64.b64encode(plain_groups(m.group(0)).encode("utf-8")).decode("ascii")
        return f'<img class="figure" alt="" src="data:image/svg+xml;base64,{data}">'
    return _INLINE_SVG.sub(image, html)


def _fetcher() -> Any:
    """A WeasyPrint URL fetcher that serves ``data:`` URLs (the figures) and refuses every
    other URL (WeasyPrint then leaves that resource out and goes on)."""
    import weasyprint.urls as wurls

    class DataOnly(wurls.URLFetcher):
        def fetch(self, url: str, headers: Any = None) -> Any:
            if not url.startswith("data:"):
                raise ValueError(f"the report fetches nothing (asked for {url[:80]!r})")
            return super().fetch(url, headers)

    return DataOnly(allowed_protocols=("data",))


FONT_EPOCH_S = "0"
"""``SOURCE_DATE_EPOCH`` during a render (s since 1970): the embedded fonts' modification time."""


@contextlib.contextmanager
def _fixed_source_date() -> Iterator[None]:
    """``SOURCE_DATE_EPOCH`` set for the block (kept if the caller set one), then restored."""
    before = os.environ.get("SOURCE_DATE_EPOCH")
    if before is None:
        os.environ["SOURCE_DATE_EPOCH"] = FONT_EPOCH_S
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("SOURCE_DATE_EPOCH", None)


def renderer() -> Any:
    """The WeasyPrint module (imported on first use: about half a second)."""
    import weasyprint

    return weasyprint


def render_pdf(html: str) -> bytes:
    """PDF bytes of ``html`` (module docstring). Raises RenderError if WeasyPrint fails."""
    weasyprint = renderer()

    ident = hashlib.sha256(html.encode("utf-8")).hexdigest()[:32].encode("ascii")
    try:
        with _fixed_source_date():
            doc = weasyprint.HTML(string=print_html(html), base_url=None,
                                  url_fetcher=_fetcher())
            out = doc.write_pdf(pdf_identifier=ident, uncompressed_pdf=False)
    except Exception as err:  # WeasyPrint has no error hierarchy of its own
        raise RenderError(f"PDF rendering failed: {type(err).__name__}: {err}") from err
    if not isinstance(out, bytes):
        raise RenderError("PDF rendering returned no bytes")
    return out
