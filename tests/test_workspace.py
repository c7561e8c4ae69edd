"""The §V workspace sweep: grid, engine, executors, result files (analysis.sweep, .driver)."""

import dataclasses
import json
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import PAPER_XD, UNEQUAL_LINKS, UNEQUAL_XD

import fttools.analysis.driver as driver
import fttools.analysis.memory as memory_module
import fttools.analysis.sweep as sweep_module
from fttools import AngleSet, ControlLaw, PlanarArm, UnreachableTargetError, paper
from fttools.analysis.chunked import RunOptions, cache_keys
from fttools.analysis.grid import workspace_grid
from fttools.analysis.measures import MEASURES
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import SweepResult, evaluate_samples, sweep
from fttools.analysis.target import TargetAnalysis
from fttools.theory.boxes import bounding_boxes
from fttools.theory.sampling import self_motion_samples
from fttools.util import store
from fttools.util.store import StaleResultWarning

COARSE = SweepSettings(configs=4, n_points=11)


@pytest.fixture(scope="module")
def paper_subset():
    """Eight samples spread over the paper's grid."""
    grid = workspace_grid(PlanarArm())
    return grid.subset(np.linspace(0, len(grid) - 1, 8).astype(int))


def fake_target(arm, xd, reachable, sinks=None):
    """A target whose ranges are set by hand (no analysis)."""
    sinks = sinks or (AngleSet.empty(),) * arm.n
    return TargetAnalysis(
        arm=arm,
        xd=np.asarray(xd, float),
        boxes=bounding_boxes(arm, xd),
        reachable=tuple(reachable),
        sink_ranges=tuple(sinks),
        zero_band=0.02,
    )


_REAL_EVALUATE = sweep_module.evaluate_samples


def _dies_on_the_second_chunk(arm, xd, x, target, settings, **kw):
    """Stands in for evaluate_samples in a worker, which it kills at a marked sample.

    The marker comes through the environment, which a spawned worker inherits.
    """
    import os

    marker = json.loads(os.environ["FTTOOLS_TEST_KILL_AT"])
    if len(x) and np.allclose(x[0], marker):
        os._exit(1)
    return _REAL_EVALUATE(arm, xd, x, target, settings, **kw)


def _interrupt_after_two_chunks(monkeypatch, arm, grid, target, chunk_size, cache):
    """A cached sweep that a Ctrl-C stops after two finished chunks."""
    done = []

    def interrupted(*args, **kw):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(1)
        return _REAL_EVALUATE(*args, **kw)

    monkeypatch.setattr(sweep_module, "evaluate_samples", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep(
            arm, PAPER_XD, grid=grid, settings=COARSE, target=target,
            chunk_size=chunk_size, cache=cache,
        )  # fmt: skip


def assert_same_measures(a, b):
    for name in MEASURES:
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-9, equal_nan=True)
    for name in ("configurations", "valid", "brute_force", "brute_force_failed"):
        np.testing.assert_array_equal(a[name], b[name])


class TestGrid:
    def test_the_paper_grid_has_2032_samples(self, unit_arm):
        grid = workspace_grid(unit_arm)
        assert (len(grid), grid.size, grid.excluded) == (2032, 52, 0)
        np.testing.assert_allclose(grid.spacing, 6 / 51, rtol=1e-15)

    def test_image_puts_samples_at_their_grid_cells(self, unit_arm):
        grid = workspace_grid(unit_arm, 12)
        image = grid.image(grid.x[:, 0])
        r, c = grid.index[5]
        assert image[c, r] == grid.x[5, 0]
        assert np.isnan(image).sum() == 12 * 12 - len(grid)

    def test_subset(self, unit_arm):
        grid = workspace_grid(unit_arm).subset([3, 7])
        assert len(grid) == 2 and grid.size == 52

    @pytest.mark.parametrize("size", [1, 2.5, True])
    def test_bad_size(self, unit_arm, size):
        with pytest.raises(ValueError, match="grid size"):
            workspace_grid(unit_arm, size)


