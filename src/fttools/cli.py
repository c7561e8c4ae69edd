"""The ``fttools`` command line: answers for your own arm without writing code.

Each subcommand parses, calls the library and prints; ``--json`` writes a JSON
document to stdout (``--json PATH``: to a file, beside the printed summary) and
``--plot PATH`` the subcommand's figure of the paper (Figs. 1-4). Bad input
prints one line on stderr and exits with status 2; outputs are checked before
anything is computed. Angles on the command line and in the output are
degrees, lengths are in the units of ``--links``, rates in 1/s; joints are
numbered from 1, as in the paper.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from fttools import __version__, paper
from fttools.analysis.measures import MEASURES
from fttools.analysis.settings import CONVERGENCE_BASES, LENGTHS, REACHABILITY_TESTS, SweepSettings
from fttools.model.arm import PlanarArm
from fttools.model.law import RATE_LIMITS
from fttools.theory.motion import ControlLaw, Outcome, simulate_motion
from fttools.theory.selfmotion import bounding_boxes
from fttools.theory.sinks import DEFAULT_ZERO_BAND, sink_analysis
from fttools.theory.stability import stationary_points
from fttools.theory.stationary_manifolds import require_off_base
from fttools.util.circle import to_degrees, to_radians
from fttools.util.validation import as_angles

from .errors import MemoryLimitError

__all__ = ["main"]

#: The defaults of every option come from the library's own defaults.
_LAW = ControlLaw()
_SETTINGS = SweepSettings()
_PAPER_LINKS = paper.LINKS.tolist()
#: The sweep's settings as options: flag, field of SweepSettings, choices, help.
_SETTING_OPTIONS = (
    ("--configs", "configs", None, "configurations per self-motion manifold"),
    ("--points", "points", None, "points per nominal trajectory"),
    (
        "--reachability",
        "reachability",
        REACHABILITY_TESTS,
        "reachability test: each joint's range (joint) or the whole box B_xd (box)",
    ),
    (
        "--length",
        "length",
        LENGTHS,
        "percentage length measured along the task-space line (task) or in joint space (joint)",
    ),
    (
        "--convergence-base",
        "convergence_base",
        CONVERGENCE_BASES,
        "F measures as a percentage of the reachable portion of a trajectory (reachable) "
        "or of the whole trajectory (trajectory)",
    ),
)


#: What counts as a negative number among the arguments: argparse's own rule knows
#: only ``-1`` and ``-0.5``, so ``--xd 1 -inf`` or ``-1e-3`` read as an unknown option
#: instead of reaching the value checks (which give the NaN/inf message).
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (and exits 2)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


#: The value of ``--json`` without a path (or with ``-``): stdout.
STDOUT = "-"
#: The range of the gain and the speed cap (fttools.model.law.RATE_LIMITS), for the help texts.
_RATES = "[{:g}, {:g}]".format(*RATE_LIMITS)
#: What ``--links`` accepts, per subcommand: only ``simulate`` takes any number of links.
_ANY_LINKS = "any number of links n >= 2"
_THREE_LINKS = "exactly 3 links: this analysis is implemented for the planar 3R arm"


def _links_option(parser: argparse.ArgumentParser, which: str) -> None:
    parser.add_argument(
        "--links",
        nargs="+",
        type=float,
        default=_PAPER_LINKS,
        metavar="L",
        help=f"link lengths of the planar arm, in any length unit ({which}; "
        "default: 1 1 1, the paper's arm)",
    )


def _xd_option(parser: argparse.ArgumentParser, *, required: bool = True, extra: str = "") -> None:
    parser.add_argument(
        "--xd",
        nargs=2,
        type=float,
        required=required,
        metavar=("X", "Y"),
        help=f"desired (target) end-effector position, in the length unit of --links{extra}",
    )


def _output_options(figure: str | None) -> argparse.ArgumentParser:
    """``--json [PATH]`` (and ``--plot PATH`` for a subcommand with a figure), one definition."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--json",
        nargs="?",
        const=STDOUT,
        default=None,
        metavar="PATH",
        help="write the result as JSON: to stdout without PATH (or with -), instead of the "
        "text; to the file PATH beside the text",
    )
    if figure is not None:
        parent.add_argument("--plot", default=None, metavar="PATH", help=f"write {figure}")
    return parent


def _common_options(figure: str | None, links: str) -> argparse.ArgumentParser:
    """Options every subcommand shares: the arm, the target and the outputs."""
    parent = argparse.ArgumentParser(add_help=False, parents=[_output_options(figure)])
    _links_option(parent, links)
    _xd_option(parent)
    return parent


