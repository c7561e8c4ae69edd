"""The README is true: its command-line examples print what it shows, its library block runs.

Every ``$ .venv/bin/fttools ...`` line of a console block is run (as ``python -m
fttools``) and its output compared with the lines the README shows after it: ``...``
inside a line stands for any text, a line of its own ``...`` for any lines, and the
README may stop before the output does. A command shown without output must succeed
(and, with ``--json``, print JSON). Every Python block (the spatial arms' and "The
library on your own arm") is executed as written.
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
COMMAND = "$ .venv/bin/fttools "


def _blocks(kind: str) -> list[list[str]]:
    blocks, current = [], None
    for line in README.read_text().splitlines():
        if current is None and line.strip() == f"```{kind}":
            current = []
        elif current is not None and line.strip() == "```":
            blocks.append(current)
            current = None
        elif current is not None:
            current.append(line)
    return blocks


def _examples():
    for block in _blocks("console"):
        for i, line in enumerate(block):
            if not line.startswith(COMMAND):
                continue
            shown = []
            for following in block[i + 1 :]:
                if following.startswith("$ "):
                    break
                shown.append(following)
            yield line[len(COMMAND) :].split("  #")[0].strip(), shown


EXAMPLES = list(_examples())


def _pattern(shown: list[str]) -> re.Pattern:
    parts = []
    for line in shown:
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append(".*".join(re.escape(p) for p in line.split("...")) + r"\n")
    return re.compile("".join(parts))


def test_the_readme_has_examples():
    assert len(EXAMPLES) >= 6 and len(_blocks("python")) >= 1


@pytest.mark.parametrize("arguments, shown", EXAMPLES, ids=[a for a, _ in EXAMPLES])
def test_readme_command(arguments, shown, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "fttools", *shlex.split(arguments)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    if shown:
        assert _pattern(shown).match(proc.stdout), proc.stdout
    elif "--json" in arguments.split():
        json.loads(proc.stdout)


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_library_block(tmp_path, index):
    code = _blocks("python")[index]
    proc = subprocess.run(
        [sys.executable, "-c", "\n".join(code)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
        env={**__import__("os").environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr
