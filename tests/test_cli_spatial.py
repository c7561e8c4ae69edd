"""The command line for spatial arms (issue 29, item 5): ``--robot``, ``--urdf``, ``--dh``.

Poses are ``--xd X Y Z RX RY RZ`` (metres, the rotation vector in degrees) and are shown
as typed; the §III–§IV subcommands answer; what is not built for a spatial arm (the §V
analyses) is refused in one line, naming it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from fttools.cli import main
from fttools.model.robots import ROBOTS, example_robot_data_dir, from_dh_file, robot

#: A Panda pose: the tool at (0.4, 0.2, 0.5) m pointing down (a half turn about x).
PANDA = ["--robot", "panda", "--xd", "0.4", "0.2", "0.5", "180", "0", "0"]
#: The Panda's modified DH table as a file (Franka's documentation), its flange 0.107 m on.
PANDA_DH = """convention = "modified"
[[joint]]
a = 0.0
d = 0.333
alpha = 0.0
[[joint]]
a = 0.0
d = 0.0
alpha = -90.0
[[joint]]
a = 0.0
d = 0.316
alpha = 90.0
[[joint]]
a = 0.0825
d = 0.0
alpha = 90.0
[[joint]]
a = -0.0825
d = 0.384
alpha = -90.0
[[joint]]
a = 0.0
d = 0.0
alpha = 90.0
[[joint]]
a = 0.088
d = 0.0
alpha = 90.0
[tool]
xyz = [0.0, 0.0, 0.107]
"""


def run(capsys, *argv):
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_box_for_the_panda_shows_the_pose_as_typed(capsys):
    status, out, _ = run(capsys, "box", *PANDA, "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["xd"] == [0.4, 0.2, 0.5, 180.0, 0.0, 0.0] and doc["task"] == "pose"
    assert doc["robot"] == "panda" and doc["joints"] == 7 and doc["joint_limits"] == "off"
    assert len(doc["manifolds"]) >= 2
    assert all(len(m["bounds_deg"]) == 7 for m in doc["manifolds"])
    status, out, _ = run(capsys, "box", *PANDA)
    assert "rotation vector rx, ry, rz in degrees" in out and "joint limits not applied" in out


def test_a_dh_file_gives_the_urdfs_arm(tmp_path, capsys):
    path = tmp_path / "panda.toml"
    path.write_text(PANDA_DH)
    dh = from_dh_file(path)
    flange = robot("panda", tip="panda_link8")
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (200, 7))
    for a, b in zip(dh.tool_pose(q), flange.tool_pose(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    q0 = ["--q0", "10", "-20", "10", "-110", "0", "100", "30"]
    pose = ["--xd", "0.4", "0.2", "0.5", "180", "0", "0"]
    status, out, _ = run(capsys, "simulate", "--dh", str(path), *pose, *q0)
    assert status == 0 and "outcome: correct convergence" in out


def test_a_urdf_with_its_frames(capsys):
    urdf = str(example_robot_data_dir() / ROBOTS["panda"].urdf)
    status, out, _ = run(
        capsys, "simulate", "--urdf", urdf, "--base", "panda_link0", "--tip", "panda_link8",
        "--xd", "0.4", "0.2", "0.6", "180", "0", "0", "--q0", "10", "-20", "10", "-110", "0",
        "100", "30", "--joint", "4", "--json",
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert doc["robot"] == "panda" and doc["failed_joints"] == [4]
    assert doc["xd"] == [0.4, 0.2, 0.6, 180.0, 0.0, 0.0]
    assert doc["outcome"] in {"correct", "erroneous"}


def test_stationary_and_sinks_answer_for_the_panda(capsys):
    status, out, _ = run(capsys, "stationary", *PANDA, "--joint", "4", "--angle", "-90", "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["robot"] == "panda" and doc["angle_deg"] == -90
    assert {p["stability"] for p in doc["points"]} >= {"sink", "saddle"}
    assert all(len(p["q_deg"]) == 7 and len(p["x"]) == 6 for p in doc["points"])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["box", *PANDA[:-1]], "--xd needs 6 values (X Y Z RX RY RZ) for the spatial pose task"),
        (["box", *PANDA, "--links", "1", "1", "1"], "give --links (a planar arm) or --robot"),
        (["box", *PANDA, "--dh", "x.toml"], "give one spatial arm: --robot and --dh"),
        (["box", "--base", "b", "--xd", "1", "1"], "--base belongs to a spatial arm"),
        (["box", "--urdf", "a.urdf", "--xd", "1", "1", "1"], "--urdf needs --tip FRAME"),
        (["box", "--robot", "kinova", "--xd", "0.4", "0.2", "0.5", "180", "0", "0"],
         "this arm (kinova) has 6 joints"),
        (["sweep", *PANDA], "the workspace grid of §V: implemented for planar arms"),
        (["sweep", "--robot", "panda", "--xi", "0.4", "0.2", "0.5", "180", "0", "0"],
         "the analysis for a given initial position (§V): implemented for planar arms"),
        (["box", "--dh", "missing.toml", "--xd", "1", "1", "1", "0", "0", "0"],
         "DH file not found"),
        (["box", "--robot", "panda", "--tip", "hand", "--xd", "1", "1", "1", "0", "0", "0"],
         "tip frame 'hand' is not in panda.urdf"),
    ],
)  # fmt: skip
def test_bad_spatial_input_is_one_line_exit_2(capsys, argv, message):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert message in err and err.count("\n") == 1, err


def test_box_plot_draws_the_manifolds_in_planes_of_two_joints(capsys, tmp_path):
    path = tmp_path / "panda.png"
    status, out, _ = run(capsys, "box", *PANDA, "--plot", str(path))
    assert status == 0 and path.stat().st_size > 10_000
    assert "the manifolds in planes of two joints written to" in out