class TestSettings:
    @pytest.mark.parametrize(
        "kw",
        [
            {"configs": 0},
            {"n_points": 1},
            {"configs": 2.0},
            {"reachability": "all"},
            {"length": "time"},
            {"convergence_base": "path"},
            {"zero_band": 1.5},
            {"empty_value": "zero"},
        ],
    )
    def test_bad_settings(self, kw):
        with pytest.raises(ValueError, match=next(iter(kw))):
            SweepSettings(**kw)


class TestTarget:
    def test_paper_box_and_sink_ranges(self, paper_target):
        bounds = np.degrees([s.intervals[0] for s in paper_target.reachable])
        # The paper's bounds to its two decimals (0.005°).
        np.testing.assert_allclose(bounds, paper.BOX_BOUNDS_DEG, atol=paper.BOX_BOUNDS_TOL_DEG)
        for j in (1, 2, 3):
            assert paper_target.overlap(j).measure < 1e-9

    def test_unequal_arm_needs_brute_force_for_joint_1(self, unequal_target):
        assert np.degrees(unequal_target.overlap(1).measure) > 30
        assert unequal_target.overlap(2).is_empty and unequal_target.overlap(3).is_empty


class TestHandCheckable:
    def test_a_sample_at_the_target_stays_inside_the_box(self, unit_arm, paper_target):
        # x_i = x_d: the nominal trajectories do not move and lie on x_d's own manifold.
        out = evaluate_samples(unit_arm, PAPER_XD, [PAPER_XD], paper_target, COARSE)
        for name in ("R100", "Ravg", "F100", "Favg"):
            np.testing.assert_allclose(out[name], 100.0, atol=1e-9)
        np.testing.assert_allclose(out["Rsens"], 0.0, atol=1e-9)
        assert out["valid"][0] == out["configurations"][0] > 0

    def test_a_sample_near_the_base_leaves_the_box(self, unit_arm, paper_target):
        # Near the base joint 2 is bent far beyond ±111.8° on every configuration,
        # so no trajectory is guaranteed all the way, for joint 2 or for any joint.
        x = np.array([[0.05, 0.05]])
        out = evaluate_samples(unit_arm, PAPER_XD, x, paper_target, COARSE)
        assert out["R100"][0, 0] == 0.0 and out["R100"][0, 2] == 0.0
        assert 0.0 < out["Ravg"][0, 0] < 100.0
        # Relative to the reachable portion, F is defined only where some is reachable.
        assert np.isnan(out["F100"][0, 0]) == (out["R100"][0, 0] == 0.0)

    def test_ranges_set_by_hand(self, unit_arm):
        # Joint 1 always reachable, joint 2 never, joint 3 on the half q3 >= 0.
        full, none, half = AngleSet.full(), AngleSet.empty(), AngleSet.arc(0.0, np.pi)
        target = fake_target(unit_arm, PAPER_XD, [full, none, half])
        settings = SweepSettings(configs=6, n_points=21)
        x = np.array([[0.4, -1.2]])
        out = evaluate_samples(unit_arm, PAPER_XD, x, target, settings)
        assert out["R100"][0, 1] == 100.0 and out["Rsens"][0, 1] == 0.0
        assert out["Ravg"][0, 2] == 0.0 and out["Ravg"][0, 0] == 0.0
        # Joint 3 by hand: the trapezoidal fraction of points with q3 in [0, π], on
        # trajectories integrated here by scipy's DOP853 on dq/ds = J⁺(q)(x_d − x_0) (not by
        # the engine), from the configurations the engine starts from.
        from scipy.integrate import solve_ivp

        s = np.linspace(0.0, 1.0, 21)
        ok = []
        for q0 in np.concatenate(self_motion_samples(unit_arm, x[0], 6)):
            d = PAPER_XD - unit_arm.fkine(q0)
            path = solve_ivp(lambda _, q, d=d: np.linalg.pinv(unit_arm.jacob(q)) @ d, (0, 1), q0,
                             method="DOP853", t_eval=s, rtol=1e-12, atol=1e-12).y.T  # fmt: skip
            q3 = np.angle(np.exp(1j * path[:, 2]))
            ok.append((q3 >= -1e-9) & (q3 <= np.pi + 1e-9))  # the arc [0, π], edges included
        w = np.r_[0.5, np.ones(19), 0.5] / 20
        # One point flipping would move Ravg by ≥ 100 · 0.5/20/6 ≈ 0.4 pp; round-off is ~1e-13.
        np.testing.assert_allclose(out["Ravg"][0, 3], 100 * np.mean(np.array(ok) @ w), atol=1e-9)
        # No sinks anywhere: convergence equals reachability, with no simulation. Relative
        # to the reachable portion F is then 100 % (Fsens 0) wherever it is defined...
        assert out["brute_force"].sum() == 0
        defined = out["Ravg"] > 0
        np.testing.assert_array_equal(np.isnan(out["Favg"]), ~defined)
        np.testing.assert_allclose(out["Favg"][defined], 100.0, atol=1e-9)
        np.testing.assert_allclose(out["Fsens"][defined], 0.0, atol=1e-9)
        # ... and relative to the whole trajectory it equals R.
        whole = SweepSettings(configs=6, n_points=21, convergence_base="trajectory")
        out = evaluate_samples(unit_arm, PAPER_XD, x, target, whole)
        for r, f in (("R100", "F100"), ("Ravg", "Favg"), ("Rsens", "Fsens")):
            np.testing.assert_array_equal(out[r], out[f])

    def test_box_reading_is_never_more_generous(self, unit_arm, paper_target, paper_subset):
        joint = evaluate_samples(unit_arm, PAPER_XD, paper_subset.x, paper_target, COARSE)
        box_settings = SweepSettings(configs=4, n_points=11, reachability="box")
        box = evaluate_samples(unit_arm, PAPER_XD, paper_subset.x, paper_target, box_settings)
        assert np.all(box["Ravg"] <= joint["Ravg"] + 1e-9)
        # One manifold for x_d: B_xd is the product of the joint ranges, so "every joint in its
        # range" is "inside the box" and all six arbitrary-joint measures coincide (the
        # reproduction notes say so), bit for bit: the same point flags feed both.
        for name in MEASURES:
            np.testing.assert_array_equal(box[name][:, 0], joint[name][:, 0], err_msg=name)