def _law_options(
    parser: argparse.ArgumentParser, *, gain: str | None = "", max_speed: bool = True
) -> None:
    """``--gain``, ``--max-speed`` and ``--weight``: the control law's options (eqs. 5-6, 10)."""
    if gain is not None:
        parser.add_argument(
            "--gain",
            type=float,
            default=_LAW.gain,
            metavar="K",
            help=f"gain K_e in 1/s, within {_RATES} (default {_LAW.gain:g}){gain}",
        )
    if max_speed:
        parser.add_argument(
            "--max-speed",
            type=float,
            default=None,
            metavar="V",
            help="cap on the commanded end-effector speed, in length units of --links per "
            f"second, within {_RATES} (default: none)",
        )
    parser.add_argument(
        "--weight",
        nargs="+",
        type=float,
        default=None,
        metavar="W",
        help="the diagonal of the weighting matrix W of the generalized inverse (Theorem 1): "
        "one positive, dimensionless number per joint (default: W = I, the pseudoinverse)",
    )


def _law(args) -> ControlLaw:
    """The control law of the options :func:`_law_options` added."""
    return ControlLaw(
        gain=getattr(args, "gain", _LAW.gain),
        max_speed=getattr(args, "max_speed", None),
        weight=args.weight,
    )


def _add_failed_joint(parser: argparse.ArgumentParser, text: str) -> None:
    parser.add_argument("--joint", type=int, required=True, metavar="I", help=text)


def _print_json(document, indent: int | None = 2) -> int:
    """Write ``document`` as JSON to stdout; the exit status of a finished command."""
    json.dump(document, sys.stdout, indent=indent)
    sys.stdout.write("\n")
    return 0


def _json_to_stdout(args) -> bool:
    return args.json == STDOUT


def _check_outputs(args) -> None:
    """Check ``--json``, ``--plot`` (writable, a known format) and ``--cache`` before computing."""
    json_path = None if args.json in (None, STDOUT) else args.json
    plot = getattr(args, "plot", None)
    for option, path in (("--json", json_path), ("--plot", plot)):
        if path is not None:
            _check_writable_file(option, Path(path))
    if getattr(args, "cache", None) is not None:
        _check_writable_directory("--cache", Path(args.cache))
    if plot is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    formats = plt.figure().canvas.get_supported_filetypes()
    plt.close("all")
    suffix = Path(plot).suffix.lstrip(".").lower()
    if suffix not in formats:
        raise ValueError(
            f"--plot {plot}: unknown image format {suffix!r}; "
            f"use one of {', '.join(sorted(formats))}"
        )


def _finish_outputs(args, document, *, indent: int | None = 2, figure=None, what="") -> int:
    """After the text: the JSON file, then the figure (a late failure loses nothing printed).

    ``document`` and ``figure`` are callables, so nothing is built that is not asked for.
    """
    if args.json not in (None, STDOUT):
        doc = document()
        _write_output("--json", args.json, lambda fh: json.dump(doc, fh, indent=indent), "w")
        print(f"JSON written to {args.json}")
    plot = getattr(args, "plot", None)
    if plot is not None:
        suffix = Path(plot).suffix.lstrip(".").lower()  # checked by _check_outputs
        fig = figure()
        _write_output("--plot", plot, lambda fh: fig.savefig(fh, dpi=120, format=suffix), "wb")
        if not _json_to_stdout(args):
            print(f"{what} written to {plot}")
    return 0


def _check_writable_file(option: str, path) -> None:
    """``ValueError`` naming ``option`` unless ``path`` can be written (checked by opening it)."""
    if path.is_dir():
        raise ValueError(f"{option} {path} is a directory; give a file name")
    if not path.parent.is_dir():
        raise ValueError(f"{option} {path}: the directory {path.parent} does not exist")
    existed = path.exists()
    try:
        with open(path, "ab"):  # append: an existing file keeps its contents until written
            pass
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot write there ({exc.strerror})") from None
    if not existed:
        path.unlink()


def _check_writable_directory(option: str, path) -> None:
    """``ValueError`` naming ``option`` unless files can be created in directory ``path``."""
    import tempfile

    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path} is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot write there ({exc.strerror})") from None


def _write_output(option: str, path, write, mode: str) -> None:
    """Write an output file; a failure (e.g. a full disk) names the option."""
    try:
        with open(path, mode) as fh:
            write(fh)
    except OSError as exc:
        raise ValueError(f"{option} {path}: writing failed ({exc.strerror})") from None


def _format_vector(values, fmt="{:8.3f}") -> str:
    return "[" + ", ".join(fmt.format(v) for v in values) + "]"


