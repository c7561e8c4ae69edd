"""The subcommands over many positions: ``sweep`` (``--xd`` or ``--xi``), ``truth``, ``sequence``.

``sweep`` is the workspace analysis of section V (the six measures at every
initial position of a grid, Fig. 4), or with ``--xi`` the paper's analogous
procedure for a given initial position; ``truth`` adds every lock simulated
(beyond the paper); ``sequence`` is the paper's task class, a path of
point-to-point moves.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from fttools import paper
from fttools.analysis.chunked import AUTO, PARALLEL_WORK
from fttools.analysis.grid import MIN_GRID_SIZE
from fttools.analysis.measures import MEASURES, measure_label
from fttools.cli.options import (
    CLASS_LINKS,
    DEFAULT_SETTINGS,
    PAPER_LINKS,
    SETTING_OPTIONS,
    arm_of,
    law_options,
    links_option,
    output_options,
    setting_kind,
    shown_task_point,
    shown_xd,
    sweep_settings_of,
    task_options,
    time_budget_option,
    xd_option,
    zero_band_option,
)
from fttools.cli.output import (
    check_outputs,
    finish_outputs,
    format_vector,
    json_to_stdout,
    print_json,
)
from fttools.util.circle import to_radians
from fttools.util.validation import as_angles

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    """Add ``sweep``, ``truth`` and ``sequence`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "sweep",
        parents=[output_options("the panels of Fig. 4")],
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
        parents=[output_options("the maps of Ravg, Favg and Tavg")],
        help="beyond the paper: every lock at every trajectory point simulated, next to R and F",
        description=(
            "The sweep of section V, and in addition the brute-force truth: a lock of "
            "every joint at every point of every nominal trajectory, simulated until the "
            "failed arm stops (an x_d out of the failed arm's reach is decided without "
            "simulating). Prints the workspace means of the families R (reachability), "
            "G (the convergence guarantee alone), F (the section V procedure) and T (the "
            "truth), and the findings: false claims (the procedure counts the lock, the "
            "arm fails; with --time-budget, F counts it as arriving in time and it does "
            "not) and false unreachables. --json writes every measure per sample, the counts "
            "and the findings. G, F and T are shares of the whole trajectory here "
            "(--convergence-base trajectory), so that every family compares with R. "
            "Expect about n x points times the time of the sweep."
        ),
    )
    _grid_run_options(p, convergence_base="trajectory")
    p.set_defaults(func=_cmd_truth)

    p = sub.add_parser(
        "sequence",
        parents=[output_options("the path and where along it failures break the task")],
        help="a task of several point-to-point moves: its guarantees and measures",
        description=(
            "The paper's task class: a path x_0 -> x_1 -> ... -> x_k of point-to-point "
            "moves, each executed by the controller from where the previous one arrived. A "
            "joint may lock at any point of any move; the task is completed if the failed "
            "arm reaches every remaining position in turn. Prints the six measures of the "
            "whole task (over the configurations of x_0; the guaranteed share of the "
            "task's length) and, per move and joint, which failures break it. The memory "
            "--configs and --points need is estimated first: a task that would not fit is "
            "refused."
        ),
    )
    p.add_argument(
        "--path",
        nargs="+",
        type=float,
        required=True,
        metavar="X Y",
        help="the positions x_0 x_1 ... as pairs X Y, at least two, in the length unit of "
        "--links; with --task pose the poses as triples X Y PHI_DEG (the orientation in degrees)",
    )
    links_option(p, CLASS_LINKS)
    task_options(p)
    p.add_argument(
        "--q0",
        nargs="+",
        type=float,
        default=None,
        metavar="DEG",
        help="the one start configuration at x_0, one angle per joint in degrees (default: "
        "every configuration of x_0's self-motion manifolds)",
    )
    for flag, name, choices, text in SETTING_OPTIONS:
        default = getattr(DEFAULT_SETTINGS, name)
        kind = setting_kind(choices)
        p.add_argument(flag, dest=name, default=default, help=f"{text} (default {default})", **kind)
    zero_band_option(p)
    # No --time-budget for a sequence yet (the library refuses one): say nothing of it.
    law_options(p, gain="; it only rescales time and changes no measure of a sequence")
    p.add_argument(
        "--truth",
        action="store_true",
        help="also simulate every reachable lock through the remaining moves (the task's truth T)",
    )
    p.set_defaults(func=_cmd_sequence)


def _grid_run_options(p: argparse.ArgumentParser, *, initial: bool = False, **defaults) -> None:
    """The options of a grid analysis (sweep, truth): target, resolution, law, where to run.

    ``initial`` adds ``--xi`` and ``--q0`` (the sweep over candidate targets from one
    initial position) as the alternative to ``--xd``; ``defaults`` overrides the
    defaults of :class:`SweepSettings` fields.
    """
    if initial:
        xd_option(p, required=False, extra="; or give --xi")
        p.add_argument(
            "--xi",
            nargs="+",
            type=float,
            default=None,
            metavar="X",
            help="instead of --xd: the initial position X Y (pose X Y PHI_DEG with --task "
            "pose), and every grid position is a candidate x_d (the paper's analogous "
            "procedure for a given initial position)",
        )
        p.add_argument(
            "--q0",
            nargs="+",
            type=float,
            default=None,
            metavar="DEG",
            help="with or instead of --xi: the one start configuration at x_i, one angle "
            "per joint in degrees (default: every configuration of x_i's self-motion "
            "manifolds)",
        )
    else:
        xd_option(p)
    links_option(p, CLASS_LINKS)
    task_options(p)
    p.add_argument(
        "--orientation",
        type=float,
        default=None,
        metavar="DEG",
        help="pose task: the orientation phi of every pose of the grid (initial poses, or "
        "with --xi candidate targets), in degrees (default: the PHI_DEG of --xd or --xi); "
        "part of the result's key",
    )
    p.add_argument(
        "--grid",
        type=int,
        default=paper.GRID_SIZE,
        metavar="N",
        help=f"grid points per side of [-reach, reach]^2, at least {MIN_GRID_SIZE} (default "
        f"{paper.GRID_SIZE}: "
        f"the paper's {paper.GRID_SAMPLES} samples for 1 1 1)",
    )
    for flag, name, choices, text in SETTING_OPTIONS:
        default = defaults.get(name, getattr(DEFAULT_SETTINGS, name))
        kind = setting_kind(choices)
        p.add_argument(flag, dest=name, default=default, help=f"{text} (default {default})", **kind)
    zero_band_option(p)
    law_options(p, gain="; it only rescales time and changes no measure without --time-budget")
    time_budget_option(p)
    p.add_argument(
        "--workers",
        type=_workers,
        default=AUTO,
        metavar="N",
        help="local worker processes, or auto (the default): one, unless the run is large "
        "enough for a second to pay for its start (a sweep of about "
        f"{PARALLEL_WORK} initial positions x configurations, grid 30 at the default 48; "
        "truth and --xi weigh more per position) and the 1-minute load average leaves "
        "this machine a free core for it; the summary says how many ran and why",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="run on a Dask cluster at this scheduler address (needs fttools[dask])",
    )
    p.add_argument(
        "--cache",
        type=_cache_dir,
        default=None,
        metavar="DIR",
        help="save results here, reuse them for the same parameters, resume interrupted sweeps "
        "(an empty DIR: no cache)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _workers(value: str) -> int | str:
    """``--workers N`` or ``auto``; a count below 1 is refused later, naming --workers."""
    if value == AUTO:
        return value
    try:
        return int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a positive integer or auto, got {value!r}"
        ) from None


def _cache_dir(value: str) -> str | None:
    """``--cache DIR``; an empty DIR means no cache (it would be the current directory)."""
    return value or None


def _run_grid_analysis(args, analyse, fixed="xd", check=None, **extra):
    """``(arm, result)`` of ``analyse`` (sweep, truth_sweep, initial_sweep) with the grid options.

    ``fixed`` names the option of the fixed position (``xd``, or ``xi``), read after
    :func:`arm_of` has turned its orientation into radians; ``check(arm)``, if given, runs
    then too (a check in the user's units); ``extra`` more keywords.
    """
    if args.grid < MIN_GRID_SIZE:
        # First, as a usage error: the library would only find "no samples" after the
        # analysis of x_d.
        raise ValueError(
            f"--grid must be an integer >= {MIN_GRID_SIZE}, got {args.grid} (a smaller grid "
            "size puts no point inside the workspace)"
        )
    check_outputs(args)
    if args.workers != AUTO and args.workers < 1:
        raise ValueError(f"--workers must be a positive integer or auto, got {args.workers}")
    if args.workers != AUTO and args.workers > 1 and args.scheduler is not None:
        # Said here: the library's message names its executor, which has no option.
        raise ValueError("give --workers N > 1 or --scheduler ADDR, not both")
    arm = arm_of(args)
    if check is not None:
        check(arm)
    if args.orientation is not None:
        if arm.m != 3:
            raise ValueError("--orientation applies to --task pose only")
        extra["orientation"] = math.radians(args.orientation)
    settings = sweep_settings_of(args, time_budget=args.time_budget, arrival_tol=args.arrival_tol)
    result = analyse(
        arm,
        getattr(args, fixed),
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


def _print_header(names, base: str) -> None:
    """The measures' column heads, a convergence measure over the whole trajectory marked ^w."""
    print("  case    " + "".join(f"{measure_label(m, base):>8}" for m in names))


def _print_base_note(names, base: str) -> None:
    """What ^w means, under a table that shows it (so that F never reads as two things)."""
    if base == "trajectory" and any(m[:1] != "R" for m in names):
        print("  ^w: a share of the whole trajectory, like R (without ^w, as in the sweep: "
              "a share of its reachable portion)")  # fmt: skip


def _print_means(result, names, samples: str) -> None:
    """The workspace mean of each measure per case, and how many samples each is over.

    A measure is undefined (NaN) at some samples (no valid configuration; for F100
    no configuration reachable all along): its mean is over the others, so the
    count is printed too; ``samples`` names them ("initial positions", ...).
    """
    base = result.settings.convergence_base
    _print_header(names, base)
    for case, means in result.means(names).items():
        print(f"  {_case_label(case):<8}" + "".join(f"{means[m]:8.2f}" for m in names))
    _print_base_note(names, base)
    print(f"each mean is over this many samples (of {len(result)} {samples}; nan: over none):")
    for case in result.cases:
        counts = [int(np.isfinite(result.measure(m, case)).sum()) for m in names]
        print(f"  {_case_label(case):<8}" + "".join(f"{c:8d}" for c in counts))


def _document(arm, args, result) -> dict:
    """A grid result's JSON for the user: for the pose task every orientation in degrees.

    The library's document holds radians (``xd``, the initial poses ``x``, the grid's
    ``orientation``, the findings' ``x``); the command line shows degrees, as it takes them.
    """
    out = result.to_dict()
    if arm.m == 3:
        for name in ("xd", "xi"):
            if name in out and getattr(args, name, None) is not None:
                out[name] = list(getattr(args, f"{name}_shown"))
        if "xi" in out and getattr(args, "xi", None) is None:  # from --q0 alone
            out["xi"] = shown_task_point(arm, out["xi"])
        out["x"] = [shown_task_point(arm, x) for x in result.x]
        grid = dict(out["grid"])
        grid["orientation_deg"] = math.degrees(grid.pop("orientation"))
        out["grid"] = grid
        for finding in out.get("findings", ()):
            finding["x"] = shown_task_point(arm, finding["x"])
    return out


def _pose_words(arm, result) -> str:
    """For the pose task, the grid's orientation (degrees), else nothing."""
    if arm.m == 2:
        return ""
    fixed, poses = ("d", "initial poses") if result.FIXED_NAME == "x_d" else ("i", "candidates")
    phi = math.degrees(result.grid.orientation)
    return f" (phi_{fixed} in degrees; {poses} at phi = {phi:g})"


def _case_label(case: str) -> str:
    return "any" if case == "any" else f"joint {case}"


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
            f"x_d = {shown_xd(args)}{_pose_words(arm, result)}, links {arm.links.tolist()}: "
            f"{len(result)} initial {'positions' if arm.m == 2 else 'poses'} "
            f"(grid {result.grid.size} x {result.grid.size}), "
            f"{int(result.configurations.sum())} configurations, "
            f"{int(result.brute_force.sum())} brute-force checks, {_timing(result)}"
        )

    samples = "initial positions" if arm.m == 2 else "initial poses"
    return _report_sweep(args, arm, result, headline, ("the workspace", samples),
                         "Fig. 4 panels")  # fmt: skip


def _report_sweep(args, arm, result, headline, nouns, what) -> int:
    """A sweep's text (``headline()``, the means, the share with R100 = 100 %), JSON and maps.

    ``nouns``: what the means run over, and what the samples are.
    """

    def figure():
        from fttools.plotting import plot_workspace_measures

        return plot_workspace_measures(result)

    if json_to_stdout(args):
        print_json(_document(arm, args, result), indent=None)
        return finish_outputs(args, lambda: _document(arm, args, result), figure=figure)
    print(headline())
    print(f"mean over {nouns[0]}, % (over the samples where a measure is defined):")
    _print_means(result, MEASURES, nouns[1])
    full = np.mean(result.measure("R100") == 100.0) * 100
    print(f"{nouns[1]} with R100 = 100 % for an arbitrary joint: {full:.1f} %")
    return finish_outputs(
        args, lambda: _document(arm, args, result), indent=None, figure=figure, what=what
    )


def _cmd_initial_sweep(args) -> int:
    from fttools.analysis.initial import initial_sweep

    if args.xd is not None:
        raise ValueError("give either --xd (every initial position) or --xi / --q0, not both")
    q0 = None
    if args.q0 is not None:
        n = len(PAPER_LINKS if args.links is None else args.links)
        if len(args.q0) != n:
            raise ValueError(f"--q0 needs {n} angles, one per joint, got {len(args.q0)}")
        as_angles(args.q0, "--q0", degrees=True)
        q0 = to_radians(args.q0)

    def q0_at_xi(arm):
        # Said here, in degrees: the library's message shows the radians it works in.
        if q0 is None or args.xi is None:
            return
        if arm.task_distance(np.asarray(args.xi), q0) > 1e-9 * arm.reach:
            at = np.round(shown_task_point(arm, arm.fkine(q0)), 6).tolist()
            raise ValueError(f"--q0 places the end effector at {at}, not at --xi {args.xi_shown}")

    arm, result = _run_grid_analysis(args, initial_sweep, fixed="xi", check=q0_at_xi, q0=q0)

    def headline():
        start = (
            "every configuration"
            if q0 is None
            else f"q0 = {format_vector(np.asarray(args.q0))} deg"
        )
        xi = shown_task_point(arm, result.xi)
        return (
            f"x_i = {format_vector(np.asarray(xi))}{_pose_words(arm, result)} ({start}), "
            f"links {arm.links.tolist()}: "
            f"{len(result)} candidate targets x_d (grid {result.grid.size} x "
            f"{result.grid.size}), {int(result.configurations.sum())} trajectories, "
            f"{int(result.brute_force.sum())} brute-force checks, {_timing(result)}"
        )

    nouns = ("the candidate targets", "candidate targets")
    return _report_sweep(args, arm, result, headline, nouns, "maps")


def _cmd_sequence(args) -> int:
    from fttools.analysis.sequence import analyse_sequence

    check_outputs(args)
    arm = arm_of(args)
    group = "pairs X Y" if arm.m == 2 else "triples X Y PHI_DEG (--task pose)"
    if len(args.path) % arm.m:
        raise ValueError(f"--path needs {group}, got {len(args.path)} numbers")
    shown = np.asarray(args.path, dtype=np.float64).reshape(-1, arm.m)
    path = shown.copy()
    if arm.m == 3:
        path[:, 2] = np.radians(shown[:, 2])
    q0 = None
    if args.q0 is not None:
        if len(args.q0) != arm.n:
            raise ValueError(f"--q0 needs {arm.n} angles, one per joint, got {len(args.q0)}")
        as_angles(args.q0, "--q0", degrees=True)
        q0 = to_radians(args.q0)
    settings = sweep_settings_of(args)
    result = analyse_sequence(arm, path, q0=q0, settings=settings, truth=args.truth)

    def figure():
        from fttools.plotting import plot_sequence

        return plot_sequence(result)

    def document():
        out = result.to_dict()
        if arm.m == 3:  # the poses as the user typed them: orientations in degrees
            out["path"] = shown.tolist()
            for k, move in enumerate(out.get("moves", ())):
                if isinstance(move, dict) and "from" in move:
                    move["from"], move["to"] = shown[k].tolist(), shown[k + 1].tolist()
        return out

    if json_to_stdout(args):
        print_json(document(), indent=None)
        return finish_outputs(args, document, figure=figure)
    points = " -> ".join(format_vector(x).strip() for x in shown)
    start = (
        "every configuration" if q0 is None else f"q0 = {format_vector(np.asarray(args.q0))} deg"
    )
    moves = f"{result.n_moves} move" + ("" if result.n_moves == 1 else "s")
    print(
        f"task {points}, links {arm.links.tolist()}: {moves} from {start} of x_0 "
        f"({result.valid} of {result.configurations} configurations free of singularities), "
        f"{result.elapsed:.1f} s"
    )
    print("measures of the whole task, %:")
    names = [*MEASURES, *(result.truth or {})]
    base = result.settings.convergence_base
    _print_header(names, base)
    for case in result.cases:
        values = "".join(f"{result.measure(m, case):8.2f}" for m in names)
        print(f"  {_case_label(case):<8}{values}")
    _print_base_note(names, base)
    undefined = _undefined_note(result, names)
    if undefined:
        print(undefined)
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
    return finish_outputs(args, document, indent=None, figure=figure, what="figure")


def _undefined_note(result, names) -> str:
    """What a ``nan`` in a task's table means, or ``""`` where there is none."""
    if not any(np.isnan(result.measure(m, c)) for m in names for c in result.cases):
        return ""
    if result.valid == 0:
        return "nan: undefined, no configuration of x_0 moves free of singularities"
    # Only the convergence measures over the reachable part can be undefined here.
    truth = result.truth is not None
    full = "F100 and T100 count" if truth else "F100 counts"
    part = "Favg, Fsens, Tavg and Tsens" if truth else "Favg and Fsens"
    return (
        f"nan: undefined, no configuration of x_0 qualifies: {full} only the configurations "
        f"reachable along the whole task, {part} only those with some reachable length"
    )


def _cmd_truth(args) -> int:
    from fttools.analysis.truth import FALSE_CLAIM, FALSE_UNREACHABLE, FAMILIES, truth_sweep

    arm, result = _run_grid_analysis(args, truth_sweep)

    def figure():
        from fttools.plotting import plot_workspace_measures

        return plot_workspace_measures(result, ("Ravg", "Favg", "Tavg"))

    if json_to_stdout(args):
        print_json(_document(arm, args, result), indent=None)
        return finish_outputs(args, lambda: _document(arm, args, result), figure=figure)
    timing = _timing(result)
    print(
        f"x_d = {shown_xd(args)}{_pose_words(arm, result)}, links {arm.links.tolist()}: "
        f"{len(result)} initial {'positions' if arm.m == 2 else 'poses'} "
        f"(grid {result.grid.size} x {result.grid.size}), {result.simulations} simulated "
        f"locks, {timing}"
    )
    print("mean over the workspace, % (over the samples where a measure is defined); "
          "R reachable, G guaranteed, F the procedure, T the truth:")  # fmt: skip
    names = [f"{family}{suffix}" for suffix in ("100", "avg") for family in FAMILIES]
    _print_means(result, names, "initial positions")
    claims = len(result.findings(FALSE_CLAIM))
    unreachable = len(result.findings(FALSE_UNREACHABLE))
    budget = result.settings.time_budget
    # Like with like: under a budget F and T both count arrivals within it (truth.py).
    claim = (
        "guaranteed, but the failed arm misses x_d"
        if budget is None
        else f"F counts it within {budget:g} s, but the failed arm does not reach x_d in time"
    )
    missed = ""
    if budget is not None:  # F below T: a lock F decided late that arrives in time
        missed = (
            f"; missed (F counts it late, but the failed arm reaches x_d within "
            f"{budget:g} s): {int(result.counts['missed'].sum())}"
        )
    print(
        f"false claims ({claim}): {claims}; "
        f"false unreachables (R says no, the arm reaches x_d): {unreachable}{missed}"
    )
    return finish_outputs(
        args, lambda: _document(arm, args, result), indent=None, figure=figure, what="maps"
    )
