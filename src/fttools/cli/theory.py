"""The subcommands on one target and one failure: ``simulate``, ``box``, ``stationary``, ``sinks``.

``simulate`` runs a point-to-point move after an undetected locked-joint failure
(section II, eqs. 5-7); ``box`` gives the bounding boxes of the self-motion
manifolds (section III, eqs. 8-9, Fig. 1); ``stationary`` the rest configurations
of the arm with one joint locked and their stability (Theorem 1, eqs. 14-17,
Fig. 2); ``sinks`` the sink and non-sink segments of the stationary manifolds of a
failed joint (section IV-C, Fig. 3).
"""

from __future__ import annotations

import numpy as np

from fttools.cli.options import (
    ANY_LINKS,
    CLASS_LINKS,
    METHODS,
    arm_of,
    arm_words,
    arrival_tol_of,
    common_options,
    control_law,
    failed_joint_option,
    law_options,
    method_option,
    shown_task_point,
    shown_xd,
    time_budget_option,
    zero_band_option,
)
from fttools.cli.output import (
    check_outputs,
    finish_outputs,
    format_vector,
    json_to_stdout,
    print_json,
)
from fttools.model.arm import CLOSED_FORM_3R, SPATIAL_CHAIN
from fttools.theory.boxes import bounding_boxes
from fttools.theory.motion import simulate_motion
from fttools.theory.options import MotionOptions
from fttools.theory.outcomes import Outcome
from fttools.theory.sinks import analyse_sinks
from fttools.theory.stability import stationary_points
from fttools.theory.stationary import rest_configurations
from fttools.theory.stationary_manifolds import require_off_base
from fttools.util.circle import to_degrees, to_radians
from fttools.util.report import counted
from fttools.util.validation import as_angles

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    """Add ``simulate``, ``box``, ``stationary`` and ``sinks`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "simulate",
        parents=[common_options(None, ANY_LINKS)],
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
        help="start configuration, where the failure occurs: one joint angle per joint, in "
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
    law_options(p, gain="; it only rescales time")
    time_budget_option(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "box",
        parents=[common_options("Fig. 1: the manifolds and their boxes", CLASS_LINKS)],
        help="bounding boxes of the self-motion manifolds of a target (post-failure reachability)",
        description=(
            "The range of every joint over each self-motion manifold of x_d, by the "
            "extremum equations (8)-(9) of the paper: if a joint locks inside its range, "
            "x_d remains reachable."
        ),
    )
    method_option(p)
    p.set_defaults(func=_cmd_box)

    p = sub.add_parser(
        "stationary",
        parents=[
            common_options(
                "Fig. 2: basins, separatrices and rest points in the locked slice", CLASS_LINKS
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
    failed_joint_option(p, "the locked joint, numbered from 1")
    p.add_argument(
        "--angle",
        type=float,
        required=True,
        metavar="DEG",
        help="the angle at which it is locked, in degrees",
    )
    law_options(p, gain="; it scales the eigenvalues, never their signs")
    method_option(p)
    p.set_defaults(func=_cmd_stationary)

    p = sub.add_parser(
        "sinks",
        parents=[common_options("Fig. 3: the sink and non-sink segments", CLASS_LINKS)],
        help="stationary manifolds of a failed joint, split into sink and non-sink segments",
        description=(
            "Trace every stationary manifold of the arm with joint I failed at any angle "
            "(paper section IV-C), partition it into sink and non-sink segments by the "
            "determinant of J_bar_i with a zero band, and report the sink range: the "
            "angles of joint I at which an erroneous sink exists."
        ),
    )
    failed_joint_option(p, "the failed joint, numbered from 1 (its angle is free)")
    zero_band_option(p)
    law_options(p, gain=None, max_speed=False)  # gain and cap scale J_bar_i only
    p.set_defaults(func=_cmd_sinks)


def _cmd_simulate(args) -> int:
    check_outputs(args)
    arm = arm_of(args)
    if len(args.q0) != arm.n:
        raise ValueError(f"--q0 needs {arm.n} angles for a {arm.n}-link arm, got {len(args.q0)}")
    as_angles(args.q0, "--q0", degrees=True)
    law = control_law(args)
    q0 = to_radians(args.q0)
    budget = args.time_budget
    if budget is not None and not budget > 0:
        raise ValueError(f"--time-budget must be a positive time, got {budget:g}")
    tolerance = arrival_tol_of(args, arm)
    result = simulate_motion(arm, q0, args.xd, failed=args.joint, law=law, arrival_tol=tolerance)
    # Why the motion stopped is read from when it entered the stop ball (xtol): with
    # another --arrival-tol the time to converge is to another ball, so the same motion
    # is timed once more to the stop's own.
    xtol = MotionOptions().resolve(arm.reach).xtol
    stop_timing = (
        result
        if tolerance == xtol
        else simulate_motion(arm, q0, args.xd, failed=args.joint, law=law, arrival_tol=xtol)
    )
    within = bool(result.time_to_converge <= budget) if budget is not None else None

    # The failed arm's workspace is an annulus for the position task; a pose has none to show.
    reach = arm.failed_workspace(q0, args.joint) if args.joint and arm.m == 2 else None

    def document():
        out = result.to_dict()
        out["outcome"] = Outcome(int(result.outcome)).name.lower()
        out["x0"] = shown_task_point(arm, arm.fkine(q0))
        if arm.task == "pose":  # a pose as the user typed it: the orientation in degrees
            out["xd"] = shown_xd(args)
            out["x_final"] = shown_task_point(arm, result.x_final)
        out["time_budget"] = budget
        # One meaning per key: "arrival_tol" relative to the reach, as in the settings of
        # sweep and truth; the ball's radius beside it.
        out["arrival_tol"] = tolerance / arm.reach
        out["arrival_radius"] = tolerance
        out["within_budget"] = within
        if reach is not None:
            center, inner, outer = reach
            out["failed_workspace"] = {
                "center": center.tolist(), "inner": float(inner), "outer": float(outer)
            }  # fmt: skip
        return out

    if json_to_stdout(args):
        return print_json(document())
    locked = ", ".join(f"{j} at {args.q0[j - 1]:.2f}°" for j in args.joint) or "none"
    # "3 links [...]" for a planar arm (as before), its name and joints for a spatial one.
    spatial = SPATIAL_CHAIN in arm.capabilities
    print(f"arm: {'' if spatial else f'{arm.n} '}{arm_words(arm)}; locked joints: {locked}")
    start_x = np.array(shown_task_point(arm, arm.fkine(q0)))
    print(f"start  q = {format_vector(np.asarray(args.q0))} deg  x = {format_vector(start_x)}")
    final_x = np.array(shown_task_point(arm, result.x_final))
    print(
        f"final  q = {format_vector(to_degrees(result.q_final))} deg"
        f"  x = {format_vector(final_x)}{_task_words(arm)}"
    )
    if reach is not None and not bool(result.target_reachable):
        center, inner, outer = reach
        around = "|x|" if np.allclose(center, 0.0) else f"|x - {format_vector(center).strip()}|"
        print(
            f"x_d is out of reach with these locked angles: the failed arm reaches only "
            f"{float(inner):.4f} <= {around} <= {float(outer):.4f}"
        )
    print(_outcome_line(arm, result, law, float(stop_timing.time_to_converge)))
    outcome = Outcome(int(result.outcome))
    if outcome == Outcome.CORRECT and float(result.slowest_eigenvalue) < 0:
        rate = -float(result.slowest_eigenvalue)
        converged = float(result.time_to_converge)
        # Stopped at rest before the error fell to the tolerance: the motion was followed
        # on to the ball, or (where it did not enter within the step budget) extrapolated.
        if bool(result.time_extrapolated):
            how = "; extrapolated past the stop along the slowest eigenvalue"
        elif converged > float(result.time):
            how = "; measured, the motion followed on past the rest stop"
        else:
            how = ""
        line = (
            f"time to converge: {converged:.4g} s (|x_d - x| <= {tolerance:.1e} from then on"
            f"{how}); slowest eigenvalue at the solution {-rate:.3g} 1/s "
            f"(time constant {1 / rate:.3g} s)"
        )
        if budget is not None:
            line += f"; {'within' if within else 'beyond'} the time budget {budget:g} s"
        print(line)
    elif budget is not None:
        print(f"not within the time budget {budget:g} s: the arm does not reach x_d")
    return finish_outputs(args, document)


def _outcome_line(arm, result, law, stop_ball_time: float) -> str:
    """How the move ended: why and when it stopped, and which end the error is measured at.

    The stop time and the final error belong to different moments when the arm stopped
    at rest: there the rest point is polished by Newton's method, so its error is far
    smaller than the error when the motion was stopped.
    """
    outcome = Outcome(int(result.outcome))
    stopped = float(result.time)
    error = f"|x_d - x| = {float(result.distance):.1e}"
    polished = f"its end polished to {error}"
    if outcome == Outcome.UNREACHABLE:
        return f"outcome: x_d out of reach (not simulated), {error} at the start"
    if outcome == Outcome.CORRECT:
        words = "correct convergence"
        if bool(result.certified):
            why, end = "inside the certified region of attraction of x_d", f"final {error}"
        elif stop_ball_time <= stopped:
            xtol = MotionOptions().resolve(arm.reach).xtol
            why, end = f"within {xtol:.1e} of x_d", error
        else:  # entered the stop ball only past the stop (or never): the rest test stopped it
            why, end = "speed below the rest test", polished
    elif outcome == Outcome.ERRONEOUS:
        words = "erroneous convergence, at rest away from x_d"
        why, end = "speed below the rest test", polished
    elif outcome == Outcome.CYCLING:
        words = (
            "no convergence: the arm never comes to rest, it moves periodically "
            f"(period {float(result.period):.4g} s)"
        )
        why, end = "the motion found periodic", error
    elif outcome == Outcome.SINGULAR:
        words, why, end = "stopped at a singular configuration", "singular", error
    else:
        words, why, end = "no convergence within the step budget", "step budget spent", error
    return f"outcome: {words}: stopped at t = {stopped:.4g} s ({why}), {end}; K_e = {law.gain:g}"


def _cmd_box(args) -> int:
    check_outputs(args)
    arm = arm_of(args)
    spatial = SPATIAL_CHAIN in arm.capabilities
    if not spatial:
        _plot_needs_3r(args, arm, "Fig. 1 (the boxes in the space of three joint angles)")
    boxes = bounding_boxes(arm, args.xd, method=METHODS[args.method])

    def document():
        out = boxes.summary_dict()
        # The target as typed (a pose's orientation in degrees), and what the arm's task is.
        out["xd"] = shown_xd(args)
        out["task"] = arm.task
        if arm.task == "pose":
            out["orientation_scale"] = arm.orientation_scale
        return out

    figure = (lambda: _fig1(boxes)) if arm.m == 2 else None
    if spatial:
        figure = lambda: _spatial_manifolds(boxes)  # noqa: E731
    if json_to_stdout(args):
        print_json(document())
        return finish_outputs(args, document, figure=figure)
    print(
        f"x_d = {shown_xd(args)}{_task_words(arm)}, {arm_words(arm)}: "
        f"{counted(len(boxes), 'self-motion manifold')}; "
        "joint ranges in degrees (lo > hi wraps through 180)"
    )
    for k, box in enumerate(boxes, start=1):
        print(f"manifold {k}:")
        for j, (lo, hi) in enumerate(box.bounds_deg(), start=1):
            free = "  (unconstrained)" if box.interval(j).is_full else ""
            print(f"  joint {j}: [{lo:9.4f}, {hi:9.4f}]{free}")
    what = "the manifolds in planes of two joints" if spatial else "Fig. 1"
    return finish_outputs(args, document, figure=figure, what=what)


def _plot_needs_3r(args, arm, what: str) -> None:
    """Refuse ``--plot`` before computing where the paper's figure has no analogue for ``arm``."""
    if getattr(args, "plot", None) is not None and arm.n != 3:
        raise ValueError(
            f"--plot: {what} is drawn for an arm of 3 joints; this arm has {arm.n} (use --json)"
        )