def _off_base(arm: PlanarArm, xd) -> np.ndarray:
    """``x_d``, refused at the base of the arm with the message ``sinks`` and ``sweep`` give.

    At the base joint 1 is free on every self-motion manifold, so the failed arm's
    rest points are not isolated: no answer there would agree with the other subcommands.
    """
    return require_off_base(arm, xd)


def _cmd_simulate(args) -> int:
    _check_outputs(args)
    arm = PlanarArm(args.links)
    if len(args.q0) != arm.n:
        raise ValueError(f"--q0 needs {arm.n} angles for a {arm.n}-link arm, got {len(args.q0)}")
    as_angles(args.q0, "--q0", degrees=True)
    _off_base(arm, args.xd)
    law = _law(args)
    q0 = to_radians(args.q0)
    budget = args.time_budget
    if budget is not None and not budget > 0:
        raise ValueError(f"--time-budget must be a positive time, got {budget:g}")
    result = simulate_motion(arm, q0, args.xd, failed=args.joint, law=law)
    within = bool(result.time_to_converge <= budget) if budget is not None else None

    reach = arm.failed_workspace(q0, args.joint) if args.joint else None

    def document():
        out = result.to_dict()
        out["outcome"] = Outcome(int(result.outcome)).name.lower()
        out["x0"] = arm.fkine(q0).tolist()
        out["time_budget"] = budget
        out["within_budget"] = within
        if reach is not None:
            center, inner, outer = reach
            out["failed_workspace"] = {
                "center": center.tolist(), "inner": float(inner), "outer": float(outer)
            }  # fmt: skip
        return out

    if _json_to_stdout(args):
        return _print_json(document())
    locked = ", ".join(f"{j} at {args.q0[j - 1]:.2f}°" for j in args.joint) or "none"
    print(f"arm: {arm.n} links {arm.links.tolist()}; locked joints: {locked}")
    print(
        f"start  q = {_format_vector(np.asarray(args.q0))} deg  x = {_format_vector(arm.fkine(q0))}"
    )
    print(
        f"final  q = {_format_vector(to_degrees(result.q_final))} deg"
        f"  x = {_format_vector(result.x_final)}"
    )
    if reach is not None and not bool(result.target_reachable):
        center, inner, outer = reach
        around = "|x|" if np.allclose(center, 0.0) else f"|x - {_format_vector(center).strip()}|"
        print(
            f"x_d is out of reach with these locked angles: the failed arm reaches only "
            f"{float(inner):.4f} <= {around} <= {float(outer):.4f}"
        )
    outcome = Outcome(int(result.outcome))
    words = {
        Outcome.CORRECT: "correct convergence: came to rest at x_d",
        Outcome.ERRONEOUS: "erroneous convergence: came to rest away from x_d",
        Outcome.NOT_CONVERGED: "no convergence within the step budget",
        Outcome.SINGULAR: "stopped at a singular configuration",
        Outcome.CYCLING: (
            f"no convergence: the arm never comes to rest, it moves periodically "
            f"(period {float(result.period):.4g})"
        ),
        Outcome.UNREACHABLE: "x_d out of reach (not simulated)",
    }[outcome]
    print(
        f"outcome: {words} (|x_d - x| = {float(result.distance):.2e}) "
        f"at t = {float(result.time):.4g} with K_e = {law.gain:g}"
    )
    if outcome == Outcome.CORRECT and float(result.slowest_eigenvalue) < 0:
        rate = -float(result.slowest_eigenvalue)
        line = (
            f"time to converge: {float(result.time_to_converge):.4g} (within "
            f"{1e-8 * arm.reach:.1e} of x_d); slowest eigenvalue at the solution "
            f"{-rate:.3g} (time constant {1 / rate:.3g})"
        )
        if budget is not None:
            line += f"; {'within' if within else 'beyond'} the time budget {budget:g}"
        print(line)
    elif budget is not None:
        print(f"not within the time budget {budget:g}: the arm does not reach x_d")
    return _finish_outputs(args, document)


def _cmd_box(args) -> int:
    _check_outputs(args)
    arm = PlanarArm(args.links)
    boxes = bounding_boxes(arm, args.xd)
    if _json_to_stdout(args):
        _print_json(boxes.to_dict())
        return _finish_outputs(args, boxes.to_dict, figure=lambda: _fig1(boxes))
    print(
        f"x_d = {args.xd}, links {arm.links.tolist()}: {len(boxes)} self-motion manifold(s);"
        " joint ranges in degrees (lo > hi wraps through 180)"
    )
    for k, box in enumerate(boxes, start=1):
        print(f"manifold {k}:")
        for j, (lo, hi) in enumerate(box.bounds_deg(), start=1):
            free = "  (unconstrained)" if box.interval(j).is_full else ""
            print(f"  joint {j}: [{lo:9.4f}, {hi:9.4f}]{free}")
    return _finish_outputs(args, boxes.to_dict, figure=lambda: _fig1(boxes), what="Fig. 1")