class TestGainInvariance:
    # The engine against the independent reference: tests/test_reference.py.
    def test_gain_and_speed_limit_do_not_change_the_measures(self, unequal_target):
        arm = PlanarArm(UNEQUAL_LINKS)
        x = workspace_grid(arm).x[[700, 1450]]
        base = evaluate_samples(
            arm, UNEQUAL_XD, x, unequal_target, SweepSettings(configs=3, n_points=7)
        )
        law = ControlLaw(gain=5.0, max_speed=0.3)
        other = evaluate_samples(
            arm, UNEQUAL_XD, x, unequal_target, SweepSettings(configs=3, n_points=7, law=law)
        )
        assert_same_measures(base, other)


class TestSweep:
    def test_executors_give_the_serial_result(self, unit_arm, paper_target, paper_subset):
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target, chunk_size=3)
        serial = sweep(unit_arm, PAPER_XD, **kw)
        pooled = sweep(unit_arm, PAPER_XD, workers=2, **kw)
        one_chunk = sweep(unit_arm, PAPER_XD, **(kw | {"chunk_size": 100}))
        for name in MEASURES:
            for case in serial.cases:
                np.testing.assert_array_equal(
                    one_chunk.measure(name, case), serial.measure(name, case)
                )
        with ThreadPoolExecutor(2) as pool:
            threaded = sweep(unit_arm, PAPER_XD, executor=pool, **kw)
        for other in (pooled, threaded):
            assert other.key == serial.key
            for name in MEASURES:
                np.testing.assert_array_equal(
                    other.measures[name]["any"], serial.measures[name]["any"]
                )

    def test_progress_bar_on_stderr(self, unit_arm, paper_target, paper_subset, capsys):
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target, chunk_size=4)
        sweep(unit_arm, PAPER_XD, progress=True, **kw)
        assert "2/2" in capsys.readouterr().err
        sweep(unit_arm, PAPER_XD, **kw)
        assert capsys.readouterr().err == ""

    def test_undefined_measures_are_null_in_json(self, unit_arm, paper_target, paper_subset):
        result = sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target)
        doc = json.loads(json.dumps(result.to_dict()))
        for name in MEASURES:
            for case in result.cases:
                values = np.array(result.measure(name, case))
                nulls = [v is None for v in doc["measures"][name][case]]
                assert nulls == np.isnan(values).tolist()
        assert any(v is None for v in doc["measures"]["F100"]["any"])  # F100 where R100 = 0

    def test_dask_cluster_gives_the_serial_result(self, unit_arm, paper_target, paper_subset):
        distributed = pytest.importorskip("distributed")
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target, chunk_size=3)
        serial = sweep(unit_arm, PAPER_XD, **kw)
        # dashboard_address=":0": any free port, as another test may run a cluster at once
        # (make test runs on every core).
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster:
            dask = sweep(unit_arm, PAPER_XD, scheduler=cluster.scheduler_address, **kw)
        for name in MEASURES:
            for case in serial.cases:
                np.testing.assert_array_equal(
                    dask.measures[name][case], serial.measures[name][case]
                )

    def test_run_options_as_an_object_or_as_keywords(
        self, unit_arm, paper_target, paper_subset, tmp_path
    ):
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target)
        flat = sweep(unit_arm, PAPER_XD, chunk_size=3, cache=tmp_path, **kw)
        boxed = sweep(unit_arm, PAPER_XD, run=RunOptions(chunk_size=3, cache=tmp_path), **kw)
        assert boxed.key == flat.key and boxed.run.source == "loaded"
        with pytest.raises(ValueError, match=r"either run or its fields, not both \(cache\)"):
            sweep(unit_arm, PAPER_XD, run=RunOptions(), cache=tmp_path, **kw)
        with pytest.raises(TypeError, match="run must be a RunOptions"):
            sweep(unit_arm, PAPER_XD, run={"workers": 2}, **kw)

    def test_the_target_is_checked_once_not_per_chunk(
        self, unit_arm, paper_target, paper_subset, monkeypatch
    ):
        calls, real = [], TargetAnalysis.check_matches

        def counted(self, *args, **kw):
            calls.append(1)
            return real(self, *args, **kw)

        monkeypatch.setattr(TargetAnalysis, "check_matches", counted)
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target, chunk_size=3)
        assert sweep(unit_arm, PAPER_XD, **kw).run.chunks == 3
        assert len(calls) == 1

    def test_result_matches_evaluate_samples(self, unit_arm, paper_target, paper_subset):
        result = sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target)
        direct = evaluate_samples(unit_arm, PAPER_XD, paper_subset.x, paper_target, COARSE)
        for name in MEASURES:
            for j, case in enumerate(result.cases):
                np.testing.assert_array_equal(result.measure(name, case), direct[name][:, j])
        d = result.to_dict()
        assert set(d["measures"]) == set(MEASURES)
        assert set(d["measures"]["R100"]) == {"any", "1", "2", "3"}
        assert d["samples"] == len(d["x"]) == len(d["measures"]["Fsens"]["2"]) == 8

    @pytest.mark.parametrize(
        "kw, match",
        [
            ({"workers": 0}, "workers"),
            ({"chunk_size": 0}, "chunk_size"),
            ({"workers": 2, "scheduler": "tcp://localhost:1"}, "choose one"),
            ({"configs": 0}, "configs"),
            ({"settings": COARSE, "configs": 3}, "either settings"),
        ],
    )
    def test_bad_parameters(self, unit_arm, paper_subset, kw, match):
        with pytest.raises(ValueError, match=match):
            sweep(unit_arm, PAPER_XD, grid=paper_subset, **kw)

    def test_bad_arm_and_target(self, unit_arm, paper_target, paper_subset):
        with pytest.raises(UnreachableTargetError):
            sweep(unit_arm, [3.5, 0.0], grid=paper_subset)
        with pytest.raises(ValueError, match="one degree of redundancy"):
            sweep(PlanarArm([1, 1, 1, 1]), PAPER_XD)
        with pytest.raises(ValueError, match="another arm"):
            sweep(unit_arm, [1.0, 1.5], grid=paper_subset, target=paper_target)
        weighted = dataclasses.replace(paper_target, law=ControlLaw(weight=[1.0, 2.0, 2.0]))
        with pytest.raises(ValueError, match="weight W"):
            sweep(unit_arm, PAPER_XD, grid=paper_subset, target=weighted)