def _task_words(arm) -> str:
    """`` (pose x, y, phi in degrees)`` for the pose task, nothing for the position task."""
    if arm.task != "pose":
        return ""
    if arm.m == 6:
        return " (pose x, y, z and rotation vector rx, ry, rz in degrees)"
    return " (pose x, y, phi in degrees)"


def _spatial_manifolds(boxes):
    """A spatial arm's manifolds in planes of two joints (1-2, 3-4, 5-6)."""
    import matplotlib.pyplot as plt

    from fttools.plotting import plot_manifold_projections

    fig, axes = plt.subplots(1, 3, figsize=(9.6, 3.3))
    plot_manifold_projections(boxes.motion, pairs=((1, 2), (3, 4), (5, 6)), axes=axes)
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{boxes.arm.name}: the self-motion manifolds in planes of two joints")
    fig.tight_layout()
    return fig


def _fig1(boxes):
    from fttools.plotting import plot_reachability

    return plot_reachability(boxes)


def _cmd_stationary(args) -> int:
    check_outputs(args)
    arm = arm_of(args)
    _plot_needs_3r(args, arm, "Fig. 2 (the phase portrait in the plane of two free joints)")
    as_angles([args.angle], "--angle", degrees=True)
    # At the base joint 1 is free on every self-motion manifold, so the failed arm's rest
    # points are not isolated: refused with the message sinks and sweep give.
    require_off_base(arm, args.xd)
    law = control_law(args)
    angle = float(to_radians(args.angle))
    method = METHODS[args.method]
    points = stationary_points(arm, args.xd, args.joint, angle, law=law, method=method)
    # The singular ones are left out of the analysis (the law is undefined there), but a
    # user who sees the rest points vanish at, say, 180° must learn that they merged into
    # singular configurations rather than ceased to exist.
    everything = rest_configurations(arm, args.xd, args.joint, angle, singular=True, method=method)
    n_singular = len(everything) - len(points)

    def document():
        return {
            "xd": shown_xd(args),
            "task": arm.task,
            **arm.summary_dict(),
            "joint": args.joint,
            "angle_deg": args.angle,
            "gain": law.gain,
            "law": law.to_dict(),
            "points": [_point_dict(arm, p) for p in points],
            "singular_left_out": n_singular,
        }

    def figure():
        # Fig. 2: the basins by brute force (a 90 x 90 grid of runs) and the traced separatrices.
        import matplotlib.pyplot as plt

        from fttools.plotting import plot_phase_portrait
        from fttools.theory.basins import basin_map, separatrices

        bmap = basin_map(arm, args.xd, args.joint, angle, law=law, points=points)
        curves = separatrices(arm, args.xd, args.joint, angle, points=points)
        fig, ax = plt.subplots(figsize=(6.4, 6.2))
        plot_phase_portrait(bmap, curves, ax, title=f"joint {args.joint} locked at {args.angle:g}°")
        fig.tight_layout()
        return fig

    if json_to_stdout(args):
        print_json(document())
        return finish_outputs(args, document, figure=figure)
    print(
        f"joint {args.joint} locked at {args.angle:g} deg, x_d = {shown_xd(args)}"
        f"{_task_words(arm)}: "
        f"{counted(len(points), 'rest configuration')} "
        f"(eigenvalues of J_bar_i with K_e = {law.gain:g})"
    )
    for p in points:
        kind = "at x_d    " if p.at_target else "erroneous "
        ev = ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in p.linearization.eigenvalues)
        print(
            f"  {kind} q = {format_vector(to_degrees(p.q))} deg"
            f"  x = {format_vector(np.array(shown_task_point(arm, p.rest.x)))}"
            f"  {p.stability:<10} eigenvalues {ev}"
        )
    if n_singular:
        print(
            f"  and {counted(n_singular, 'singular configuration')} satisfying the rest "
            "conditions, left out: J is singular there (all links on one line), where rest "
            "points of nearby lock angles merge and the control law is undefined"
        )
    return finish_outputs(args, document, figure=figure, what="Fig. 2")