def _fig1(boxes):
    from .plotting import plot_reachability

    return plot_reachability(boxes)


def _cmd_stationary(args) -> int:
    _check_outputs(args)
    arm = PlanarArm(args.links)
    as_angles([args.angle], "--angle", degrees=True)
    _off_base(arm, args.xd)
    law = _law(args)
    angle = float(to_radians(args.angle))
    points = stationary_points(arm, args.xd, args.joint, angle, law)

    def document():
        return {
            "xd": list(args.xd),
            "links": arm.links.tolist(),
            "joint": args.joint,
            "angle_deg": args.angle,
            "gain": law.gain,
            "law": law.to_dict(),
            "points": [p.to_dict() for p in points],
        }

    def figure():
        # Fig. 2: the basins by brute force (a 90 x 90 grid of runs) and the traced separatrices.
        import matplotlib.pyplot as plt

        from fttools.theory.basins import basin_map, separatrices

        from .plotting import plot_phase_portrait

        bmap = basin_map(arm, args.xd, args.joint, angle, law=law, points=points)
        curves = separatrices(arm, args.xd, args.joint, angle, points=points)
        fig, ax = plt.subplots(figsize=(6.4, 6.2))
        plot_phase_portrait(bmap, curves, ax, title=f"joint {args.joint} locked at {args.angle:g}°")
        fig.tight_layout()
        return fig

    if _json_to_stdout(args):
        _print_json(document())
        return _finish_outputs(args, document, figure=figure)
    print(
        f"joint {args.joint} locked at {args.angle:g} deg, x_d = {args.xd}: "
        f"{len(points)} rest configuration(s) (eigenvalues of J_bar_i with K_e = {law.gain:g})"
    )
    for p in points:
        kind = "at x_d    " if p.at_target else "erroneous "
        ev = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in p.linearization.eigenvalues)
        print(
            f"  {kind} q = {_format_vector(to_degrees(p.q))} deg  x = {_format_vector(p.rest.x)}"
            f"  {p.stability:<10} eigenvalues {ev}"
        )
    return _finish_outputs(args, document, figure=figure, what="Fig. 2")


def _cmd_sinks(args) -> int:
    _check_outputs(args)
    arm = PlanarArm(args.links)
    result = sink_analysis(arm, args.xd, args.joint, zero_band=args.zero_band, law=_law(args))

    def figure():
        import matplotlib.pyplot as plt

        from .plotting import plot_sink_segments

        fig = plt.figure(figsize=(6.4, 5.6))
        plot_sink_segments(result, fig.add_subplot(projection="3d"))
        return fig

    if _json_to_stdout(args):
        _print_json(result.to_dict(), indent=None)  # long point lists: compact
        return _finish_outputs(args, result.to_dict, figure=figure)
    n_sink = sum(s.kind == "sink" for s in result.segments)
    print(
        f"joint {args.joint} failures, x_d = {args.xd}: {len(result.manifolds)} stationary "
        f"manifold(s), {len(result.segments)} segment(s), {n_sink} of them sinks"
    )
    if result.sink_range.is_empty:
        print("sink range: empty (no failure angle of this joint has an erroneous sink)")
    else:
        arcs = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in result.sink_range.to_degrees())
        print(f"sink range of joint {args.joint} (deg): {arcs}")
    return _finish_outputs(args, result.to_dict, indent=None, figure=figure, what="Fig. 3")


def _run_grid_analysis(args, analyse, position=None, **extra):
    """``(arm, result)`` of ``analyse`` (sweep, truth_sweep, initial_sweep) with the grid options.

    ``position`` is the fixed position (default ``--xd``); ``extra`` more keywords.
    """
    _check_outputs(args)
    arm = PlanarArm(args.links)
    settings = SweepSettings(
        **{name: getattr(args, name) for _, name, _, _ in _SETTING_OPTIONS},
        zero_band=args.zero_band,
        law=_law(args),
        time_budget=args.time_budget,
    )
    result = analyse(
        arm,
        args.xd if position is None else position,
        **extra,
        grid=args.grid,
        settings=settings,
        workers=args.workers,
        scheduler=args.scheduler,
        cache=args.cache,
        progress=not args.quiet and sys.stderr.isatty(),
    )
    return arm, result


