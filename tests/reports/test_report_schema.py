"""results.json is checked against its schema key by key: a hand-edited file is refused with
one line naming the file and the key path, in seconds, through the real ``swaylab report``; and
every document the schema accepts renders (no key the renderers read is missing from it)."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from pipeline.fileio.outputs import OutputDir
from reports import compare
from reports.errors import ResultsFileError
from reports.figures import build_figures, close_all
from reports.html import context, environment
from reports.schema import results_json_text, validate
from reports.write import tables
from tests.reports._docs import make_doc

ROOT = Path(__file__).resolve().parents[2]
EDITS: dict[str, tuple[Callable[[dict[str, Any]], None], str]] = {
    "table-is-text": (lambda d: d["reference"].__setitem__("steps", "oops"),
                      "reference.steps must be a list, got the text 'oops'"),
    "series-key-missing": (lambda d: d["sway"]["series"].pop("measured_max_ratio"),
                           "sway.series.measured_max_ratio is missing"),
    "k_zz-empty": (lambda d: d["springs"].__setitem__("k_zz", []),
                   "springs.k_zz must be a list of at least 1, got a list of 0"),
    "logs-wrong-type": (lambda d: d["run"].__setitem__("logs", "walk.mcap"),
                        "run.logs must be a list, got the text 'walk.mcap'"),
    "k_xx-shorter": (lambda d: d["springs"].__setitem__("k_xx", d["springs"]["k_xx"][:5]),
                     "springs.k_xx has 5 values, springs.k_zz has 6"),
    "leg-is-text": (lambda d: d["reference"]["steps"][3].__setitem__("leg", "six"),
                    "reference.steps[3].leg must be an integer >= 1, got the text 'six'"),
}


@pytest.mark.parametrize("name", sorted(EDITS))
def test_hand_edited_results_are_one_line_naming_file_and_key(name: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputDir(out, command="run") as od:  # a run directory as swaylab run leaves it
        for placeholder in ("report.html", "report.pdf"):
            od.file(placeholder).write_text(f"earlier {placeholder}")
        doc = make_doc()
        EDITS[name][0](doc)
        od.file("results.json").write_text(json.dumps(doc))
    done = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "report", str(out)],
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1 and len(lines) == 1, lines
    assert lines[0].startswith(f"swaylab: error: {out / 'results.json'}: {EDITS[name][1]}"), \
        lines
    assert (out / "report.html").read_text() == "earlier report.html"  # nothing re-rendered


def test_report_refuses_a_directory_swaylab_run_did_not_write(tmp_path: Path) -> None:
    (tmp_path / "results.json").write_text(results_json_text(make_doc()))
    (tmp_path / "report.html").write_text("my own page")
    done = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "report", str(tmp_path)],
                          capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1 and len(lines) == 1 and "not an output directory of swaylab " \
        "run" in lines[0], lines
    assert (tmp_path / "report.html").read_text() == "my own page"


def _leaves(node: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Key paths into ``node``, the first item of each list only (they share a schema)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*path, k)
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node:
        yield (*path, 0)
        yield from _leaves(node[0], (*path, 0))


def _mutate(doc: dict[str, Any], path: tuple[Any, ...], what: str) -> bool:
    """Apply one mutation in place (False when it does not apply)."""
    parent: Any = doc
    for key in path[:-1]:
        try:
            parent = parent[key]
        except (KeyError, IndexError, TypeError):
            return False  # an earlier mutation removed the way there
    if not isinstance(parent, dict | list) or (isinstance(parent, list) and not parent):
        return False
    if what == "deleted":
        if isinstance(parent, list) or path[-1] not in parent:
            return False
        del parent[path[-1]]
    else:
        parent[path[-1]] = {"null": None, "text": "x", "empty": []}[what]
    return True


MUTATIONS = ("deleted", "null", "text", "empty")


def _mutants(doc: dict[str, Any]) -> Iterator[tuple[tuple[Any, ...], str, dict[str, Any]]]:
    for path in _leaves(doc):
        for what in MUTATIONS:
            d = copy.deepcopy(doc)
            if _mutate(d, path, what):
                yield path, what, d


def test_every_document_the_schema_accepts_renders() -> None:
    """Each key deleted, set to null, to a text or to an empty list: the schema refuses it
    (ResultsFileError), or the HTML template, the comparison tables and the CSV tables handle
    it. A renderer that reads a key the schema does not describe fails here."""
    template = environment().get_template("report.html")  # compiled once (render_html's own)
    accepted: dict[str, list[tuple[Any, ...]]] = {what: [] for what in MUTATIONS}
    for path, what, doc in _mutants(make_doc()):
        try:
            validate(doc)
        except ResultsFileError:
            continue
        accepted[what].append(path)
        try:
            template.render(**context(doc, []))
            tables(doc)
            compare.step_rows(doc)
        except Exception as err:  # any other failure is a gap in the schema
            raise AssertionError(f"{'.'.join(map(str, path))} {what}: accepted by the schema, "
                                 f"then {err!r}") from err
    assert sum(map(len, accepted.values())) > 20  # the nullable and optional keys exercised
    # the figures, once per kind of mutation with every accepted one of that kind applied
    for what, paths in accepted.items():
        doc = make_doc()
        for path in sorted(paths, key=len, reverse=True):
            _mutate(doc, path, what)
        validate(doc)
        close_all(build_figures(doc))