def _point_dict(arm, point) -> dict:
    """A stationary point's JSON, its ``x`` as the user reads it (orientation in degrees)."""
    out = point.to_dict()
    out["x"] = shown_task_point(arm, point.rest.x)
    return out


def _cmd_sinks(args) -> int:
    check_outputs(args)
    arm = arm_of(args)
    if CLOSED_FORM_3R not in arm.capabilities:
        return _numeric_sinks(args, arm)
    result = analyse_sinks(
        arm, args.xd, args.joint, zero_band=args.zero_band, law=control_law(args)
    )

    def figure():
        import matplotlib.pyplot as plt

        from fttools.plotting import plot_sink_segments

        fig = plt.figure(figsize=(6.4, 5.6))
        plot_sink_segments(result, fig.add_subplot(projection="3d"))
        return fig

    if json_to_stdout(args):
        print_json(result.summary_dict(), indent=None)  # long point lists: compact
        return finish_outputs(args, result.summary_dict, figure=figure)
    n_sink = sum(s.kind == "sink" for s in result.segments)
    print(
        f"joint {args.joint} failures, x_d = {args.xd}: "
        f"{counted(len(result.manifolds), 'stationary manifold')}, "
        f"{counted(len(result.segments), 'segment')}, "
        f"{'none' if n_sink == 0 else n_sink} of them {'a sink' if n_sink == 1 else 'sinks'}"
    )
    if result.sink_range.is_empty:
        print("sink range: empty (no failure angle of this joint has an erroneous sink)")
    else:
        arcs = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in result.sink_range.to_degrees())
        print(f"sink range of joint {args.joint} (deg): {arcs}")
    return finish_outputs(args, result.summary_dict, indent=None, figure=figure, what="Fig. 3")


def _numeric_sinks(args, arm) -> int:
    """``sinks`` for an arm without the closed form: the sink range by the numeric scan.

    The stationary manifolds are not traced for such an arm (the tracer is the 3R
    arm's), so there are no segments to list: ``"segments"`` is empty and
    ``"segments_traced"`` false, never a silent "no segments"; ``--plot`` is refused.
    """
    from fttools.theory.sink_scan_numeric import scan_sink_range_numeric

    if args.plot is not None:
        raise ValueError(
            f"--plot: Fig. 3 needs the stationary manifolds, traced for the planar 3R arm "
            f"only; this arm has {arm.n} joints and the {arm.task} task (its sink range is "
            "computed without them)"
        )
    # The scan classifies every rest point by its eigenvalues: no zero band to widen.
    sink_range = scan_sink_range_numeric(arm, args.xd, args.joint, law=control_law(args))
    arcs = [list(arc) for arc in sink_range.to_degrees()] if not sink_range.is_empty else []

    def document():
        return {
            "xd": shown_xd(args),
            **arm.summary_dict(),
            "task": arm.task,
            "joint": args.joint,
            "method": "numeric",
            "segments": [],
            "segments_traced": False,
            "sink_range_deg": arcs,
        }

    if json_to_stdout(args):
        print_json(document(), indent=None)
        return finish_outputs(args, document)
    print(
        f"joint {args.joint} failures, x_d = {shown_xd(args)}{_task_words(arm)}: the sink "
        "range by continuation in the lock angle (the stationary manifolds are traced for "
        "the planar 3R arm only)"
    )
    if sink_range.is_empty:
        print("sink range: empty (no failure angle of this joint has an erroneous sink)")
    else:
        text = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in arcs)
        print(f"sink range of joint {args.joint} (deg): {text}")
    return finish_outputs(args, document, indent=None)