def _timing(result) -> str:
    """What this run did, in its own time: a rerun from --cache says it loaded or resumed."""
    return result.run.describe(result.elapsed) if result.run else f"{result.elapsed:.1f} s"


def _print_means(result, names) -> None:
    """The workspace mean of each measure, for an arbitrary joint and for each joint."""
    print("  case    " + "".join(f"{m:>8}" for m in names))
    for case, means in result.means(names).items():
        label = "any" if case == "any" else f"joint {case}"
        print(f"  {label:<8}" + "".join(f"{means[m]:8.2f}" for m in names))


def _cmd_sweep(args) -> int:
    from fttools.analysis.sweep import sweep

    if args.xi is not None or args.q0 is not None:
        return _cmd_initial_sweep(args)
    if args.xd is None:
        raise ValueError(
            "sweep needs --xd (the desired position), or --xi / --q0 (the initial one)"
        )
    arm, result = _run_grid_analysis(args, sweep)

    def headline():
        return (
            f"x_d = {args.xd}, links {arm.links.tolist()}: {len(result)} initial positions "
            f"(grid {result.grid.size} x {result.grid.size}), "
            f"{int(result.configurations.sum())} configurations, "
            f"{int(result.brute_force.sum())} brute-force checks, {_timing(result)}"
        )

    return _report_sweep(args, result, headline, ("the workspace", "initial positions"),
                         "Fig. 4 panels")  # fmt: skip


def _report_sweep(args, result, headline, nouns, what) -> int:
    """A sweep's text (``headline()``, the means, the share with R100 = 100 %), JSON and maps.

    ``nouns``: what the means run over, and what the samples are.
    """

    def figure():
        from .plotting import plot_workspace_measures

        return plot_workspace_measures(result)

    if _json_to_stdout(args):
        _print_json(result.to_dict(), indent=None)
        return _finish_outputs(args, result.to_dict, figure=figure)
    print(headline())
    print(f"mean over {nouns[0]}, % (NaN-free samples):")
    _print_means(result, MEASURES)
    full = np.mean(result.measure("R100") == 100.0) * 100
    print(f"{nouns[1]} with R100 = 100 % for an arbitrary joint: {full:.1f} %")
    return _finish_outputs(args, result.to_dict, indent=None, figure=figure, what=what)


def _cmd_initial_sweep(args) -> int:
    from fttools.analysis.initial import initial_sweep

    if args.xd is not None:
        raise ValueError("give either --xd (every initial position) or --xi / --q0, not both")
    q0 = None
    if args.q0 is not None:
        as_angles(args.q0, "--q0", degrees=True)
        q0 = to_radians(args.q0)
    arm, result = _run_grid_analysis(args, initial_sweep, position=args.xi, q0=q0)

    def headline():
        start = (
            "every configuration"
            if q0 is None
            else f"q0 = {_format_vector(np.asarray(args.q0))} deg"
        )
        return (
            f"x_i = {_format_vector(result.xi)} ({start}), links {arm.links.tolist()}: "
            f"{len(result)} candidate targets x_d (grid {result.grid.size} x "
            f"{result.grid.size}), {int(result.configurations.sum())} trajectories, "
            f"{int(result.brute_force.sum())} brute-force checks, {_timing(result)}"
        )

    return _report_sweep(args, result, headline, ("the candidate targets", "candidate targets"),
                         "maps")  # fmt: skip


