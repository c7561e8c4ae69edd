"""The fttools command line."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import assert_one_line_error

from fttools import paper
from fttools.cli import main
from fttools.theory.sinks import DEFAULT_ZERO_BAND

#: The paper's x_d (§V) and Fig. 1's target, as command-line arguments.
XD_ARGS = [*map(str, paper.XD)]
FIG1_XD_ARGS = [*map(str, paper.FIG1_XD)]


@pytest.fixture(autouse=True)
def analysed_once(monkeypatch, request):
    """Each target of the sweep tests analysed once, not once per run (6.9 s each).

    ``analyse_target`` is deterministic, so a memo keyed by everything it depends on (links,
    x_d, zero band, weight W) returns what a recomputation would. The paper's target is the
    session fixture's; any other is analysed by the first sweep test that asks for it.
    """
    if "sweep" not in request.node.name:
        return
    import fttools.analysis.sweep as sweep_module

    real = sweep_module.analyse_target

    def memo(arm, xd, *, law=None, zero_band=DEFAULT_ZERO_BAND, executor=None):
        weight = None if law is None or law.weight is None else law.weight.tobytes()
        key = (tuple(arm.links), tuple(np.asarray(xd, float)), float(zero_band), weight)
        if key not in _ANALYSED:
            _ANALYSED[key] = real(arm, xd, law=law, zero_band=zero_band, executor=executor)
        return _ANALYSED[key]

    paper_target = request.getfixturevalue("paper_target")
    _ANALYSED.setdefault(
        (tuple(paper_target.arm.links), tuple(paper.XD), DEFAULT_ZERO_BAND, None), paper_target
    )
    monkeypatch.setattr(sweep_module, "analyse_target", memo)


_ANALYSED: dict = {}


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "simulate" in capsys.readouterr().out


def test_python_dash_m_runs_the_cli():
    proc = subprocess.run(
        [sys.executable, "-m", "fttools", "--version"], capture_output=True, text=True, check=True
    )
    assert proc.stdout.startswith("fttools ")


def test_simulate_json(capsys):
    status, out, _ = run(
        capsys, "simulate", "--q0", "0", "90", "45", "--xd", *XD_ARGS, "--joint", "3", "--json"
    )
    assert status == 0
    doc = json.loads(out)
    assert doc["outcome"] == "correct"
    assert doc["failed_joints"] == [3]
    assert doc["q_final_deg"][2] == pytest.approx(45.0, abs=1e-12)
    assert doc["x_final"] == pytest.approx(paper.XD.tolist(), abs=1e-7)


def test_simulate_text_reports_erroneous_convergence(capsys):
    status, out, _ = run(
        capsys, "simulate", "--q0", "-174.1", "112.8", "148.6", "--xd", *XD_ARGS, "--joint", "1"
    )
    assert status == 0
    assert "erroneous convergence" in out


def test_simulate_reports_an_unreachable_target_and_a_cycle(capsys):
    """Issue 16's example: joint 2 of the tapered arm locked at 10°, x_d out of reach."""
    argv = ["simulate", "--links", "1", "0.7", "0.4", "--q0", "30", "10", "40",
            "--xd", "0.735", "0.735", "--joint", "2"]  # fmt: skip
    status, out, _ = run(capsys, *argv)
    assert status == 0
    assert (
        "out of reach with these locked angles: the failed arm reaches only 1.2937 <= |x| <= 2.0937"
        in out
    )
    assert "never comes to rest, it moves periodically (period 2.602 s)" in out
    status, out, _ = run(capsys, *argv, "--json")
    doc = json.loads(out)
    assert doc["outcome"] == "cycling" and doc["period"] == pytest.approx(2.602, abs=1e-3)
    assert doc["target_reachable"] is False
    assert doc["failed_workspace"]["inner"] == pytest.approx(1.29373, abs=1e-5)


def test_simulate_other_arm_and_gain(capsys):
    status, out, _ = run(
        capsys,
        "simulate",
        "--links", "1.2", "0.9", "0.6",
        "--q0", "10", "70", "40",
        "--xd", "1.2", "1.1",
        "--joint", "3",
        "--gain", "5",
        "--max-speed", "0.5",
        "--json",
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert doc["links"] == [1.2, 0.9, 0.6] and doc["law"]["gain"] == 5.0
    # The physics, checked apart from the simulator: joint 3 stayed at 40°, the reported
    # x_final is the forward kinematics of q_final, and an LSODA run of the plain law with
    # gain 1 (gain and cap only rescale time) agrees on the outcome.
    from fttools import PlanarArm
    from fttools.reference import reference_reaches

    q = np.radians(doc["q_final_deg"])
    angles = np.cumsum(q)
    x = [1.2 * np.cos(angles[0]) + 0.9 * np.cos(angles[1]) + 0.6 * np.cos(angles[2]),
         1.2 * np.sin(angles[0]) + 0.9 * np.sin(angles[1]) + 0.6 * np.sin(angles[2])]  # fmt: skip
    assert doc["q_final_deg"][2] == pytest.approx(40.0, abs=1e-12)
    np.testing.assert_allclose(doc["x_final"], x, rtol=0, atol=1e-12)  # round-off of 3 terms
    arm, q0 = PlanarArm([1.2, 0.9, 0.6]), np.radians([10.0, 70.0, 40.0])
    assert doc["outcome"] == "correct" and reference_reaches(arm, q0, [1.2, 1.1], 3)
    np.testing.assert_allclose(doc["x_final"], [1.2, 1.1], rtol=0, atol=1e-7)  # xtol 1e-8·reach


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--q0", "0", "90", "45", "--xd", *XD_ARGS, "--joint", "4"], "out of range 1..3"),
        (["--q0", "0", "90", "--xd", *XD_ARGS], "needs 3 angles"),
        (["--q0", "0", "90", "45", "--xd", "3", "3"], "out of reach"),
        (["--q0", "0", "90", "45", "--xd", "1.5", "nan"], "NaN"),
        (["--q0", "0", "90", "45", "--xd", *XD_ARGS, "--gain", "0"], "gain"),
        (["--q0", "0", "90", "45", "--xd", *XD_ARGS, "--links", "1", "-1", "1"], "positive"),
    ],
)
def test_bad_input_one_line_exit_2(capsys, argv, message):
    status, out, err = run(capsys, "simulate", *argv)
    assert status == 2
    assert out == ""
    assert message in err
    assert err.count("\n") == 1
    assert "Traceback" not in err


