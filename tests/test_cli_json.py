"""The command line's JSON documents and printed summaries: one layout, one numbering (issue 26).

Whatever a user sees, printed or in JSON, counts from 1 and gives angles in
``(-180, 180]`` degrees; a document that extends another keeps all of its keys; a
key means the same in every document.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import fttools
from fttools import paper
from fttools.cli import main
from fttools.theory.sinks import DEFAULT_ZERO_BAND

#: The tapered arm of Chapter 6 and a target whose sink range of joint 1 overlaps its
#: reachable range: the sweep simulates there, so its brute-force counts are not all 0.
TAPERED = ["--links", "1", "0.7", "0.4", "--xd", "0.735", "0.735"]
SMALL_GRID = ["--grid", "6", "--configs", "2", "--points", "5", "--quiet"]
#: The truth's run of the README, whose findings lock at the first point of a trajectory
#: with angles beyond a turn.
README_TRUTH = ["truth", "--xd", *map(str, paper.XD), "--grid", "8", "--configs", "4",
                "--points", "6", "--quiet"]  # fmt: skip
#: A task of two moves whose simulated locks hold one false claim.
TASK = ["sequence", "--links", "1", "0.7", "0.4", "--path", "0.9", "0.7", "-0.5", "1.1",
        "0.6", "-0.9", "--configs", "4", "--points", "9"]  # fmt: skip


@pytest.fixture(autouse=True)
def analysed_once(monkeypatch, request):
    """The targets of these sweeps analysed once per session (as in tests/test_cli.py)."""
    import fttools.analysis.sweep as sweep_module

    known = {
        (tuple(t.arm.links), tuple(np.asarray(t.xd, float))): t
        for t in (request.getfixturevalue("paper_target"),
                  request.getfixturevalue("unequal_target"))
    }  # fmt: skip
    real = sweep_module.analyse_target

    def memo(arm, xd, *, law=None, zero_band=DEFAULT_ZERO_BAND, executor=None):
        key = (tuple(arm.links), tuple(np.asarray(xd, float)))
        if law is None and zero_band == DEFAULT_ZERO_BAND and key in known:
            return known[key]
        return real(arm, xd, law=law, zero_band=zero_band, executor=executor)

    monkeypatch.setattr(sweep_module, "analyse_target", memo)


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 0, err
    return out


def document(capsys, *argv):
    return json.loads(run(capsys, *argv, "--json"))


def angles_in_range(rows, keys):
    values = np.array([v for row in rows for k in keys for v in row[k]])
    return values.size > 0 and bool(np.all((values > -180.0) & (values <= 180.0)))


# --------------------------------------------------------------------------- item 6
def test_truth_json_is_the_sweeps_layout_plus_its_own(capsys):
    sweep = document(capsys, "sweep", *TAPERED, *SMALL_GRID)
    truth = document(capsys, "truth", *TAPERED, *SMALL_GRID)
    assert set(sweep) <= set(truth), set(sweep) - set(truth)
    assert {"counts", "findings"} <= set(truth) - set(sweep)
    # The same runs behind both: the same configurations and the same checks.
    for key in ("configurations", "valid_configurations", "brute_force_checks", "time_checks"):
        assert truth[key] == sweep[key], key
    assert sum(sum(v) for v in sweep["brute_force_checks"].values()) > 0


def test_a_truth_file_saved_before_its_sweep_counts_still_loads(tmp_path):
    from fttools import PlanarArm
    from fttools.analysis.truth import TruthResult, truth_sweep
    from fttools.util import store

    arm = PlanarArm([1.0, 0.7, 0.4])
    truth = truth_sweep(arm, [0.735, 0.735], grid=6, configs=2, n_points=5)
    key, meta, arrays = store.read_arrays(truth.save(tmp_path / "new.npz"))
    for name in ("brute_force", "time_checks"):  # not in the files of before
        arrays.pop(name)
    store.save_arrays(tmp_path / "old.npz", key, arrays, meta)
    old = TruthResult.load(tmp_path / "old.npz")
    assert old.to_dict()["brute_force_checks"] == truth.to_dict()["brute_force_checks"]
    assert old.to_dict()["time_checks"] == truth.to_dict()["time_checks"]


# --------------------------------------------------------------------------- item 8: names
def test_simulate_names_the_law_as_every_other_document_does(capsys):
    doc = document(capsys, "simulate", "--q0", "0", "90", "45", "--xd", "1.5", "1.5",
                   "--joint", "3", "--gain", "2")  # fmt: skip
    assert "control" not in doc and doc["law"]["gain"] == 2.0
    stationary = document(capsys, "stationary", "--xd", "1.5", "1.5", "--joint", "2",
                          "--angle", "45")  # fmt: skip
    assert set(doc["law"]) == set(stationary["law"])


def test_a_motion_saved_as_a_dict_with_the_old_name_still_loads():
    from fttools import PlanarArm, simulate_motion
    from fttools.theory.outcomes import MotionResult

    motion = simulate_motion(PlanarArm(), [0.3, 0.6, -0.4], paper.XD, failed=2)
    old = motion.to_dict()
    old["control"] = old.pop("law")
    again = MotionResult.from_dict(old)
    assert again.law.to_dict() == motion.law.to_dict()
    assert np.array_equal(again.q_final, motion.q_final)


def test_the_analysis_behind_a_sweep_has_a_name_that_says_whose(capsys):
    xd = document(capsys, "sweep", *TAPERED, *SMALL_GRID)
    xi = document(capsys, "sweep", "--xi", "1.0", "0.5", *SMALL_GRID)
    assert "target" not in xd and "target" not in xi
    # The analysis of the desired position, and the summary of the candidates' analyses.
    assert xd["xd_analysis"]["xd"] == xd["xd"] == [0.735, 0.735]
    assert "xd_analysis" not in xi and xi["candidates_analysis"]["rotational_symmetry"]


def test_a_sequence_says_its_version_and_key(capsys):
    doc = document(capsys, *TASK)
    assert doc["fttools_version"] == fttools.__version__
    assert re.fullmatch("[0-9a-f]{64}", doc["key"])
    assert document(capsys, *TASK)["key"] == doc["key"]  # the key of the parameters


# --------------------------------------------------------------------------- item 8: from 1
def test_findings_count_points_from_one(capsys):
    truth = document(capsys, *README_TRUTH)["findings"]
    # The README's findings all lock at the first point of their trajectories.
    assert len(truth) == 16 and {f["point"] for f in truth} == {1}
    task = document(capsys, *TASK, "--truth")["findings"]
    assert [(f["move"], f["joint"], f["point"], f["failed_move"]) for f in task] == [(1, 3, 1, 2)]


def test_sinks_count_manifolds_from_one_as_box_prints_them(capsys):
    doc = document(capsys, "sinks", "--xd", "1.5", "1.5", "--joint", "1")
    assert sorted({s["manifold"] for s in doc["segments"]}) == [1, 2, 3, 4]
    out = run(capsys, "box", "--xd", "-0.65", "0.35")
    assert "manifold 1:" in out and "manifold 0" not in out


def test_a_sequence_saved_before_it_counted_points_from_one_still_loads(capsys, tmp_path):
    from fttools.analysis.sequence_result import SequenceResult

    run(capsys, *TASK, "--truth", "--json", str(tmp_path / "task.json"))
    new = json.loads((tmp_path / "task.json").read_text())
    old = {k: v for k, v in new.items() if k not in ("fttools_version", "key")}
    # As a file of before wrote them: points from 0, angles unwrapped.
    old["findings"] = [
        {**f, "point": f["point"] - 1, "q_deg": [a + 360.0 for a in f["q_deg"]],
         "start_deg": [a - 720.0 for a in f["start_deg"]]}
        for f in new["findings"]
    ]  # fmt: skip
    again = SequenceResult.from_dict(old).findings
    assert [f["point"] for f in again] == [f["point"] for f in new["findings"]]
    for f, g in zip(again, new["findings"], strict=True):
        np.testing.assert_allclose(f["q_deg"], g["q_deg"], atol=1e-9)
        np.testing.assert_allclose(f["start_deg"], g["start_deg"], atol=1e-9)
    assert SequenceResult.from_dict(new).findings == new["findings"]


# --------------------------------------------------------------------------- item 9
def test_angles_in_findings_are_wrapped(capsys):
    truth = document(capsys, *README_TRUTH)["findings"]
    assert angles_in_range(truth, ("q_deg", "q_final_deg"))
    task = document(capsys, *TASK, "--truth")["findings"]
    assert angles_in_range(task, ("q_deg", "start_deg", "q_final_deg"))


def test_truth_findings_wrap_what_the_records_keep_continuous():
    from fttools import PlanarArm
    from fttools.analysis.truth import truth_sweep
    from fttools.util.circle import to_degrees

    truth = truth_sweep(PlanarArm(), paper.XD, grid=8, configs=4, n_points=6)
    assert np.abs(np.degrees(truth.records["q_final"])).max() > 180.0  # beyond a turn inside
    rows = truth.findings()
    np.testing.assert_allclose([f["q_final_deg"] for f in rows],
                               to_degrees(truth.records["q_final"]))  # fmt: skip
    assert [f["point"] for f in rows] == (truth.records["point"] + 1).tolist()


# --------------------------------------------------------------------------- item 18
def test_a_sequence_says_what_an_undefined_measure_means(capsys):
    out = run(capsys, *TASK)
    table = out.split("per move and joint")[0]
    assert "nan" in table  # F100 for an arbitrary joint: no configuration reachable all along
    assert "nan: undefined" in out
    assert "no configuration of x_0 qualifies" in out.split("nan: undefined")[1].splitlines()[0]


def test_a_task_of_one_move_says_move(capsys):
    out = run(capsys, "sequence", "--path", "1.5", "1.5", "-1.8", "0.3", "--configs", "2",
              "--points", "5")  # fmt: skip
    assert ": 1 move from every configuration" in out and "1 moves" not in out
    assert "nan: undefined" not in out  # no measure undefined: no note


def test_the_sweep_says_over_how_many_samples_each_mean_is(capsys):
    from fttools import PlanarArm
    from fttools.analysis.settings import SweepSettings
    from fttools.analysis.sweep import sweep

    out = run(capsys, "sweep", *TAPERED, *SMALL_GRID)
    library = sweep(PlanarArm([1.0, 0.7, 0.4]), [0.735, 0.735], grid=6,
                    settings=SweepSettings(configs=2, n_points=5))  # fmt: skip
    header = re.search(r"each mean is over this many samples \(of (\d+) initial positions", out)
    assert header and int(header.group(1)) == len(library)
    rows = out[header.end() :].splitlines()[1:]
    for case in library.cases:
        label = "any" if case == "any" else f"joint {case}"
        row = next(r for r in rows if r.strip().startswith(label + " "))
        counts = [int(np.isfinite(library.measure(m, case)).sum()) for m in library.MEASURE_NAMES]
        assert [int(v) for v in row.split()[-len(counts) :]] == counts
