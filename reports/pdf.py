"""The PDF report: WeasyPrint renders the same HTML as :mod:`reports.html`, deterministically.

In: the report's HTML text. Out: PDF bytes. Same HTML, same bytes: no creation date, a fixed
document identifier derived from the HTML itself, and nothing fetched (a URL fetcher that
refuses every request, so a stray link in a log string cannot reach the network or disk).
"""

from __future__ import annotations

import hashlib
from typing import Any

from reports.errors import RenderError


def _refuse(url: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
    raise ValueError(f"the report fetches nothing (asked for {url[:80]!r})")


def render_pdf(html: str) -> bytes:
    """PDF bytes of ``html`` (module docstring). Raises RenderError if WeasyPrint fails."""
    import weasyprint

    ident = hashlib.sha256(html.encode("utf-8")).hexdigest()[:32].encode("ascii")
    try:
        doc = weasyprint.HTML(string=html, base_url=None, url_fetcher=_refuse)
        out = doc.write_pdf(pdf_identifier=ident, uncompressed_pdf=False)
    except Exception as err:  # WeasyPrint has no error hierarchy of its own
        raise RenderError(f"PDF rendering failed: {type(err).__name__}: {err}") from err
    if not isinstance(out, bytes):
        raise RenderError("PDF rendering returned no bytes")
    return out
