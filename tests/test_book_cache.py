"""The book's shared result cache: where it is found, and that every chapter uses it."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from fttools.util.store import default_cache_dir

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.fixture
def no_env(monkeypatch):
    monkeypatch.delenv("FTTOOLS_CACHE", raising=False)


def test_the_environment_variable_wins(monkeypatch, tmp_path):
    monkeypatch.setenv("FTTOOLS_CACHE", str(tmp_path / "results"))
    assert default_cache_dir(ROOT / "notebooks") == tmp_path / "results"


def test_a_relative_variable_is_taken_from_the_working_directory(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FTTOOLS_CACHE", "results")
    assert default_cache_dir() == tmp_path / "results"


def test_an_empty_variable_means_no_cache(monkeypatch):
    monkeypatch.setenv("FTTOOLS_CACHE", "")
    assert default_cache_dir(ROOT) is None


def test_the_project_root_is_found_from_any_folder_below_it(no_env, tmp_path):
    (tmp_path / "pyproject.toml").write_text("")
    deep = tmp_path / "notebooks" / "sub"
    deep.mkdir(parents=True)
    expected = tmp_path.resolve() / "build" / "fttools-cache"
    assert default_cache_dir(deep) == expected
    assert default_cache_dir(tmp_path) == expected


def test_the_working_directory_is_the_default_start(no_env, monkeypatch):
    monkeypatch.chdir(ROOT / "notebooks")
    assert default_cache_dir() == ROOT / "build" / "fttools-cache"


def test_nbval_and_the_book_build_share_one_directory(no_env):
    # nbval runs a chapter in notebooks/, jupyter-book in book/notebooks (a symlink to it).
    found = {default_cache_dir(ROOT / "notebooks"), default_cache_dir(ROOT / "book" / "notebooks")}
    assert found == {ROOT / "build" / "fttools-cache"}


def test_outside_a_project_there_is_no_cache(no_env, tmp_path):
    if any((d / "pyproject.toml").is_file() for d in (tmp_path, *tmp_path.parents)):
        pytest.skip("the temporary directory lies inside a project")
    assert default_cache_dir(tmp_path) is None


def test_make_clean_removes_the_cache():
    clean = ROOT.joinpath("Makefile").read_text().split("\nclean:", 1)[1].split("\n\n", 1)[0]
    assert "build/fttools-cache" in clean


def _calls(path: Path, names: tuple[str, ...]) -> list[ast.Call]:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    source = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    return [
        node
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Call)
        and getattr(node.func, "id", getattr(node.func, "attr", None)) in names
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_sweep_of_the_book_uses_the_cache(path):
    for call in _calls(path, ("sweep", "truth_sweep")):
        keywords = {k.arg for k in call.keywords}
        assert "cache" in keywords, f"{path.name}, line {call.lineno}: a sweep without cache="


def test_the_chapters_that_sweep_are_checked():
    sweeping = [p.name for p in NOTEBOOKS if _calls(p, ("sweep", "truth_sweep"))]
    assert {"05_workspace.ipynb", "06_other_arm.ipynb", "10_report.ipynb"} <= set(sweeping)