class TestResultFiles:
    @pytest.fixture
    def run(self, unit_arm, paper_target, paper_subset, tmp_path):
        calls = []
        real = sweep_module.evaluate_samples

        def counted(*args, **kw):
            calls.append(len(args[2]))
            return real(*args, **kw)

        def run(monkeypatch, **kw):
            monkeypatch.setattr(sweep_module, "evaluate_samples", counted)
            return sweep(
                unit_arm,
                PAPER_XD,
                grid=paper_subset,
                settings=COARSE,
                target=paper_target,
                chunk_size=3,
                cache=tmp_path,
                **kw,
            )

        run.calls = calls
        return run

    def test_saved_results_reload_identically(self, run, monkeypatch, tmp_path):
        first = run(monkeypatch)
        loaded = SweepResult.load(next(tmp_path.glob("sweep-*.npz")))
        # JSON turns the target's tuples into lists; compare it through JSON too.
        assert loaded.to_dict() == first.to_dict() | {
            "xd_analysis": json.loads(json.dumps(first.to_dict()["xd_analysis"]))
        }
        # The file keeps the analysis of x_d itself, not only its summary.
        assert loaded.target.sink_ranges == first.target.sink_ranges
        assert loaded.settings.to_dict() == first.settings.to_dict()
        assert loaded.version == first.version

    def test_same_parameters_are_not_recomputed(self, run, monkeypatch):
        first = run(monkeypatch)
        n = len(run.calls)
        again = run(monkeypatch)
        assert len(run.calls) == n == 3
        assert again.to_dict()["measures"] == first.to_dict()["measures"]

    def test_interrupted_sweep_resumes_from_finished_chunks(
        self, run, monkeypatch, unit_arm, paper_target, paper_subset, tmp_path
    ):
        _interrupt_after_two_chunks(monkeypatch, unit_arm, paper_subset, paper_target, 3, tmp_path)
        assert len(list(tmp_path.glob("*.chunks/chunk-*.npz"))) == 2
        assert not list(tmp_path.rglob("*.tmp"))
        resumed = run(monkeypatch)
        assert run.calls == [2]  # only the last chunk (samples 6, 7) was left
        fresh = sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target)
        assert resumed.to_dict()["measures"] == fresh.to_dict()["measures"]
        assert not list(tmp_path.glob("*.chunks"))

    def test_killed_worker_sweep_resumes(
        self, run, monkeypatch, unit_arm, paper_target, paper_subset, tmp_path
    ):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        # The stand-in travels to the worker by reference (this test module); a spawned
        # worker is clean (no fork of this process's threads) and dies at chunk 2.
        monkeypatch.setenv("FTTOOLS_TEST_KILL_AT", json.dumps(paper_subset.x[3].tolist()))
        monkeypatch.setattr(sweep_module, "evaluate_samples", _dies_on_the_second_chunk)
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        with pool, pytest.raises(BrokenProcessPool) as exc:
            sweep(
                unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target,
                chunk_size=3, cache=tmp_path, executor=pool,
            )  # fmt: skip
        assert any("run the same sweep again to resume" in note for note in exc.value.__notes__)
        assert len(list(tmp_path.glob("*.chunks/chunk-*.npz"))) == 1
        resumed = run(monkeypatch)
        assert run.calls == [3, 2]  # chunks 2 and 3 were left
        fresh = sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target)
        assert resumed.to_dict()["measures"] == fresh.to_dict()["measures"]

    @pytest.mark.parametrize("damage", ["corrupt", "foreign", "stale"])
    def test_damaged_result_is_recomputed_with_a_warning(self, run, monkeypatch, tmp_path, damage):
        first = run(monkeypatch)
        path = next(tmp_path.glob("sweep-*.npz"))
        if damage == "corrupt":
            path.write_bytes(path.read_bytes()[:200])
        elif damage == "foreign":
            np.savez(path, data=np.arange(3))
        else:
            _, meta, arrays = store.read_arrays(path)
            store.save_arrays(path, "0" * 64, arrays, meta)
        with pytest.warns(StaleResultWarning):
            again = run(monkeypatch)
        assert len(run.calls) == 6
        assert again.to_dict()["measures"] == first.to_dict()["measures"]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            run(monkeypatch)  # the recomputed file is good again

    def test_a_result_of_another_version_is_recomputed(self, run, monkeypatch):
        import fttools

        first = run(monkeypatch)
        monkeypatch.setattr(fttools, "__version__", "0.0.0-other")
        with pytest.warns(StaleResultWarning, match="another fttools version"):
            again = run(monkeypatch)
        assert len(run.calls) == 6 and again.version == "0.0.0-other"
        assert again.to_dict()["measures"] == first.to_dict()["measures"]

    def test_a_result_of_other_code_is_recomputed(self, run, monkeypatch):
        first = run(monkeypatch)
        monkeypatch.setattr("fttools.util.store.code_digest", lambda: "0" * 64)  # the code changed
        with pytest.warns(StaleResultWarning, match="or code"):
            again = run(monkeypatch)
        assert len(run.calls) == 6
        assert again.parameters["code"] == "0" * 64 != first.parameters["code"]

    def test_resume_with_another_chunk_size(
        self, run, monkeypatch, unit_arm, paper_target, paper_subset, tmp_path
    ):
        _interrupt_after_two_chunks(monkeypatch, unit_arm, paper_subset, paper_target, 2, tmp_path)
        # The fixture resumes with chunks of 3: the saved chunks of 2 hold other samples.
        with pytest.warns(StaleResultWarning):
            resumed = run(monkeypatch)
        assert run.calls == [3, 3, 2]
        fresh = sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=paper_target)
        assert resumed.to_dict()["measures"] == fresh.to_dict()["measures"]

    def test_a_target_passed_in_is_part_of_the_key(
        self, run, monkeypatch, unit_arm, paper_target, paper_subset, tmp_path
    ):
        first = run(monkeypatch)
        generous = dataclasses.replace(paper_target, reachable=(AngleSet.full(),) * 3)
        other = sweep(
            unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, target=generous,
            chunk_size=3, cache=tmp_path,
        )  # fmt: skip
        assert other.key != first.key
        np.testing.assert_allclose(other.measure("Ravg"), 100.0)
        assert run(monkeypatch).to_dict()["measures"] == first.to_dict()["measures"]

    def test_cache_must_be_a_directory(self, unit_arm, paper_subset, tmp_path):
        (tmp_path / "f").write_text("")
        with pytest.raises(ValueError, match="directory"):
            sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, cache=tmp_path / "f")

    def test_damaged_chunk_is_recomputed(
        self, run, monkeypatch, tmp_path, unit_arm, paper_subset, paper_target
    ):
        params = sweep_module.sweep_parameters(
            unit_arm, PAPER_XD, paper_subset, COARSE, paper_target
        )
        name, _ = cache_keys(params)
        chunk = tmp_path / f"sweep-{name[:16]}.chunks" / "chunk-00001.npz"
        chunk.parent.mkdir()
        chunk.write_bytes(b"not a zip file")
        with pytest.warns(StaleResultWarning, match="corrupt"):
            run(monkeypatch)
        assert len(run.calls) == 3

    def test_a_failed_write_leaves_the_old_file(self, tmp_path, monkeypatch):
        path = tmp_path / "r.npz"
        store.save_arrays(path, "k1", {"a": np.arange(3)}, {})

        def broken(*args, **kw):
            raise OSError("disk full")

        monkeypatch.setattr(np, "savez_compressed", broken)
        with pytest.raises(OSError, match="disk full"):
            store.save_arrays(path, "k2", {"a": np.arange(4)}, {})
        key, _, arrays = store.read_arrays(path)
        assert key == "k1" and arrays["a"].tolist() == [0, 1, 2]
        assert list(tmp_path.iterdir()) == [path]

    def test_result_files_get_the_usual_permissions(self, tmp_path):
        import os

        umask = os.umask(0o022)
        try:
            store.save_arrays(tmp_path / "r.npz", "k", {"a": np.arange(2)}, {})
        finally:
            os.umask(umask)
        assert (tmp_path / "r.npz").stat().st_mode & 0o777 == 0o644

    def test_load_refuses_other_files(self, tmp_path):
        path = tmp_path / "x.npz"
        np.savez(path, a=np.arange(2))
        with pytest.raises(ValueError, match="not an fttools result"):
            SweepResult.load(path)


