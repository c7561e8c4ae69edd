"""The command line's JSON documents and printed summaries: one layout, one numbering (issue 26).

Whatever a user sees, printed or in JSON, counts from 1 and gives angles in
``(-180, 180]`` degrees; a document that extends another keeps all of its keys; a
key means the same in every document.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from fttools.cli import main
from fttools.theory.sinks import DEFAULT_ZERO_BAND

#: The tapered arm of Chapter 6 and a target whose sink range of joint 1 overlaps its
#: reachable range: the sweep simulates there, so its brute-force counts are not all 0.
TAPERED = ["--links", "1", "0.7", "0.4", "--xd", "0.735", "0.735"]
SMALL_GRID = ["--grid", "6", "--configs", "2", "--points", "5", "--quiet"]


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