def _cmd_sequence(args) -> int:
    from fttools.analysis.sequence import sequence_analysis

    _check_outputs(args)
    if len(args.path) % 2:
        raise ValueError(f"--path needs pairs X Y, got {len(args.path)} numbers")
    path = np.asarray(args.path).reshape(-1, 2)
    q0 = None
    if args.q0 is not None:
        as_angles(args.q0, "--q0", degrees=True)
        q0 = to_radians(args.q0)
    arm = PlanarArm(args.links)
    settings = SweepSettings(
        **{name: getattr(args, name) for _, name, _, _ in _SETTING_OPTIONS},
        zero_band=args.zero_band,
        law=_law(args),
    )
    result = sequence_analysis(arm, path, q0=q0, settings=settings, truth=args.truth)

    def figure():
        from .plotting import plot_sequence

        return plot_sequence(result)

    if _json_to_stdout(args):
        _print_json(result.to_dict(), indent=None)
        return _finish_outputs(args, result.to_dict, figure=figure)
    points = " -> ".join(_format_vector(x).strip() for x in path)
    start = (
        "every configuration" if q0 is None else f"q0 = {_format_vector(np.asarray(args.q0))} deg"
    )
    print(
        f"task {points}, links {arm.links.tolist()}: {result.n_moves} moves from {start} of x_0 "
        f"({result.valid} of {result.configurations} configurations free of singularities), "
        f"{result.elapsed:.1f} s"
    )
    print("measures of the whole task, %:")
    names = [*MEASURES, *(result.truth or {})]
    print("  case    " + "".join(f"{m:>8}" for m in names))
    for case in result.cases:
        label = "any" if case == "any" else f"joint {case}"
        print(f"  {label:<8}" + "".join(f"{result.measure(m, case):8.2f}" for m in names))
    print(
        "per move and joint: locks out of reach of a remaining target; brute-force chains, missed:"
    )
    for j in range(result.n_moves):
        for i in range(arm.n):
            locks = int(result.moves["locks"][j, i])
            share = 100.0 * result.moves["unreachable"][j, i] / max(locks, 1)
            line = (
                f"  move {j + 1} joint {i + 1}: {share:6.2f} % out of reach, "
                f"{int(result.moves['simulated'][j, i])} simulated, "
                f"{int(result.moves['failed'][j, i])} missed"
            )
            if "truth_failed" in result.moves:
                line += f"; every lock simulated: {int(result.moves['truth_failed'][j, i])} missed"
            print(line)
    return _finish_outputs(args, result.to_dict, indent=None, figure=figure, what="figure")


