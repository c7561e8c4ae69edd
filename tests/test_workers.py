"""``--workers auto`` (issue 26, item 16): one worker unless a second pays and has a core.

The choice is tested with the machine's CPUs, load and the run's work injected: no
test times anything (speed is the benchmarks' to measure,
``benchmarks/workers_benchmark.py``).
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import pytest
from conftest import assert_one_line_error, run_cli

from fttools import PlanarArm, paper
from fttools.analysis import chunked, driver
from fttools.analysis.chunked import PARALLEL_WORK, RunOptions, RunRecord, choose_workers
from fttools.analysis.driver import GridAnalysis, resolve_workers
from fttools.analysis.grid import workspace_grid
from fttools.analysis.initial import SINK_SCAN_WORK
from fttools.analysis.results import GridResult
from fttools.analysis.settings import SweepSettings
from fttools.analysis.truth import truth_work
from fttools.cli import main

XD_ARGS = [*map(str, paper.XD)]
TINY_SWEEP = ["sweep", "--xd", *XD_ARGS, "--grid", "6", "--configs", "2", "--points", "5"]
#: The default sweep's work: 2032 initial positions x 48 configurations per manifold.
DEFAULT_WORK = 2032 * 48


# The choice itself.


def test_a_quiet_two_core_machine_runs_the_default_sweep_on_two():
    assert choose_workers(DEFAULT_WORK, cpus=2, load=0.2) == (2, "load 0.2 of 2 cores")


@pytest.mark.parametrize("load", [0.6, 1.0, 1.9, 7.5])
def test_a_busy_core_keeps_one_worker(load):
    # The loaded machine: two workers took 15.1 s where one took 7.1 s.
    workers, why = choose_workers(DEFAULT_WORK, cpus=2, load=load)
    assert workers == 1 and why == f"load {load:.1f} of 2 cores"


@pytest.mark.parametrize("work", [0, 32 * 48, 484 * 48, PARALLEL_WORK - 1])
def test_a_small_run_keeps_one_worker_on_an_idle_machine(work):
    # Up to grid 26 at 48 configurations (484 x 48): a second worker's start costs more.
    assert choose_workers(work, cpus=16, load=0.0) == (1, "a small run")


def test_the_threshold_is_where_two_begin():
    assert choose_workers(PARALLEL_WORK, cpus=2, load=0.0)[0] == 2
    assert choose_workers(PARALLEL_WORK - 1, cpus=2, load=0.0)[0] == 1


def test_one_core_is_one_worker():
    assert choose_workers(10 * DEFAULT_WORK, cpus=1, load=0.0) == (1, "1 core")


def test_as_many_as_the_free_cores_the_work_and_the_chunks_allow():
    big = 100 * PARALLEL_WORK
    assert choose_workers(big, cpus=8, load=0.0)[0] == 8
    assert choose_workers(big, cpus=8, load=2.4)[0] == 6  # 5.6 free cores: 6
    assert choose_workers(big, cpus=8, load=2.6)[0] == 5
    # Each worker has at least half the threshold's work.
    assert choose_workers(2 * PARALLEL_WORK, cpus=8, load=0.0)[0] == 4
    assert choose_workers(big, cpus=8, load=0.0, chunks=3)[0] == 3
    assert choose_workers(big, cpus=8, load=0.0, chunks=1) == (1, "1 chunk")


def test_the_machine_is_asked_when_nothing_is_injected(monkeypatch):
    monkeypatch.setattr(chunked.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    monkeypatch.setattr(chunked.os, "getloadavg", lambda: (3.7, 0.0, 0.0), raising=False)
    assert choose_workers(DEFAULT_WORK) == (1, "load 3.7 of 4 cores")
    monkeypatch.setattr(chunked.os, "getloadavg", lambda: (1.3, 0.0, 0.0), raising=False)
    assert choose_workers(DEFAULT_WORK) == (3, "load 1.3 of 4 cores")


# The driver: the work it knows before running, per kind of analysis.


def _analysis(work_per_sample=None):
    return GridAnalysis(
        result_type=GridResult,
        evaluate=None,
        keys={},
        prepare=None,
        fields=None,
        work_per_sample=work_per_sample,
    )


@pytest.fixture
def asked(monkeypatch):
    """The arguments ``resolve_workers`` gives ``choose_workers``; it answers two workers."""
    calls = []

    def choose(work, *, chunks):
        calls.append((work, chunks))
        return 2, "forced"

    monkeypatch.setattr(driver, "choose_workers", choose)
    return calls


def test_auto_weighs_the_samples_by_the_analysis(asked):
    arm, settings = PlanarArm(), SweepSettings(configs=12, n_points=11)
    grid = workspace_grid(arm, 16)
    run = RunOptions(workers="auto", chunk_size=32)
    resolved, why = resolve_workers(run, _analysis(), arm, grid, settings)
    assert (resolved.workers, why) == (2, "forced")
    assert resolved.cache is None and resolved.chunk_size == 32
    # The sweep: its trajectories; the truth: and n x points locks each; --xi: sink scans.
    resolve_workers(run, _analysis(truth_work(arm, settings)), arm, grid, settings)
    resolve_workers(run, _analysis(12 + SINK_SCAN_WORK), arm, grid, settings)
    assert asked == [(172 * 12, 6), (172 * 12 * (1 + 3 * 11), 6), (172 * (12 + 400), 6)]


def test_auto_estimates_the_samples_of_a_grid_size(asked):
    arm, settings = PlanarArm(), SweepSettings()
    run = RunOptions(workers="auto", chunk_size=128)
    resolve_workers(run, _analysis(), arm, 52, settings)
    ((work, chunks),) = asked
    assert abs(work / DEFAULT_WORK - 1) < 0.1 and chunks in (16, 17)


def test_an_explicit_number_is_taken_as_given(asked):
    for workers in (1, 2, 3):
        run = RunOptions(workers=workers)
        assert resolve_workers(run, _analysis(), PlanarArm(), 52, SweepSettings()) == (run, None)
    assert asked == []


def test_auto_on_a_cluster_starts_no_local_worker(asked):
    run = RunOptions(workers="auto", scheduler="tcp://127.0.0.1:1")
    resolved, why = resolve_workers(run, _analysis(), PlanarArm(), 52, SweepSettings())
    assert (resolved.workers, resolved.local_workers, why) == (1, 1, None) and asked == []


def test_run_options_take_auto_and_refuse_other_words():
    assert RunOptions(workers="auto").workers == "auto"
    assert RunOptions(workers="auto").local_workers == 1
    with pytest.raises(ValueError, match="workers must be an integer"):
        RunOptions(workers="many")


def test_auto_in_an_unguarded_script_takes_one_worker(tmp_path):
    # Two workers would stop such a script (MissingMainGuardError): auto takes one.
    script = tmp_path / "unguarded.py"
    script.write_text(
        textwrap.dedent("""
        from fttools import PlanarArm, paper
        from fttools.analysis import driver
        from fttools.analysis.sweep import sweep

        driver.choose_workers = lambda work, chunks: (2, "forced")
        result = sweep(PlanarArm(), paper.XD, grid=6, configs=2, n_points=5, workers="auto")
        print(result.run.workers, result.run.auto)
    """)
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "1 no main guard in the script\n"


# What the summary says.


def test_a_record_says_how_many_workers_ran_and_why():
    assert RunRecord("computed", 3, 0, 1.25, workers=1).describe() == "1.2 s on 1 worker"
    record = RunRecord("resumed", 4, 1, 2.0, workers=2, auto="load 0.1 of 2 cores")
    assert record.describe(5.0) == (
        "resumed 1 of 4 chunks from the cache, 2.0 s (all legs: 5.0 s) "
        "on 2 workers (auto: load 0.1 of 2 cores)"
    )
    assert RunRecord("loaded", 0, 0, 0.1, workers=None).describe() == (
        "loaded from the cache in 0.1 s"
    )


# The command line.


@pytest.mark.parametrize("argv", [[], ["--workers", "auto"]])
def test_the_default_is_auto_and_the_summary_says_so(capsys, argv):
    status, out, err = run_cli(capsys, *TINY_SWEEP, "--quiet", *argv)
    assert status == 0, err
    headline = out.splitlines()[0]
    assert re.search(r"brute-force checks, \d+\.\d s on 1 worker \(auto: a small run\)$",
                     headline), headline  # fmt: skip


def test_an_explicit_count_is_respected(capsys):
    status, out, err = run_cli(capsys, *TINY_SWEEP, "--quiet", "--workers", "1")
    assert status == 0, err
    assert re.search(r"brute-force checks, \d+\.\d s on 1 worker$", out.splitlines()[0])


def test_auto_is_in_the_help(capsys):
    with pytest.raises(SystemExit):
        main(["truth", "--help"])
    out, _ = capsys.readouterr()
    assert "auto (the default)" in " ".join(out.split())


@pytest.mark.parametrize(
    "value, message",
    [
        ("0", "--workers must be a positive integer or auto, got 0"),
        ("-2", "--workers must be a positive integer or auto, got -2"),
        ("x", "argument --workers: must be a positive integer or auto, got 'x'"),
        ("2.5", "argument --workers: must be a positive integer or auto, got '2.5'"),
        ("Auto", "argument --workers: must be a positive integer or auto, got 'Auto'"),
    ],
)
@pytest.mark.parametrize("command", ["sweep", "truth"])
def test_a_bad_count_of_workers_is_one_line(capsys, command, value, message):
    status, out, err = run_cli(capsys, command, "--xd", *XD_ARGS, "--grid", "6", "--workers", value)
    assert_one_line_error(status, out, err, f"fttools {command}: error: {message}")
