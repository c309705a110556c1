"""The PDF report: WeasyPrint renders the same HTML as :mod:`reports.html`, deterministically.

In: the report's HTML text. Out: PDF bytes. Same HTML, same bytes: no creation date, a fixed
document identifier derived from the HTML itself, fixed font timestamps, and nothing fetched (a
URL fetcher that refuses every request, so a stray link in a log string cannot reach the network
or disk).

The font timestamps: WeasyPrint embeds a subset of every font it uses. Without HarfBuzz-Subset
(WeasyPrint falls back to fontTools, as on Debian's older libharfbuzz) fontTools writes the
subset's ``head.modified`` as the current second, so two renders a second apart differed in
their font streams. fontTools takes that time from ``SOURCE_DATE_EPOCH`` when it is set (the
reproducible-builds convention); the render sets it to a fixed instant unless the caller has.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from typing import Any

from reports.errors import RenderError


def _refuse(url: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
    raise ValueError(f"the report fetches nothing (asked for {url[:80]!r})")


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


def render_pdf(html: str) -> bytes:
    """PDF bytes of ``html`` (module docstring). Raises RenderError if WeasyPrint fails."""
    import weasyprint

    ident = hashlib.sha256(html.encode("utf-8")).hexdigest()[:32].encode("ascii")
    try:
        with _fixed_source_date():
            doc = weasyprint.HTML(string=html, base_url=None, url_fetcher=_refuse)
            out = doc.write_pdf(pdf_identifier=ident, uncompressed_pdf=False)
    except Exception as err:  # WeasyPrint has no error hierarchy of its own
        raise RenderError(f"PDF rendering failed: {type(err).__name__}: {err}") from err
    if not isinstance(out, bytes):
        raise RenderError("PDF rendering returned no bytes")
    return out