def _cmd_truth(args) -> int:
    from fttools.analysis.truth import FALSE_CLAIM, FALSE_UNREACHABLE, FAMILIES, truth_sweep

    arm, result = _run_grid_analysis(args, truth_sweep)

    def figure():
        from .plotting import plot_workspace_measures

        return plot_workspace_measures(result, ("Ravg", "Favg", "Tavg"))

    if _json_to_stdout(args):
        _print_json(result.to_dict(), indent=None)
        return _finish_outputs(args, result.to_dict, figure=figure)
    timing = _timing(result)
    print(
        f"x_d = {args.xd}, links {arm.links.tolist()}: {len(result)} initial positions "
        f"(grid {result.grid.size} x {result.grid.size}), {result.simulations} simulated "
        f"locks, {timing}"
    )
    print("mean over the workspace, % (NaN-free samples); R reachable, G guaranteed, "
          "F the procedure, T the truth:")  # fmt: skip
    names = [f"{family}{suffix}" for suffix in ("100", "avg") for family in FAMILIES]
    _print_means(result, names)
    claims = len(result.findings(FALSE_CLAIM))
    unreachable = len(result.findings(FALSE_UNREACHABLE))
    print(
        f"false claims (guaranteed, but the failed arm misses x_d): {claims}; "
        f"false unreachables (R says no, the arm reaches x_d): {unreachable}"
    )
    return _finish_outputs(args, result.to_dict, indent=None, figure=figure, what="maps")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for the documentation and the tests)."""
    parser = _Parser(
        prog="fttools",
        description=(
            "Failure-tolerance analysis of redundant planar arms with undetected "
            "locked-joint failures (Goel, Maciejewski & Balakrishnan). Angles are in "
            "degrees, lengths in the unit of --links, rates in 1/s; joints are numbered "
            "from 1."
        ),
    )
    parser.add_argument("--version", action="version", version=f"fttools {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser(
        "simulate",
        parents=[_common_options(None, _ANY_LINKS)],
        help="simulate a point-to-point move after an undetected locked-joint failure",
        description=(
            "Lock the given joints at their angles in the start configuration and run "
            "the pseudoinverse point-to-point controller (eqs. 5-7) until the arm comes "
            "to rest; report where it stopped and whether it reached x_d."
        ),
    )
    p.add_argument(
        "--q0",
        nargs="+",
        type=float,
        required=True,
        metavar="DEG",
        help="start configuration, where the failure occurs: one joint angle per link, in "
        "degrees (|angle| up to ten thousand turns; give them within a turn)",
    )
    p.add_argument(
        "--joint",
        nargs="*",
        type=int,
        default=[],
        metavar="I",
        help="locked joint number(s), from 1 (default: none, the healthy arm)",
    )
    _law_options(p, gain="; it only rescales time")
    _time_budget_option(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "box",
        parents=[_common_options("Fig. 1: the manifolds and their boxes", _THREE_LINKS)],
        help="bounding boxes of the self-motion manifolds of a target (post-failure reachability)",
        description=(
            "The range of every joint over each self-motion manifold of x_d, by the "
            "extremum equations (8)-(9) of the paper: if a joint locks inside its range, "
            "x_d remains reachable."
        ),
    )
    p.set_defaults(func=_cmd_box)

    p = sub.add_parser(
        "stationary",
        parents=[
            _common_options(
                "Fig. 2: basins, separatrices and rest points in the locked slice", _THREE_LINKS
            )
        ],
        help="rest configurations of the arm with one joint locked, and their stability",
        description=(
            "All configurations at which the pseudoinverse-controlled arm with joint I "
            "locked at DEG comes to rest (Theorem 1, eqs. 14-16): the post-failure "
            "solutions at x_d and the erroneous stationary configurations, each classified "
            "as sink, saddle, source or degenerate from the eigenvalues of J_bar_i (eq. 17)."
        ),
    )
    _add_failed_joint(p, "the locked joint, numbered from 1")
    p.add_argument(
        "--angle",
        type=float,
        required=True,
        metavar="DEG",
        help="the angle at which it is locked, in degrees",
    )
    _law_options(p, gain="; it scales the eigenvalues, never their signs")
    p.set_defaults(func=_cmd_stationary)

    p = sub.add_parser(
        "sinks",
        parents=[_common_options("Fig. 3: the sink and non-sink segments", _THREE_LINKS)],
        help="stationary manifolds of a failed joint, split into sink and non-sink segments",
        description=(
            "Trace every stationary manifold of the arm with joint I failed at any angle "
            "(paper section IV-C), partition it into sink and non-sink segments by the "
            "determinant of J_bar_i with a zero band, and report the sink range: the "
            "angles of joint I at which an erroneous sink exists."
        ),
    )
    _add_failed_joint(p, "the failed joint, numbered from 1 (its angle is free)")
    _zero_band_option(p)
    _law_options(p, gain=None, max_speed=False)  # gain and cap scale J_bar_i only
    p.set_defaults(func=_cmd_sinks)

    p = sub.add_parser(
        "sweep",
        parents=[_output_options("the panels of Fig. 4")],
        help="the workspace analysis of section V: the six measures at every initial position",
        description=(
            "For the desired position x_d, evaluate every initial position of a square "
            "grid over the workspace (paper section V): the configurations on its "
            "self-motion manifolds, their nominal trajectories to x_d, where a locked "
            "joint leaves x_d reachable (the box B_xd) and where the arm also converges "
            "to it (sink ranges, brute-force checks). Prints a summary; --json writes "
            "R100, Ravg, Rsens, F100, Favg, Fsens per sample for an arbitrary joint and "
            "for each joint, --plot the panels of Fig. 4. The memory it needs is "
            "estimated first: a grid or discretisation that would not fit is refused."
        ),
    )
    _grid_run_options(p, initial=True)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "truth",
        parents=[_output_options("the maps of Ravg, Favg and Tavg")],
        help="beyond the paper: every lock at every trajectory point simulated, next to R and F",
        description=(
            "The sweep of section V, and in addition the brute-force truth: a lock of "
            "every joint at every point of every nominal trajectory, simulated until the "
            "failed arm stops (an x_d out of the failed arm's reach is decided without "
            "simulating). Prints the workspace means of the families R (reachability), "
            "G (the convergence guarantee alone), F (the section V procedure) and T (the "
            "truth), and the findings: false claims (the guarantee holds, the arm fails) "
            "and false unreachables. --json writes every measure per sample, the counts "
            "and the findings. G, F and T are shares of the whole trajectory here "
            "(--convergence-base trajectory), so that every family compares with R. "
            "Expect about n x points times the time of the sweep."
        ),
    )
    _grid_run_options(p, convergence_base="trajectory")
    p.set_defaults(func=_cmd_truth)

    p = sub.add_parser(
        "sequence",
        parents=[_output_options("the path and where along it failures break the task")],
        help="a task of several point-to-point moves: its guarantees and measures",
        description=(
            "The paper's task class: a path x_0 -> x_1 -> ... -> x_k of point-to-point "
            "moves, each executed by the controller from where the previous one arrived. A "
            "joint may lock at any point of any move; the task is completed if the failed "
            "arm reaches every remaining position in turn. Prints the six measures of the "
            "whole task (over the configurations of x_0; the guaranteed share of the "
            "task's length) and, per move and joint, which failures break it."
        ),
    )
    p.add_argument(
        "--path",
        nargs="+",
        type=float,
        required=True,
        metavar="X Y",
        help="the positions x_0 x_1 ... as pairs X Y, at least two, in the length unit of --links",
    )
    _links_option(p, _THREE_LINKS)
    p.add_argument(
        "--q0",
        nargs=3,
        type=float,
        default=None,
        metavar="DEG",
        help="the one start configuration at x_0, in degrees (default: every configuration "
        "of x_0's self-motion manifolds)",
    )
    for flag, name, choices, text in _SETTING_OPTIONS:
        default = getattr(_SETTINGS, name)
        kind = {"choices": choices} if choices else {"type": int, "metavar": "N"}
        p.add_argument(flag, default=default, help=f"{text} (default {default})", **kind)
    _zero_band_option(p)
    _law_options(p, gain="; it only rescales time and changes no measure without --time-budget")
    p.add_argument(
        "--truth",
        action="store_true",
        help="also simulate every reachable lock through the remaining moves (the task's truth T)",
    )
    p.set_defaults(func=_cmd_sequence)
    return parser


def _grid_run_options(p: argparse.ArgumentParser, *, initial: bool = False, **defaults) -> None:
    """The options of a grid analysis (sweep, truth): target, resolution, law, where to run.

    ``initial`` adds ``--xi`` and ``--q0`` (the sweep over candidate targets from one
    initial position) as the alternative to ``--xd``; ``defaults`` overrides the
    defaults of :class:`SweepSettings` fields.
    """
    if initial:
        _xd_option(p, required=False, extra="; or give --xi")
        p.add_argument(
            "--xi",
            nargs=2,
            type=float,
            default=None,
            metavar=("X", "Y"),
            help="instead of --xd: the initial position, and every grid position is a "
            "candidate x_d (the paper's analogous procedure for a given initial position)",
        )
        p.add_argument(
            "--q0",
            nargs=3,
            type=float,
            default=None,
            metavar="DEG",
            help="with or instead of --xi: the one start configuration at x_i, in degrees "
            "(default: every configuration of x_i's self-motion manifolds)",
        )
    else:
        _xd_option(p)
    _links_option(p, _THREE_LINKS)
    p.add_argument(
        "--grid",
        type=int,
        default=paper.GRID_SIZE,
        metavar="N",
        help=f"grid points per side of [-reach, reach]^2 (default {paper.GRID_SIZE}: "
        f"the paper's {paper.GRID_SAMPLES} samples for 1 1 1)",
    )
    for flag, name, choices, text in _SETTING_OPTIONS:
        default = defaults.get(name, getattr(_SETTINGS, name))
        kind = {"choices": choices} if choices else {"type": int, "metavar": "N"}
        p.add_argument(flag, default=default, help=f"{text} (default {default})", **kind)
    _zero_band_option(p)
    _law_options(p, gain="; it only rescales time and changes no measure without --time-budget")
    _time_budget_option(p)
    p.add_argument(
        "--workers", type=int, default=1, metavar="N", help="local worker processes (default 1)"
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="run on a Dask cluster at this scheduler address (needs fttools[dask])",
    )
    p.add_argument(
        "--cache",
        default=None,
        metavar="DIR",
        help="save results here, reuse them for the same parameters, resume interrupted sweeps",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _time_budget_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--time-budget",
        type=float,
        default=None,
        metavar="T",
        help="count a failed arm as converging only if it reaches x_d within T seconds (times "
        "scale as 1/K_e; default: eventually, as the paper)",
    )


def _zero_band_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--zero-band",
        type=float,
        default=DEFAULT_ZERO_BAND,
        metavar="B",
        help="half-width of the zero band of the sink test, on the dimensionless "
        f"det(J_bar_i) / |J_bar_i|_F^2, in [0, 1) (default {DEFAULT_ZERO_BAND})",
    )


#: The exit status of a command stopped by Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)

    def one_line(message, category, *_):
        # A warning (e.g. a stale result in --cache, recomputed) as one line, without
        # the source path and line that Python's default format adds.
        print(f"fttools {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            return args.func(args)
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: what was asked for has been
        # read. Point stdout at /dev/null so that flushing it at exit cannot fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryLimitError as exc:
        # Named as the options that ask for the memory, not as the library's keywords.
        named = " with ".join(f"--{k} {v}" for k, v in exc.parameters.items())
        print(f"fttools {args.command}: error: {named}: {exc.detail}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        cache = getattr(args, "cache", None)
        hint = (
            f"; run the same command again to resume from the chunks saved in {cache}"
            if cache
            else ""
        )
        print(f"fttools {args.command}: interrupted{hint}", file=sys.stderr)
        return INTERRUPTED
    except (ValueError, OSError) as exc:
        # OSError: a file that cannot be written, a cluster that cannot be reached.
        print(f"fttools {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
