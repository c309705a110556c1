"""Nothing the README, the documents in docs/ or a --help text names is missing: every
repository path they mention exists, every link between the documents lands on a heading,
and no text points to a document the project does not ship."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from pipeline.cli.main import COMMANDS, build_parser

ROOT = Path(__file__).resolve().parents[1]
TOP = ("pipeline", "calibration", "reports", "docs", "sample_logs", "tests", "benchmarks",
       ".ci")
PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(re.escape(t) for t in TOP)
                  + r")/[\w./<>*{},-]*[\w/])")
LINK = re.compile(r"\]\(([^)\s]+)\)")
PLACEHOLDER = re.compile(r"[<>*{}]|NAME|DIR|_<")


def _documents() -> list[Path]:
    return [ROOT / "README.md", ROOT / "sample_logs" / "README.md",
            *sorted((ROOT / "docs").glob("*.md"))]


def _help_texts() -> dict[str, str]:
    texts = {"swaylab": build_parser().format_help()}
    for name in COMMANDS:
        parser = build_parser(name)
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        texts[f"swaylab {name}"] = sub.choices[name].format_help()
    return texts


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    return {_anchor(m.group(1)) for m in re.finditer(r"^#+ (.+)$", md.read_text(), re.M)}


def _named_paths(text: str) -> set[str]:
    return {m.group(1).rstrip("/.") for m in PATH.finditer(text)
            if not PLACEHOLDER.search(m.group(1))}


def test_docs_folder_documents_every_format() -> None:
    formats = (ROOT / "docs" / "formats.md").read_text()
    for heading in ("Topic mapping file", "Springs file", "Rig file", "Robot file",
                    "Truth sidecar"):
        assert f"## {heading}" in formats, heading
    assert "[joint_names]" in formats
    assert "## `results.json`" in (ROOT / "docs" / "results.md").read_text()
    conventions = (ROOT / "docs" / "conventions.md").read_text()
    for topic in ("## Units", "## Frames", "## Legs and joints", "sign convention"):
        assert topic in conventions, topic


@pytest.mark.parametrize("doc", _documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_and_link_of_a_document_exists(doc: Path) -> None:
    text = doc.read_text()
    assert "DESIGN.md" not in text
    missing = sorted(p for p in _named_paths(text) if not (ROOT / p).exists())
    assert not missing, f"{doc.name} names paths the repository does not hold: {missing}"
    for target in LINK.findall(text):
        if target.startswith(("http://", "https://")):
            continue
        file, _, anchor = target.partition("#")
        dest = (doc.parent / file).resolve() if file else doc
        assert dest.exists(), f"{doc.name}: link to {target} leads nowhere"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{doc.name}: no heading for #{anchor} in {file}"


def test_every_path_a_help_text_names_exists() -> None:
    for command, text in _help_texts().items():
        assert "DESIGN.md" not in text, command
        missing = sorted(p for p in _named_paths(text) if not (ROOT / p).exists())
        assert not missing, f"{command} --help names missing paths: {missing}"
    assert "docs/formats.md" in _help_texts()["swaylab ingest"]