def test_usage_error_is_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--xd", "1", "1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--q0" in err


def test_box_json_contract(capsys):
    status, out, _ = run(capsys, "box", "--xd", *XD_ARGS, "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["xd"] == paper.XD.tolist() and doc["links"] == paper.LINKS.tolist()
    (manifold,) = doc["manifolds"]
    np.testing.assert_allclose(
        manifold["bounds_deg"], paper.BOX_BOUNDS_DEG, rtol=0, atol=paper.BOX_BOUNDS_TOL_DEG
    )


def test_box_two_manifolds_with_unconstrained_joint(capsys):
    status, out, _ = run(capsys, "box", "--xd", *FIG1_XD_ARGS, "--json")
    assert status == 0
    manifolds = json.loads(out)["manifolds"]
    assert len(manifolds) == paper.FIG1_MANIFOLDS
    for m in manifolds:
        assert m["bounds_deg"][0] == [-180.0, 180.0]
        assert all(-180 < v <= 180 for lo_hi in m["bounds_deg"][1:] for v in lo_hi)


def test_box_text(capsys):
    status, out, _ = run(capsys, "box", "--xd", *FIG1_XD_ARGS)
    assert status == 0 and "unconstrained" in out and "manifold 2" in out


#: A pose target of the 4R pose arm with unit links.
POSE4 = ["--task", "pose", "--links", "1", "1", "1", "1", "--xd", "1", "1", "0"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--xd", "4", "0"], "out of reach"),
        (["--xd", "1", "0"], "critical radius"),
        (
            ["--xd", "1", "1", "--links", "1", "1", "1", "1"],
            "implemented for arms with one degree of redundancy, n = m + 1",
        ),
        (["--xd", "1", "1", "1"], "--xd needs 2 values (X Y) for the position task, got 3"),
        (
            ["--task", "pose", "--links", "1", "1", "1", "1", "--xd", "1", "1"],
            "--xd needs 3 values (X Y PHI_DEG) for the pose task, got 2",
        ),
        (["--xd", "1.5", "1.5", "--orientation-scale", "2"], "applies to --task pose only"),
        (
            [*POSE4, "--orientation-scale", "-1"],
            "--orientation-scale must be a positive finite length",
        ),
        (
            [*POSE4, "--plot", "/tmp/fttools-never-written.png"],
            "--plot: Fig. 1",
        ),
    ],
)
def test_box_bad_input(capsys, argv, message):
    status, out, err = run(capsys, "box", *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


POSE_ARGS = ["--task", "pose", "--links", "1", "0.8", "0.6", "0.4", "--xd", "1.2", "0.9", "28.6"]


def test_box_of_a_pose_json_contract(capsys):
    """The pose task (issue 28): the same keys plus the task; the target as typed (degrees)."""
    status, out, _ = run(capsys, "box", *POSE_ARGS, "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["xd"] == [1.2, 0.9, 28.6] and doc["task"] == "pose"
    assert doc["links"] == [1.0, 0.8, 0.6, 0.4] and doc["orientation_scale"] == 1.0
    assert len(doc["manifolds"]) == 2
    assert all(len(m["bounds_deg"]) == 4 for m in doc["manifolds"])


def test_box_numeric_method_agrees_with_the_closed_form(capsys):
    docs = []
    for method in ("closed-form", "numeric"):
        status, out, _ = run(capsys, "box", "--xd", *FIG1_XD_ARGS, "--method", method, "--json")
        assert status == 0
        docs.append(json.loads(out))
    a, b = ([np.array(m["bounds_deg"]) for m in d["manifolds"]] for d in docs)
    assert len(a) == len(b) == 2
    # The manifolds may come in another order: match each by its bounds.
    for box in b:
        assert min(np.max(np.abs(box - other)) for other in a) < 1e-7  # degrees, 1e-9 rad


def test_stationary_of_a_pose_json(capsys):
    status, out, _ = run(
        capsys, "stationary", *POSE_ARGS, "--joint", "2", "--angle", "40", "--json"
    )
    assert status == 0
    doc = json.loads(out)
    assert doc["task"] == "pose" and doc["xd"] == [1.2, 0.9, 28.6]
    assert [(p["at_target"], p["stability"]) for p in doc["points"]][:2] == [(True, "sink")] * 2
    for p in doc["points"]:
        assert len(p["q_deg"]) == 4 and len(p["x"]) == 3 and len(p["eigenvalues"]) == 3
        if p["at_target"]:
            assert p["x"] == pytest.approx([1.2, 0.9, 28.6], abs=1e-9)


def test_stationary_json_contract(capsys):
    fig2 = ["--joint", str(paper.FIG2_JOINT), "--angle", str(paper.FIG2_ANGLE_DEG)]
    status, out, _ = run(capsys, "stationary", "--xd", *XD_ARGS, *fig2, "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["joint"] == paper.FIG2_JOINT and doc["angle_deg"] == paper.FIG2_ANGLE_DEG
    assert doc["xd"] == paper.XD.tolist()
    kinds = [(p["at_target"], p["stability"]) for p in doc["points"]]
    assert kinds == [(True, "sink"), (True, "sink"), (False, "saddle"), (False, "saddle")]
    for p in doc["points"]:
        assert p["q_deg"][paper.FIG2_JOINT - 1] == pytest.approx(paper.FIG2_ANGLE_DEG)
        assert len(p["x"]) == 2 and all(len(z) == 2 for z in p["eigenvalues"])


def test_stationary_gain_scales_eigenvalues(capsys):
    docs = []
    for gain in ("1", "3"):
        _, out, _ = run(capsys, "stationary", "--xd", *XD_ARGS, "--joint", "1", "--angle",
                        "150", "--gain", gain, "--json")  # fmt: skip
        docs.append(json.loads(out))
    for a, b in zip(docs[0]["points"], docs[1]["points"], strict=True):
        assert a["stability"] == b["stability"]
        np.testing.assert_allclose(np.array(b["eigenvalues"]), 3 * np.array(a["eigenvalues"]),
                                   rtol=1e-9, atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--joint", "4", "--angle", "45"], "out of range"),
        (["--joint", "2", "--angle", "nan"], "NaN"),
        (["--joint", "2", "--angle", "45", "--xd", "3", "3"], "out of reach"),
        (["--joint", "2", "--angle", "45", "--gain", "-1"], "gain"),
    ],
)
def test_stationary_bad_input(capsys, argv, message):
    xd = [] if "--xd" in argv else ["--xd", *XD_ARGS]
    status, out, err = run(capsys, "stationary", *xd, *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_sinks_json_contract(capsys):
    from fttools import PlanarArm
    from fttools.theory.stationary_manifolds import conditions

    status, out, _ = run(capsys, "sinks", "--xd", *XD_ARGS, "--joint", "3", "--json")
    assert status == 0
    doc = json.loads(out)
    assert doc["xd"] == paper.XD.tolist() and doc["joint"] == 3
    assert {s["kind"] for s in doc["segments"]} == {"sink", "non-sink"}
    for s in doc["segments"]:
        q = np.radians(np.array(s["q_deg"]))
        np.testing.assert_allclose(conditions(PlanarArm(), q, paper.XD, 3), 0.0, atol=1e-8)
    # The sink range against the closed-form rest points and their eigenvalues (§IV-A/B),
    # a computation apart from the traced manifolds: an erroneous sink at the middle of
    # every arc, none at the middle of every gap between arcs.
    from fttools.theory.stability import stationary_points
    from fttools.util.circle import AngleSet

    arcs = np.radians(np.array(doc["sink_range_deg"]))
    assert len(arcs) > 0
    inside = AngleSet.from_arcs(arcs)  # arcs counter-clockwise from lo to hi
    gaps = ~inside

    def has_erroneous_sink(angle):
        points = stationary_points(PlanarArm(), paper.XD, 3, angle)
        return any(not p.at_target and p.stability == "sink" for p in points)

    for lo, hi in inside.intervals:
        assert has_erroneous_sink((lo + hi) / 2)
    # Gaps of a micro-degree are the degenerate angles (q3 = 180°: a whole curve of rest
    # points), which the tracer leaves out; every wider gap holds no erroneous sink.
    wide = [(lo, hi) for lo, hi in gaps.intervals if hi - lo > 1e-4]
    assert wide
    for lo, hi in wide:
        assert not has_erroneous_sink((lo + hi) / 2)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--joint", "0"], "out of range"),
        (["--joint", "1", "--zero-band", "-1"], "--zero-band"),
        (["--joint", "1", "--xd", "0", "3.1"], "out of reach"),
    ],
)
def test_sinks_bad_input(capsys, argv, message):
    xd = [] if "--xd" in argv else ["--xd", *XD_ARGS]
    status, out, err = run(capsys, "sinks", *xd, *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_sweep_json_contract_and_plot(capsys, tmp_path):
    out_json, out_png = tmp_path / "sweep.json", tmp_path / "fig4.png"
    argv = ["sweep", "--xd", *XD_ARGS, "--grid", "8", "--configs", "3", "--points", "7"]
    status, out, err = run(capsys, *argv, "--json", str(out_json), "--plot", str(out_png))
    assert status == 0, err
    doc = json.loads(out_json.read_text())
    assert doc["xd"] == paper.XD.tolist()
    assert doc["samples"] == len(doc["x"]) > 0
    assert set(doc["measures"]) == {"R100", "Ravg", "Rsens", "F100", "Favg", "Fsens"}
    for per_case in doc["measures"].values():
        assert set(per_case) == {"any", "1", "2", "3"}
        for values in per_case.values():
            assert len(values) == doc["samples"]
            assert all(v is None or 0.0 <= v <= 100.0 for v in values)
    assert out_png.stat().st_size > 0
    assert "R100 = 100 %" in out and "written to" in out


def test_sweep_cache_reuses_the_result(capsys, tmp_path):
    argv = ["sweep", "--xd", *XD_ARGS, "--grid", "6", "--configs", "2", "--points", "5"]
    assert run(capsys, *argv, "--cache", str(tmp_path))[0] == 0
    saved = list(tmp_path.glob("sweep-*.npz"))
    assert len(saved) == 1
    mtime = saved[0].stat().st_mtime_ns
    assert run(capsys, *argv, "--cache", str(tmp_path))[0] == 0
    assert saved[0].stat().st_mtime_ns == mtime


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--xd", "3.5", "1"], "out of reach"),
        (["--grid", "1"], "grid size"),
        (["--configs", "0"], "configs"),
        (["--points", "1"], "points"),
        (["--workers", "0"], "workers"),
        (["--links", "1", "1"], "one degree of redundancy"),
        (["--json", "."], "directory"),
        (["--json", "/nonexistent/dir/x.json"], "does not exist"),
        (["--plot", "fig4.xyz"], "unknown image format"),
        (["--xd", "0", "0"], "base of the arm"),
    ],
)
def test_sweep_bad_input(capsys, argv, message):
    xd = [] if "--xd" in argv else ["--xd", *XD_ARGS]
    status, out, err = run(capsys, "sweep", *xd, *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_sweep_cli_equals_the_library(capsys, tmp_path):
    from fttools import PlanarArm
    from fttools.analysis.settings import SweepSettings
    from fttools.analysis.sweep import sweep

    out = tmp_path / "s.json"
    argv = ["sweep", "--xd", *XD_ARGS, "--grid", "7", "--configs", "3", "--points", "6"]
    assert run(capsys, *argv, "--workers", "2", "--json", str(out))[0] == 0
    doc = json.loads(out.read_text())
    lib = sweep(PlanarArm(), paper.XD, grid=7, settings=SweepSettings(configs=3, n_points=6))
    assert doc["measures"] == json.loads(json.dumps(lib.to_dict()["measures"]))
    assert doc["settings"] == lib.settings.to_dict()


def test_sweep_on_a_dask_scheduler(capsys, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "s.json"
    argv = ["sweep", "--xd", *XD_ARGS, "--grid", "6", "--configs", "2", "--points", "5"]
    # dashboard_address=":0": any free port, as another test may run a cluster at once
    # (make test runs on every core).
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        status, _, err = run(
            capsys, *argv, "--scheduler", cluster.scheduler_address, "--json", str(out)
        )
    assert status == 0, err
    assert run(capsys, *argv, "--json", str(tmp_path / "serial.json"))[0] == 0
    serial = json.loads((tmp_path / "serial.json").read_text())
    assert json.loads(out.read_text())["measures"] == serial["measures"]


def test_sweep_summary_with_an_undefined_measure(capsys):
    # Near the boundary no configuration is reachable all along: F100 is undefined everywhere
    # for an arbitrary joint, and the summary says nan instead of warning about empty means.
    argv = ["sweep", "--xd", "2.9", "0.1", "--grid", "4", "--configs", "1", "--points", "3"]
    status, out, err = run(capsys, *argv)
    assert status == 0 and err == ""
    any_row = next(line for line in out.splitlines() if line.strip().startswith("any"))
    assert "nan" in any_row


# --------------------------------------------------------------------------- as a shell runs it
FTTOOLS = [sys.executable, "-m", "fttools"]
TINY_SWEEP = ["sweep", "--xd", *XD_ARGS, "--grid", "6", "--configs", "2", "--points", "5"]


def test_a_closed_pipe_ends_the_command_silently():
    # `fttools box ... --json | head -1` with head gone before anything is written: the
    # read end is closed first, so the very first write meets a broken pipe.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(
            [*FTTOOLS, "box", "--xd", *XD_ARGS, "--json"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(write_end)
    assert proc.returncode == 0 and proc.stderr == ""


def test_ctrl_c_prints_one_line_with_the_resume_hint(tmp_path):
    cache = tmp_path / "cache"
    proc = subprocess.Popen(
        [*FTTOOLS, "sweep", "--xd", *XD_ARGS, "--cache", str(cache), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # As from a terminal: a shell starts background jobs (CI's, perhaps this test run)
        # with SIGINT ignored, and a child inherits that; Python then never sees Ctrl-C.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # Interrupt once the sweep is under way: its first chunk has been saved (so the kernel
    # is compiled: in a fresh clone numba compiles it first, and a signal in LLVM's code
    # is not the Ctrl-C this test is about).
    deadline = time.monotonic() + 300
    while not any(cache.glob("*.chunks/*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "interrupted" in err and str(cache) in err
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize(
    "option, path",
    [("--json", "/proc/fttools-x.json"), ("--plot", "/proc/fttools-x.png"), ("--cache", "/proc/c")],
)
def test_unwritable_outputs_are_refused_before_computing(capsys, option, path):
    status, out, err = run(capsys, *TINY_SWEEP, option, path)
    assert status == 2 and out == "" and err.count("\n") == 1
    assert f"{option} {path}" in err and "cannot write" in err


def test_a_late_write_failure_keeps_the_summary(capsys):
    # /dev/full opens but every write fails (ENOSPC): the summary is printed first.
    status, out, err = run(capsys, *TINY_SWEEP, "--json", "/dev/full")
    assert status == 2 and "mean over the workspace" in out
    assert err.count("\n") == 1 and "--json /dev/full: writing failed" in err


@pytest.mark.parametrize("content", [b"garbage", b"\x93NUMPY\x01\x00v\x00{'descr': '|O'}"])
def test_a_foreign_file_in_the_cache_is_one_warning_line(capsys, tmp_path, content):
    assert run(capsys, *TINY_SWEEP, "--cache", str(tmp_path))[0] == 0
    (saved,) = tmp_path.glob("sweep-*.npz")
    saved.write_bytes(content)
    status, out, err = run(capsys, *TINY_SWEEP, "--cache", str(tmp_path))
    assert status == 0 and "mean over the workspace" in out
    assert err.count("\n") == 1 and err.startswith("fttools sweep: warning: ")
    assert "recomputing" in err and "allow_pickle" not in err


@pytest.mark.parametrize("value", ["-inf", "-Infinity", "-nan"])
def test_negative_non_finite_values_reach_the_value_checks(capsys, value):
    status, out, err = run(capsys, "box", "--xd", "1", value)
    assert status == 2 and out == "" and err.count("\n") == 1 and "NaN or infinite" in err


def test_negative_numbers_in_exponent_form_are_values(capsys):
    status, out, _ = run(capsys, "box", "--xd", "1.5", "-1.5e-0")
    assert status == 0 and "x_d = [1.5, -1.5]" in out


# ------------------------------------------------- issue 15: the rows of the user's tour
def shell(*argv, timeout=300, **kw):
    """Run ``fttools argv`` as a shell would; ``(status, stdout, stderr)``."""
    proc = subprocess.run([*FTTOOLS, *argv], capture_output=True, text=True, timeout=timeout, **kw)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.parametrize(
    "argv, named",
    [
        (["--grid", "100000"], "--grid 100000:"),
        (["--configs", "100000000"], "--configs 100000000 with --points 51:"),
    ],
)
def test_a_sweep_too_large_for_memory_is_refused_first(argv, named):
    start = time.monotonic()
    status, out, err = shell("sweep", "--xd", *XD_ARGS, *argv)
    assert_one_line_error(status, out, err, named, "would need about", "of memory")
    assert time.monotonic() - start < 60  # refused from the estimate, not after running out


@pytest.mark.parametrize("truth", [[], ["--truth"]])
def test_a_sequence_too_large_for_memory_is_refused_first(truth):
    start = time.monotonic()
    status, out, err = shell(
        "sequence", "--path", "1.5", "1.5", "-0.5", "1.8",
        "--configs", "100000", "--points", "100000", *truth,
    )  # fmt: skip
    named = "--configs 100000 with --points 100000:"
    assert_one_line_error(status, out, err, named, "the task would need about", "of memory")
    assert time.monotonic() - start < 60  # refused from the estimate, not after running out


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--q0", "0", "90", "45", "--xd", *XD_ARGS, "--joint", "3", "--gain", "1e300"],
        ["stationary", "--xd", *XD_ARGS, "--joint", "2", "--angle", "45", "--gain", "1e300"],
        ["simulate", "--q0", "0", "90", "45", "--xd", *XD_ARGS, "--max-speed", "1e300"],
    ],
)
def test_an_overflowing_gain_is_an_error_about_the_gain(argv):
    status, out, err = shell(*argv)
    option = "--max-speed" if "--max-speed" in argv else "gain K_e"
    assert_one_line_error(status, out, err, option, "between 1e-100 and 1e+100")
    assert "RuntimeWarning" not in err and "NaN" not in err


@pytest.mark.parametrize(
    "argv, option",
    [
        (["simulate", "--q0", "1e20", "70", "40", "--xd", *XD_ARGS], "--q0"),
        (["stationary", "--xd", *XD_ARGS, "--joint", "2", "--angle", "-1e20"], "--angle"),
    ],
)
def test_angles_beyond_ten_thousand_turns_are_refused(argv, option):
    status, out, err = shell(*argv)
    assert_one_line_error(status, out, err, option, "ten thousand turns")


def test_help_says_the_angle_bound():
    status, out, _ = shell("simulate", "--help")
    assert status == 0 and "ten thousand turns" in " ".join(out.split())


def test_a_target_at_the_base_gets_one_answer_from_every_subcommand():
    commands = {
        "simulate": ["--q0", "10", "70", "40", "--joint", "2"],
        "stationary": ["--joint", "2", "--angle", "45"],
        "sinks": ["--joint", "2"],
        "sweep": ["--grid", "6", "--configs", "2", "--points", "5"],
    }
    messages = set()
    for command, argv in commands.items():
        start = time.monotonic()
        status, out, err = shell(command, "--xd", "0", "0", *argv)
        assert_one_line_error(status, out, err, "base of the arm")
        assert time.monotonic() - start < 60
        messages.add(err.split(": error: ", 1)[1])
    assert len(messages) == 1, messages


def test_a_rerun_from_the_cache_says_it_loaded(capsys, tmp_path):
    argv = [*TINY_SWEEP, "--cache", str(tmp_path)]
    status, first, _ = run(capsys, *argv)
    assert status == 0 and "from the cache" not in first.splitlines()[0]
    status, again, _ = run(capsys, *argv)
    line = again.splitlines()[0]
    assert status == 0 and "brute-force checks, loaded from the cache in " in line
    # The original run's seconds are given as such, beside this run's own.
    assert re.search(r"loaded from the cache in \d+\.\d s \(computed in \d+\.\d s\)$", line)


def test_a_resumed_sweep_says_how_many_chunks_it_reused(capsys, monkeypatch, tmp_path):
    import fttools.analysis.sweep as sweep_module

    # 15 points per side: 144 samples, two chunks of up to 128; Ctrl-C in the second.
    argv = ["sweep", "--xd", *XD_ARGS, "--grid", "15", "--configs", "2", "--points", "5"]
    argv += ["--cache", str(tmp_path)]
    real, calls = sweep_module.evaluate_samples, []

    def interrupted(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(sweep_module, "evaluate_samples", interrupted)
    status, out, err = run(capsys, *argv)
    assert status == 130 and out == "" and err.count("\n") == 1
    monkeypatch.setattr(sweep_module, "evaluate_samples", real)
    status, out, _ = run(capsys, *argv)
    assert status == 0
    assert re.search(r"brute-force checks, resumed 1 of 2 chunks from the cache, \d+\.\d s "
                     r"\(all legs: \d+\.\d s\) on 1 worker \(auto: a small run\)$",
                     out.splitlines()[0])  # fmt: skip


@pytest.mark.parametrize(
    "argv, figure",
    [
        (["box", "--xd", *FIG1_XD_ARGS], "Fig. 1"),
        (["stationary", "--xd", *XD_ARGS, "--joint", "2", "--angle", "45"], "Fig. 2"),
        (["sinks", "--xd", *XD_ARGS, "--joint", "1"], "Fig. 3"),
    ],
)
def test_plot_writes_the_papers_figure(capsys, tmp_path, argv, figure):
    path = tmp_path / "fig.png"
    status, out, err = run(capsys, *argv, "--plot", str(path))
    assert status == 0, err
    assert out.splitlines()[-1] == f"{figure} written to {path}"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("command", ["box", "stationary", "sinks"])
@pytest.mark.parametrize(
    "plot, message", [("/proc/fttools-x.png", "cannot write"), ("fig.xyz", "unknown image format")]
)
def test_plot_paths_are_checked_before_computing(capsys, command, plot, message):
    argv = {"box": [], "stationary": ["--joint", "2", "--angle", "45"], "sinks": ["--joint", "1"]}
    status, out, err = run(capsys, command, "--xd", *XD_ARGS, *argv[command], "--plot", plot)
    assert status == 2 and out == "" and err.count("\n") == 1
    assert f"--plot {plot}" in err and message in err


_JSON_COMMANDS = {
    "simulate": ["simulate", "--q0", "0", "90", "45", "--xd", *XD_ARGS, "--joint", "3"],
    "box": ["box", "--xd", *XD_ARGS],
    "stationary": ["stationary", "--xd", *XD_ARGS, "--joint", "2", "--angle", "45"],
    "sinks": ["sinks", "--xd", *XD_ARGS, "--joint", "3"],
    "sweep": TINY_SWEEP,
}


@pytest.mark.parametrize("command", sorted(_JSON_COMMANDS))
def test_json_means_the_same_in_every_subcommand(capsys, tmp_path, command):
    argv = _JSON_COMMANDS[command]
    # Without a path (or with -): the document alone on stdout.
    status, out, err = run(capsys, *argv, "--json")
    assert status == 0, err
    on_stdout = json.loads(out)
    assert run(capsys, *argv, "--json", "-")[1] == out
    # With a path: the same document in the file, the text on stdout.
    path = tmp_path / "out.json"
    status, text, err = run(capsys, *argv, "--json", str(path))
    assert status == 0, err
    assert json.loads(path.read_text()) == on_stdout
    assert text.splitlines()[-1] == f"JSON written to {path}"
    status, plain, _ = run(capsys, *argv)
    assert text.splitlines()[:-1] == plain.splitlines()


@pytest.mark.parametrize("command", sorted(_JSON_COMMANDS))
def test_json_paths_are_checked_before_computing(capsys, command):
    status, out, err = run(capsys, *_JSON_COMMANDS[command], "--json", "/proc/fttools-x.json")
    assert status == 2 and out == "" and err.count("\n") == 1
    assert "--json /proc/fttools-x.json: cannot write" in err


def test_sweep_takes_the_law_and_the_zero_band(capsys, tmp_path):
    from fttools import ControlLaw, PlanarArm
    from fttools.analysis.settings import SweepSettings
    from fttools.analysis.sweep import sweep

    out = tmp_path / "s.json"
    law = ["--weight", "1", "2", "2", "--gain", "2", "--max-speed", "0.5", "--zero-band", "0.03"]
    assert run(capsys, *TINY_SWEEP, *law, "--json", str(out))[0] == 0
    doc = json.loads(out.read_text())
    settings = SweepSettings(
        configs=2,
        n_points=5,
        zero_band=0.03,
        law=ControlLaw(gain=2.0, max_speed=0.5, weight=[1.0, 2.0, 2.0]),
    )
    assert doc["settings"] == settings.to_dict()
    lib = sweep(PlanarArm(), paper.XD, grid=6, settings=settings)
    assert doc["measures"] == json.loads(json.dumps(lib.to_dict()["measures"]))


def test_stationary_and_sinks_take_the_weight(capsys):
    weight = ["--weight", "1", "3", "3"]
    status, out, _ = run(capsys, "stationary", "--xd", *XD_ARGS, "--joint", "2", "--angle", "45",
                         *weight, "--max-speed", "0.5", "--json")  # fmt: skip
    assert status == 0 and json.loads(out)["law"]["weight"] == np.diag([1.0, 3.0, 3.0]).tolist()
    status, out, err = run(capsys, "simulate", "--q0", "0", "90", "45", "--xd", *XD_ARGS,
                           *weight, "--json")  # fmt: skip
    assert status == 0 and json.loads(out)["law"]["weight"] == np.diag([1, 3, 3]).tolist()
    status, out, err = run(capsys, "sinks", "--xd", *XD_ARGS, "--joint", "1", "--weight", "0")
    assert status == 2 and err.count("\n") == 1 and "--weight" in err


@pytest.mark.parametrize("command", ["simulate", "box", "stationary", "sinks", "sweep"])
def test_help_texts_give_units(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "length unit" in text  # --links, --xd
    if command == "simulate":
        assert "any number of links" in text and "degrees" in text
    else:
        # The class (issue 28): both tasks, the pose's orientation in degrees.
        assert "3 links for the position task, 4 for the pose task" in text
        assert "PHI_DEG" in text and "orientation in degrees" in text
    if command in ("simulate", "stationary", "sweep"):
        assert "gain K_e in 1/s" in text and "per second" in text
    if command == "stationary":
        assert "in degrees" in text
    if command in ("sinks", "sweep"):
        assert "dimensionless" in text


def test_python_dash_m_sweeps_on_workers():
    # `python -m fttools` runs fttools/__main__.py, which spawned workers do not re-run:
    # the check for a script's missing __main__ guard must let it through.
    status, out, err = shell(*TINY_SWEEP, "--workers", "2", "--quiet")
    assert status == 0 and err == "" and "mean over the workspace" in out


def test_truth_text_json_and_plot(capsys, tmp_path):
    """fttools truth: R, G, F and T side by side, the findings, JSON and the maps."""
    argv = ["truth", "--xd", *XD_ARGS, "--grid", "8", "--configs", "4", "--points", "6",
            "--quiet"]  # fmt: skip
    status, out, _ = run(capsys, *argv)
    assert status == 0
    # G, F and T are shares of the whole trajectory here, marked so that F never means
    # two things: the sweep's Favg is a share of the reachable portion.
    assert "R100  G100^w  F100^w  T100^w    Ravg  Gavg^w  Favg^w  Tavg^w" in out
    assert "^w: a share of the whole trajectory" in out
    assert "false claims (guaranteed, but the failed arm misses x_d): 16;" in out
    path, png = tmp_path / "truth.json", tmp_path / "truth.png"
    status, out, _ = run(capsys, *argv, "--json", str(path), "--plot", str(png))
    assert status == 0 and png.stat().st_size > 0
    doc = json.loads(path.read_text())
    assert {"measures", "counts", "findings"} <= set(doc)
    assert {"Tavg", "Gavg", "Ravg", "Favg"} <= set(doc["measures"])
    assert len(doc["findings"]) == 16 and doc["findings"][0]["kind"] == "false claim"
    status, out, err = run(capsys, "truth", "--xd", *XD_ARGS, "--grid", "1")
    assert status == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_sweep_from_an_initial_position(capsys, tmp_path):
    """``sweep --xi``: every grid position a candidate x_d; JSON as the sweep's, per candidate."""
    out_json, out_png = tmp_path / "initial.json", tmp_path / "maps.png"
    argv = ["sweep", "--xi", "1.0", "0.5", "--grid", "8", "--configs", "3", "--points", "7"]
    status, out, err = run(capsys, *argv, "--json", str(out_json), "--plot", str(out_png))
    assert status == 0, err
    assert "candidate targets x_d" in out and "written to" in out
    doc = json.loads(out_json.read_text())
    assert doc["xi"] == [1.0, 0.5] and doc["q0_deg"] is None and "xd" not in doc
    assert doc["samples"] == len(doc["x"]) == len(doc["measures"]["Ravg"]["3"]) > 0
    assert out_png.stat().st_size > 0
    from fttools import PlanarArm
    from fttools.analysis.initial import initial_sweep
    from fttools.analysis.settings import SweepSettings

    library = initial_sweep(
        PlanarArm(), [1.0, 0.5], grid=8, settings=SweepSettings(configs=3, n_points=7)
    )
    assert doc["measures"]["Favg"]["any"] == [
        None if np.isnan(v) else v for v in library.measure("Favg").tolist()
    ]
    status, out, err = run(capsys, "sweep", "--q0", "20", "60", "-40", "--grid", "8",
                           "--configs", "3", "--points", "7", "--json")  # fmt: skip
    assert status == 0, err
    one = json.loads(out)
    np.testing.assert_allclose(one["q0_deg"], [20.0, 60.0, -40.0])
    assert set(one["configurations"]) <= {0, 1}


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--xi", "1", "0.5", "--xd", "1", "1"], "not both"),
        ([], "needs --xd"),
        (["--xi", "1", "0.5", "--q0", "20", "60", "-40"], "not at --xi [1.0, 0.5]"),
        (["--xi", "3.5", "0"], "out of reach"),
        (["--q0", "1e20", "0", "0"], "--q0"),
    ],
)
def test_initial_sweep_bad_input(capsys, argv, message):
    status, out, err = run(capsys, "sweep", "--grid", "6", *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_sequence_text_json_and_plot(capsys, tmp_path):
    out_json, out_png = tmp_path / "task.json", tmp_path / "task.png"
    argv = ["sequence", "--links", "1", "0.7", "0.4", "--path", "0.9", "0.7", "-0.5", "1.1",
            "0.6", "-0.9", "--configs", "4", "--points", "9", "--truth"]  # fmt: skip
    status, out, err = run(capsys, *argv, "--json", str(out_json), "--plot", str(out_png))
    assert status == 0, err
    assert "2 moves" in out and "move 2 joint 3" in out and "T100" in out
    doc = json.loads(out_json.read_text())
    assert doc["path"] == [[0.9, 0.7], [-0.5, 1.1], [0.6, -0.9]] and len(doc["moves"]) == 2
    assert set(doc["truth"]) == {"T100", "Tavg", "Tsens"} and isinstance(doc["findings"], list)
    assert out_png.stat().st_size > 0
    from fttools import PlanarArm
    from fttools.analysis.sequence import analyse_sequence

    library = analyse_sequence(PlanarArm([1.0, 0.7, 0.4]), doc["path"], configs=4, n_points=9)
    assert doc["measures"]["Ravg"]["2"] == library.measure("Ravg", 2)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--path", "1.5", "1.5"], "at least two positions"),
        (["--path", "1.5", "1.5", "1"], "pairs X Y"),
        (["--path", "1.5", "1.5", "0", "0"], "at the base"),
        (["--path", "1.5", "1.5", "1.5", "1.5"], "the same"),
        (["--path", "1.5", "1.5", "5", "0"], "out of reach"),
        (["--path", "1.5", "1.5", "1", "1", "--q0", "10", "10", "10"], "not at x_0"),
        (["--path", "1.5", "1.5", "1", "1", "--links", "1", "1"], "one degree of redundancy"),
    ],
)
def test_sequence_bad_input(capsys, argv, message):
    status, out, err = run(capsys, "sequence", *argv)
    assert status == 2 and out == "" and message in err and err.count("\n") == 1


def test_time_to_converge_and_the_time_budget(capsys):
    argv = ["simulate", "--links", "1", "0.7", "0.4", "--q0", "30", "10", "40", "--xd", "0.735",
            "0.735", "--joint", "3"]  # fmt: skip
    status, out, err = run(capsys, *argv, "--time-budget", "50")
    assert status == 0, err
    assert "time to converge:" in out and "within the time budget 50" in out
    status, out, err = run(capsys, *argv, "--time-budget", "5", "--json")
    doc = json.loads(out)
    assert doc["time_budget"] == 5.0 and doc["within_budget"] is False
    assert doc["time_to_converge"] > 5.0 and doc["slowest_eigenvalue"] < 0
    status, out, err = run(capsys, "sweep", "--links", "1", "0.7", "0.4", "--xd", "0.735",
                           "0.735", "--grid", "6", "--configs", "2", "--points", "5",
                           "--time-budget", "30", "--json")  # fmt: skip
    assert status == 0, err
    doc = json.loads(out)
    assert doc["settings"]["time_budget"] == 30.0 and set(doc["time_checks"]) == {"1", "2", "3"}


@pytest.mark.parametrize("command", ["simulate", "sweep", "truth"])
def test_a_bad_time_budget_is_one_line(capsys, command):
    argv = {
        "simulate": ["--q0", "10", "20", "30", "--joint", "3"],
        "sweep": ["--grid", "6"],
        "truth": ["--grid", "6"],
    }[command]
    status, out, err = run(capsys, command, "--xd", *XD_ARGS, *argv, "--time-budget", "-1")
    assert status == 2 and out == "" and "time" in err and err.count("\n") == 1


def test_sequence_marks_measures_over_the_whole_task(capsys):
    """--convergence-base trajectory: the F columns are marked ^w and the mark explained."""
    status, out, _ = run(capsys, "sequence", "--path", "1.5", "1.5", "-1", "1", "--configs", "4",
                         "--points", "6", "--convergence-base", "trajectory")  # fmt: skip
    assert status == 0
    assert "F100^w  Favg^w Fsens^w" in out and "^w: a share of the whole trajectory" in out
    status, out, _ = run(capsys, "sequence", "--path", "1.5", "1.5", "-1", "1", "--configs", "4",
                         "--points", "6")  # fmt: skip
    assert status == 0 and "^w" not in out
