"""The command line for the pose task beyond §III (issue 28): sweep, truth and sinks.

The same JSON keys as for the 3R arm plus the task; every orientation a user reads is in
degrees, as ``--xd X Y PHI_DEG`` takes it (the target, the initial poses, the grid's
orientation, a finding's start); what a subcommand cannot do for this arm is refused
in one line before anything is computed.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fttools import PlanarArm
from fttools.cli import main
from fttools.errors import UnsupportedArmError
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric
from fttools.theory.stationary_manifolds import stationary_manifolds

POSE_ARGS = ["--task", "pose", "--links", "1", "0.8", "0.6", "0.4", "--xd", "1.2", "0.9", "28.6"]
COARSE = ["--grid", "6", "--configs", "2", "--points", "4", "--quiet"]
PATH = ["1.2", "0.9", "28.6", "0.3", "-1.1", "114.6"]


def run(capsys, *argv):
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_the_pose_sweeps_json_shows_degrees_and_its_text_the_orientation(capsys, tmp_path):
    path = tmp_path / "sweep.json"
    status, out, _ = run(capsys, "sweep", *POSE_ARGS, *COARSE, "--orientation", "10",
                         "--json", str(path))  # fmt: skip
    assert status == 0
    assert "initial poses at phi = 10" in out and "initial poses (grid 6 x 6)" in out
    doc = json.loads(path.read_text())
    assert doc["task"] == "pose" and doc["xd"] == [1.2, 0.9, 28.6]
    assert doc["grid"]["orientation_deg"] == pytest.approx(10.0)
    assert "orientation" not in doc["grid"]
    assert doc["samples"] == len(doc["x"]) > 0
    assert all(len(x) == 3 and x[2] == pytest.approx(10.0) for x in doc["x"])
    for name in ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens"):
        assert set(doc["measures"][name]) == {"any", "1", "2", "3", "4"}


def test_the_pose_sweep_from_an_initial_pose_shows_degrees(capsys, tmp_path):
    path = tmp_path / "initial.json"
    # Grid 4 at the orientation 10°: four candidates, each with its numeric analysis.
    xi = ["--xi", "1.2", "0.9", "28.6"]
    status, out, _ = run(capsys, "sweep", *POSE_ARGS[:7], *xi, *COARSE, "--grid", "4",
                         "--orientation", "10", "--json", str(path))  # fmt: skip
    assert status == 0
    head = "x_i = [   1.200,    0.900,   28.600] (phi_i in degrees; candidates at phi = 10)"
    assert out.startswith(head)
    doc = json.loads(path.read_text())
    assert doc["task"] == "pose" and doc["xi"] == [1.2, 0.9, 28.6] and "xd" not in doc
    assert doc["candidates_analysis"]["rotational_symmetry"] is False
    assert doc["samples"] == len(doc["x"]) > 0
    assert all(x[2] == pytest.approx(10.0) for x in doc["x"])


def test_the_pose_truth_runs_with_its_findings_in_degrees(capsys, tmp_path):
    path = tmp_path / "truth.json"
    status, out, _ = run(capsys, "truth", *POSE_ARGS, *COARSE, "--json", str(path))
    # The default grid orientation is x_d's φ, shown by the text.
    assert status == 0 and "initial poses at phi = 28.6" in out
    doc = json.loads(path.read_text())
    assert doc["task"] == "pose" and "findings" in doc and "false_claims" in json.dumps(doc)
    for finding in doc["findings"]:
        assert finding["x"][2] == pytest.approx(28.6)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sweep", "--xd", "1.5", "1.5", "--orientation", "10"], "--orientation applies to "
         "--task pose only"),
        (["sweep", *POSE_ARGS[:7], "--xi", "1", "1"], "--xi needs 3 values (X Y PHI_DEG) "
         "for the pose task, got 2"),
        (["sweep", *POSE_ARGS[:7], "--q0", "10", "20", "30"], "--q0 needs 4 angles, one per "
         "joint, got 3"),
        # The orientations in degrees, as typed: f(q0)'s phi is 10 degrees.
        (["sweep", *POSE_ARGS[:7], "--xi", "1.2", "0.9", "28.6", "--q0", "1", "2", "3", "4"],
         "--q0 places the end effector at [2.789388, 0.191498, 10.0], not at --xi [1.2, 0.9, "
         "28.6]"),
        (["sweep", *POSE_ARGS, "--orientation", "inf"], "--orientation must be a finite angle, "
         "got inf"),
        (["sweep", *POSE_ARGS[:10], "--grid", "8"], "--xd needs 3 values (X Y PHI_DEG)"),
        (["sinks", *POSE_ARGS, "--joint", "1", "--plot", "/tmp/fttools-never.png"],
         "--plot: Fig. 3 needs the stationary manifolds"),
        (["sequence", *POSE_ARGS[:7], "--path", "1.2", "0.9", "28.6", "0.3", "-1.1"],
         "--path needs triples X Y PHI_DEG (--task pose), got 5 numbers"),
        (["sequence", *POSE_ARGS[:7], "--path", *PATH, "--q0", "1", "2", "3"],
         "--q0 needs 4 angles, one per joint, got 3"),
    ],
)  # fmt: skip
def test_what_the_pose_arm_cannot_do_is_refused_in_one_line(capsys, argv, message):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_the_pose_sinks_give_the_numeric_scans_range_and_no_silent_segments(capsys):
    status, out, _ = run(capsys, "sinks", *POSE_ARGS, "--joint", "2", "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["task"] == "pose" and doc["joint"] == 2 and doc["method"] == "numeric"
    assert doc["segments"] == [] and doc["segments_traced"] is False
    arm = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
    expected = scan_sink_range_numeric(arm, [1.2, 0.9, math.radians(28.6)], 2)
    np.testing.assert_allclose(doc["sink_range_deg"], expected.to_degrees(), atol=1e-9)
    assert doc["sink_range_deg"]  # this joint has sinks


def test_the_stationary_manifolds_of_a_pose_arm_are_refused_by_name():
    arm = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
    with pytest.raises(UnsupportedArmError, match="scan_sink_range_numeric"):
        stationary_manifolds(arm, [1.2, 0.9, 0.5], 1)


def test_a_pose_sequences_json_shows_its_poses_in_degrees(capsys, tmp_path):
    figure = tmp_path / "task.png"
    argv = ["sequence", *POSE_ARGS[:7], "--path", *PATH, "--configs", "2", "--points", "6"]
    status, out, _ = run(capsys, *argv, "--json", "--plot", str(figure))
    assert status == 0 and figure.stat().st_size > 0
    doc = json.loads(out)
    assert doc["path"] == [[1.2, 0.9, 28.6], [0.3, -1.1, 114.6]]
    assert doc["moves"][0]["from"] == [1.2, 0.9, 28.6] and doc["moves"][0]["to"][2] == 114.6
    assert set(doc["measures"]["Favg"]) == {"any", "1", "2", "3", "4"}


def test_a_pose_arm_is_simulated_with_a_lock_in_degrees(capsys):
    argv = ["simulate", *POSE_ARGS, "--q0", "10", "70", "40", "-30", "--joint", "2", "--json"]
    status, out, _ = run(capsys, *argv)
    assert status == 0
    doc = json.loads(out)
    assert doc["outcome"] == "correct" and doc["xd"] == [1.2, 0.9, 28.6]
    assert doc["x0"][2] == pytest.approx(90.0) and doc["x_final"][2] == pytest.approx(28.6)
    assert "failed_workspace" not in doc  # an annulus of the position task only
