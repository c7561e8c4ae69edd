"""How the chapters read as a book (issue 18), checked on the notebook sources.

The book shows the analysis calls — the tutorial — and folds the code that only
draws a figure, builds a table or checks a result behind the theme's toggles
(the cell tag ``hide-input``; ``remove-input`` for cells that teach nothing).
The rules, kept simple:

1. A code cell that draws a figure (``plt.show()``, a ``mystnb.figure``) or
   displays a table or other output (``display(...)``) is folded.
2. A folded figure cell of a chapter does not hide an analysis: it calls no
   fttools function other than the plotting and angle helpers (a call through
   ``ft.`` or a name imported from fttools). The report (Chapter 10) is exempt:
   it recomputes the chapters' checks, and its reader wants the verdicts.
3. The report's first output is the verdict table, and every code cell up to it
   is folded.
4. Every chapter ends with a short summary, "**In short.**", and a pointer to
   what to read next.
5. No text or caption says that a book figure "reproduces Fig. N" without
   saying that Fig. N is the paper's, and every caption that names a figure
   of the paper says "the paper's Fig.".
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
REPORT = "10_report.ipynb"
FOLDED = {"hide-input", "remove-input"}
# fttools helpers that only draw, format or convert angles: allowed in a folded figure cell
# (the util layer holds no analysis: angles, tables, checks).
PRESENTATION_MODULES = {
    "fttools.plotting",
    "fttools.util",
    "fttools.util.report",
    "fttools.util.circle",
}
PRESENTATION_ATTRIBUTES = {"plotting", "util", "Outcome"}


def _cells(path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _source(cell):
    return "".join(cell["source"])


def _code_cells(path):
    return [c for c in _cells(path) if c["cell_type"] == "code"]


def _folded(cell):
    return bool(FOLDED & set(cell.get("metadata", {}).get("tags", [])))


def _calls(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            yield node.func


def _is_figure(cell, tree):
    if cell.get("metadata", {}).get("mystnb", {}).get("figure"):
        return True
    return any(
        isinstance(f, ast.Attribute) and f.attr == "show" and getattr(f.value, "id", "") == "plt"
        for f in _calls(tree)
    )


def _shows_output(cell, tree):
    displays = any(isinstance(f, ast.Name) and f.id == "display" for f in _calls(tree))
    return displays or _is_figure(cell, tree)


def _fttools_names(path):
    """Names a notebook imports from fttools modules that compute (not presentation)."""
    names = set()
    for cell in _code_cells(path):
        for node in ast.walk(ast.parse(_source(cell))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("fttools"):
                if node.module not in PRESENTATION_MODULES:
                    names.update(a.asname or a.name for a in node.names)
    names.discard("paper")  # the paper's stated values, not a computation
    return names


def _analysis_calls(tree, names):
    found = []
    for f in _calls(tree):
        if isinstance(f, ast.Name) and f.id in names:
            found.append(f.id)
        elif isinstance(f, ast.Attribute):
            root, chain = f, []
            while isinstance(root, ast.Attribute):
                chain.append(root.attr)
                root = root.value
            if isinstance(root, ast.Name) and root.id == "ft":
                if chain[-1] not in PRESENTATION_ATTRIBUTES:
                    found.append("ft." + ".".join(reversed(chain)))
    return found


def test_there_are_chapters():
    assert len(NOTEBOOKS) >= 9 and any(p.name == REPORT for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_figure_and_table_cells_are_folded(path):
    open_cells = []
    for k, cell in enumerate(_code_cells(path)):
        tree = ast.parse(_source(cell))
        if _shows_output(cell, tree) and not _folded(cell):
            open_cells.append(f"code cell {k} ({cell['id']}): {_source(cell)[:60]!r}")
    assert not open_cells, "figure or table cells shown open:\n" + "\n".join(open_cells)


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.name != REPORT], ids=lambda p: p.stem)
def test_folded_figure_cells_hide_no_analysis(path):
    names = _fttools_names(path)
    hidden = []
    for k, cell in enumerate(_code_cells(path)):
        tree = ast.parse(_source(cell))
        if _folded(cell) and _is_figure(cell, tree):
            calls = _analysis_calls(tree, names)
            if calls:
                hidden.append(f"code cell {k} ({cell['id']}): {sorted(set(calls))}")
    assert not hidden, "analysis calls folded away in figure cells:\n" + "\n".join(hidden)


def test_the_report_opens_with_the_verdict_table():
    cells = _code_cells(ROOT / "notebooks" / REPORT)
    showing = [k for k, c in enumerate(cells) if _shows_output(c, ast.parse(_source(c)))]
    assert showing, "the report shows nothing"
    first = cells[showing[0]]
    assert "verdict" in _source(first), "the report's first output is not the verdict table"
    assert all(_folded(c) for c in cells[: showing[0] + 1])


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_chapter_ends_with_a_summary_and_a_pointer(path):
    last = _cells(path)[-1]
    text = _source(last)
    assert last["cell_type"] == "markdown" and text.startswith("**In short.**"), path.name
    assert "**Next:**" in text and "{doc}`" in text.split("**Next:**", 1)[1], path.name


NUMBERED_FIG = re.compile(r"\{numref\}`[^`]+`\s+reproduces\s+(?!the paper's)")
FIG_IN_CAPTION = re.compile(r"(?<!paper's )\bFigs?\. \d")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_paper_figures_are_named_as_the_papers(path):
    bad = []
    for cell in _cells(path):
        if cell["cell_type"] == "markdown":
            bad += [m.group(0) for m in NUMBERED_FIG.finditer(_source(cell))]
        caption = cell.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption", "")
        bad += [f"caption: {caption[:80]}" for _ in FIG_IN_CAPTION.finditer(caption)]
    assert not bad, bad


def test_paper_figures_are_reproduced_with_a_caption_that_says_so():
    captions = [
        c["metadata"]["mystnb"]["figure"]["caption"]
        for p in NOTEBOOKS
        for c in _cells(p)
        if c.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption")
    ]
    for fig in ("Fig. 1(a)", "Fig. 1(b)", "Fig. 2", "Fig. 3(a)", "Fig. 3(b)", "Fig. 4"):
        assert any(c.startswith(f"Reproduction of the paper's {fig}") for c in captions), fig