class TestUserFacingChecks:
    """Issue 15: what a user meets first — argument types, memory, provenance, progress."""

    @pytest.mark.parametrize(
        "kw, match",
        [({"settings": "x"}, "settings must be a SweepSettings"), ({"target": "x"}, "target")],
    )
    def test_arguments_of_the_wrong_type(self, unit_arm, paper_subset, kw, match):
        with pytest.raises(TypeError, match=match):
            sweep(unit_arm, PAPER_XD, grid=paper_subset, **kw)

    @pytest.mark.parametrize(
        "kw, parameters",
        [
            ({"grid": 100_000}, {"grid": 100_000}),
            ({"configs": 10**8}, {"configs": 10**8, "n_points": 51}),
        ],
    )
    def test_a_sweep_too_large_for_memory_fails_before_computing(
        self, unit_arm, monkeypatch, kw, parameters
    ):
        from fttools.errors import MemoryLimitError

        def never(*args, **kwargs):
            raise AssertionError("computed before the memory check")

        monkeypatch.setattr(driver, "workspace_grid", never)
        monkeypatch.setattr(sweep_module, "analyse_target", never)
        with pytest.raises(MemoryLimitError, match="would need about") as exc:
            sweep(unit_arm, PAPER_XD, **kw)
        assert exc.value.parameters == parameters
        assert isinstance(exc.value, ValueError)

    def test_the_memory_estimate(self, unit_arm, monkeypatch):
        from fttools.errors import MemoryLimitError

        settings = SweepSettings()
        paper_case = memory_module.memory_estimate(unit_arm, paper.GRID_SIZE, settings)
        # The paper's sweep is far inside any machine's budget; its chunks dominate.
        assert paper_case.total < 1e9 and paper_case.chunks > paper_case.grid
        assert paper_case.samples >= paper.GRID_SAMPLES
        # Linear in what it counts: the grid's square, the trajectories' points, the workers.
        assert memory_module.memory_estimate(unit_arm, 104, settings).grid == 4 * paper_case.grid
        finer = memory_module.memory_estimate(unit_arm, 52, SweepSettings(configs=96, n_points=51))
        assert finer.chunks == 2 * paper_case.chunks
        pooled = memory_module.memory_estimate(unit_arm, 52, settings, workers=2)
        assert pooled.chunks == 2 * paper_case.chunks
        grid = workspace_grid(unit_arm).subset([0, 1])
        assert memory_module.memory_estimate(unit_arm, grid, settings).grid == 0
        # Against a budget: refused above it, passed below it.
        monkeypatch.setattr(memory_module, "memory_budget", lambda: (paper_case.total - 1, 10**12))
        with pytest.raises(MemoryLimitError, match="configs=48 and n_points=51"):
            memory_module.check_memory(unit_arm, paper.GRID_SIZE, settings)
        monkeypatch.setattr(memory_module, "memory_budget", lambda: (paper_case.total, 10**12))
        assert memory_module.check_memory(unit_arm, paper.GRID_SIZE, settings) == paper_case

    def test_the_memory_budget_is_a_share_of_this_machine(self):
        budget = memory_module.memory_budget()
        assert budget is not None  # Linux: sysconf gives the physical memory
        limit, memory = budget
        assert limit == int(memory_module.MEMORY_FRACTION * memory) and memory > 2**28

    def test_the_run_record_says_computed_loaded_or_resumed(
        self, unit_arm, paper_target, paper_subset, monkeypatch, tmp_path
    ):
        kw = dict(grid=paper_subset, settings=COARSE, target=paper_target, chunk_size=3)
        computed = sweep(unit_arm, PAPER_XD, cache=tmp_path, **kw)
        assert computed.run.source == "computed"
        assert (computed.run.chunks, computed.run.reused_chunks) == (3, 0)
        loaded = sweep(unit_arm, PAPER_XD, cache=tmp_path, **kw)
        assert loaded.run.source == "loaded" and loaded.elapsed == computed.elapsed
        assert loaded.run.describe(loaded.elapsed).startswith("loaded from the cache in ")
        other = tmp_path / "other"
        _interrupt_after_two_chunks(monkeypatch, unit_arm, paper_subset, paper_target, 3, other)
        monkeypatch.setattr(sweep_module, "evaluate_samples", _REAL_EVALUATE)
        resumed = sweep(unit_arm, PAPER_XD, cache=other, **kw)
        assert (resumed.run.source, resumed.run.chunks, resumed.run.reused_chunks) == (
            "resumed", 3, 2,
        )  # fmt: skip
        assert resumed.run.describe().startswith("resumed 2 of 3 chunks from the cache, ")
        assert sweep(unit_arm, PAPER_XD, **kw).run.source == "computed"  # no cache at all

    def test_the_target_analysis_is_a_step_of_the_progress_bar(
        self, unit_arm, paper_target, paper_subset, monkeypatch, capsys
    ):
        monkeypatch.setattr(sweep_module, "analyse_target", lambda *args, **kw: paper_target)
        sweep(unit_arm, PAPER_XD, grid=paper_subset, settings=COARSE, chunk_size=4, progress=True)
        err = capsys.readouterr().err
        assert "sweep: analysing x_d" in err and "0/3" in err and "3/3" in err


