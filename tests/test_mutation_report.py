"""tools/mutation_report.py on a made-up mutmut tree: rates, classified survivors, exit codes."""

from __future__ import annotations

import json

from conftest import load_tool

report = load_tool("mutation_report")


def _tree(tmp_path, codes):
    meta = tmp_path / "mutants" / "src" / "fttools" / "theory" / "demo.py.meta"
    meta.parent.mkdir(parents=True)
    meta.write_text(json.dumps({"exit_code_by_key": codes}))
    return tmp_path / "mutants"


def test_rates_leave_out_mutants_not_run_and_count_the_classified(tmp_path, capsys):
    name = "fttools.theory.demo.x_f__mutmut_{}".format
    # 7 killed, 1 timeout, 2 survivors (one classified), 2 not run yet.
    codes = {name(i): 1 for i in range(7)} | {name(7): 36, name(8): 0, name(9): 0}
    codes |= {name(10): None, name(11): None}
    root = _tree(tmp_path, codes)
    known = tmp_path / "survivors.toml"
    known.write_text(f'[survivors]\n"{name(8)}" = "equivalent: by hand"\n')
    args = ["--root", str(root), "--classified", str(known), "--survivors"]
    assert report.main(args) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("fttools.theory.demo"))
    # kill % over the 10 run: 80.0; 1 classified; without it 8 of 9.
    assert row.split()[-3:] == ["80.0", "1", "88.9"]
    assert f"{name(8)}  (survived; equivalent: by hand)" in out
    assert f"{name(9)}  (survived; unclassified)" in out
    # Below 90 % with an unclassified survivor: --fail-unclassified fails, naming the module.
    assert report.main([*args, "--fail-unclassified"]) == 1
    assert "unclassified survivors: fttools.theory.demo" in capsys.readouterr().out
    known.write_text(known.read_text() + f'"{name(9)}" = "boundary: by hand"\n')
    assert report.main([*args, "--fail-unclassified"]) == 0


def test_no_results_says_what_to_run(tmp_path, capsys):
    assert report.main(["--root", str(tmp_path / "mutants")]) == 1
    assert "run 'make mutation' first" in capsys.readouterr().out