_UNGUARDED = """
from fttools import PlanarArm, paper
from fttools.analysis.sweep import sweep

result = sweep(PlanarArm(), paper.XD, grid=6, configs=2, n_points=5, workers=2)
print("done", len(result))
"""


def test_a_script_without_the_main_guard_gets_one_clear_message(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "unguarded.py"
    script.write_text(_UNGUARDED)
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.count("MissingMainGuardError:") == 1
    assert f"{script}, line 5:" in proc.stderr and 'if __name__ == "__main__":' in proc.stderr
    # Refused before any worker started: no worker's traceback, no broken pool.
    assert "bootstrapping" not in proc.stderr and "BrokenProcessPool" not in proc.stderr
    assert proc.stderr.count("Traceback") == 1


def test_a_guarded_script_runs_on_workers(tmp_path):
    import subprocess
    import sys

    body = "\n".join("    " + line for line in _UNGUARDED.strip().splitlines()[3:])
    script = tmp_path / "guarded.py"
    script.write_text(_UNGUARDED.split("result =")[0] + 'if __name__ == "__main__":\n' + body)
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("done ")


def test_a_guarded_script_edited_while_it_runs_is_not_refused(tmp_path):
    """The guard check reads the script from disk: if it changed since it started, the
    running line may fall into a definition, which says nothing about the guard."""
    import subprocess
    import sys

    script = tmp_path / "edited.py"
    script.write_text(
        "import pathlib\n"
        "from fttools import PlanarArm, paper\n"
        "from fttools.analysis.sweep import sweep\n"
        "def main():\n"
        "    pathlib.Path(__file__).write_text('def main():\\n' + '    pass\\n' * 40)\n"
        "    result = sweep(PlanarArm(), paper.XD, grid=6, configs=2, n_points=5, workers=2)\n"
        "    print('done', len(result))\n"
        "if __name__ == '__main__':\n"
        "    main()\n"
    )
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("done ")
