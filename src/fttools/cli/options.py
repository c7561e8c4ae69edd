"""The command line's shared options: the parser class, the arm, the target, the law, the outputs.

Every subcommand of ``fttools`` builds its options from these, so that one option
reads and is checked the same everywhere: ``--links``, ``--xd``, ``--json [PATH]``
and ``--plot PATH`` (the figures of the paper, Figs. 1-4), the control law of
eqs. (5)-(6) and (10) (``--gain``, ``--max-speed``, ``--weight``), the sweep's
settings of section V, ``--zero-band`` of the sink test (section IV-C) and
``--time-budget`` with its ``--arrival-tol``. The defaults come from the library's
own defaults.
"""

from __future__ import annotations

import argparse
import math
import re

from fttools import paper
from fttools.analysis.settings import CONVERGENCE_BASES, LENGTHS, REACHABILITY_TESTS, SweepSettings
from fttools.model.arm import PlanarArm
from fttools.model.law import RATE_LIMITS, ControlLaw
from fttools.theory.sinks import DEFAULT_ZERO_BAND
from fttools.util.circle import to_degrees

__all__ = [
    "OPTION_OF_KEYWORD",
    "Parser",
    "arm_of",
    "arm_words",
    "arrival_tol_of",
    "common_options",
    "control_law",
    "failed_joint_option",
    "law_options",
    "links_option",
    "method_option",
    "option_message",
    "output_options",
    "setting_kind",
    "shown_task_point",
    "shown_xd",
    "spatial_options",
    "sweep_settings_of",
    "task_options",
    "time_budget_option",
    "xd_option",
    "zero_band_option",
]

#: The defaults of every option come from the library's own defaults.
DEFAULT_LAW = ControlLaw()
DEFAULT_SETTINGS = SweepSettings()
PAPER_LINKS = paper.LINKS.tolist()

#: The sweep's settings as options: flag, field of SweepSettings (the dest), choices (or
#: ``float`` for a number; else an integer), help.
SETTING_OPTIONS = (
    ("--configs", "configs", None, "configurations per self-motion manifold"),
    ("--points", "n_points", None, "points per nominal trajectory"),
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
    (
        "--sample-phase",
        "sample_phase",
        float,
        "where the configurations of a self-motion manifold start, in sample spacings, in "
        "[0, 1); 0 starts a manifold over an arc of q1 on its joint-1 extremum (q3 = 0 or "
        "180 deg), 0.5 halfway between samples",
    ),
)


#: The library's keywords (as they begin its error messages) and the options that set
#: them, without the leading ``--``: an error names what the user typed.
OPTION_OF_KEYWORD = {
    "n_points": "points",
    "configs": "configs",
    "zero_band": "zero-band",
    "max_speed": "max-speed",
    "time_budget": "time-budget",
    "arrival_tol": "arrival-tol",
    "sample_phase": "sample-phase",
    "W": "weight",
    "q0": "q0",
    "workers": "workers",
    "x": "xd",
    "x_d": "xd",
    "x_i": "xi",
    "orientation": "orientation",
    "path": "path",
    "grid": "grid",
}


def option_message(message: str) -> str:
    """``message`` with a leading library keyword (``zero_band must be ...``) named as its option.

    Parameters
    ----------
    message : str
        A library error's message.

    Returns
    -------
    str
        ``--zero-band must be ...``; a message that begins otherwise is returned as is.
    """
    keyword, space, rest = message.partition(" ")
    if space and keyword in OPTION_OF_KEYWORD:
        return f"--{OPTION_OF_KEYWORD[keyword]} {rest}"
    return message


def setting_kind(choices) -> dict:
    """The ``add_argument`` keywords of a :data:`SETTING_OPTIONS` entry's choices."""
    if choices is float:
        return {"type": float, "metavar": "F"}
    return {"choices": choices} if choices else {"type": int, "metavar": "N"}


def sweep_settings_of(args, **extra) -> SweepSettings:
    """The :class:`SweepSettings` of the parsed options; a bad value named as its option."""
    try:
        return SweepSettings(
            **{name: getattr(args, name) for _, name, _, _ in SETTING_OPTIONS},
            zero_band=args.zero_band,
            law=control_law(args),
            **extra,
        )
    except ValueError as exc:
        raise ValueError(option_message(str(exc))) from None


#: What counts as a negative number among the arguments: argparse's own rule knows
#: only ``-1`` and ``-0.5``, so ``--xd 1 -inf`` or ``-1e-3`` read as an unknown option
#: instead of reaching the value checks (which give the NaN/inf message).
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
)


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (and exits 2)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


#: The value of ``--json`` without a path (or with ``-``): stdout.
STDOUT = "-"
#: The range of the gain and the speed cap (fttools.model.law.RATE_LIMITS), for the help texts.
RATES = "[{:g}, {:g}]".format(*RATE_LIMITS)
#: What ``--links`` accepts, per subcommand: only ``simulate`` takes any number of links.
ANY_LINKS = "any number of links n >= 2"
#: The class of one degree of redundancy (fttools.model.arm.ONE_REDUNDANCY).
CLASS_LINKS = "3 links for the position task, 4 for the pose task: one degree of redundancy"
#: ``--method``'s words and the library's.
METHODS = {"auto": "auto", "closed-form": "closed_form", "numeric": "numeric"}


def links_option(parser: argparse.ArgumentParser, which: str) -> None:
    """``--links L ...``: the arm's link lengths; ``which`` says how many the subcommand takes."""
    parser.add_argument(
        "--links",
        nargs="+",
        type=float,
        default=None,
        metavar="L",
        help=f"link lengths of the planar arm, in any length unit ({which}; "
        "default: 1 1 1, the paper's arm)",
    )
    spatial_options(parser)


def spatial_options(parser: argparse.ArgumentParser) -> None:
    """A spatial arm instead of ``--links``: ``--robot``, ``--urdf`` and its frames, ``--dh``."""
    from fttools.model.robots import ROBOTS

    group = parser.add_argument_group(
        "a spatial arm (instead of --links; lengths in metres, --xd X Y Z RX RY RZ: the tool's "
        "position and its rotation vector in degrees, in the base frame)"
    )
    group.add_argument(
        "--robot",
        choices=sorted(ROBOTS),
        default=None,
        help="a robot whose URDF ships with example-robot-data (panda: the Franka Panda, "
        "fingers fixed, its tip the hand's tool centre point)",
    )
    group.add_argument(
        "--urdf", default=None, metavar="PATH", help="a URDF file (read by pinocchio)"
    )
    group.add_argument(
        "--base", default=None, metavar="FRAME",
        help="with --urdf: the frame the task is expressed in (default: the world)",
    )  # fmt: skip
    group.add_argument(
        "--tip", default=None, metavar="FRAME",
        help="with --urdf (required) or --robot: the frame whose pose is the task",
    )  # fmt: skip
    group.add_argument(
        "--dh", default=None, metavar="FILE",
        help="a Denavit-Hartenberg table in TOML (fttools.model.robots.from_dh_file: "
        "convention, one [[joint]] with a, d, alpha, offset per joint, angles in degrees)",
    )  # fmt: skip


def task_options(parser: argparse.ArgumentParser) -> None:
    """``--task position|pose`` and ``--orientation-scale S``: what the arm's task controls."""
    parser.add_argument(
        "--task",
        choices=("position", "pose"),
        default=None,
        help="the task: the end-effector position x, y (default for --links, the paper's), or "
        "its pose x, y, phi (then --xd X Y PHI_DEG); for a spatial arm the pose (default, "
        "--xd X Y Z RX RY RZ) or the position (--xd X Y Z)",
    )
    parser.add_argument(
        "--orientation-scale",
        type=float,
        default=None,
        metavar="S",
        help="pose task: the length (unit of --links) a radian of orientation counts as in "
        "the task error (default 1). It changes no joint rate while J has full rank, only "
        "the speed cap's and the arrival tests' measure of the error",
    )


def _spatial_arm(args, task, scale):
    """The spatial arm of ``--robot``, ``--urdf`` or ``--dh``, or None for a planar one."""
    from fttools.model.robots import from_dh_file, from_urdf, robot

    given = [f"--{k}" for k in ("robot", "urdf", "dh") if getattr(args, k, None) is not None]
    if not given:
        for k in ("base", "tip"):
            if getattr(args, k, None) is not None:
                raise ValueError(f"--{k} belongs to a spatial arm: give it with --urdf or --robot")
        return None
    if len(given) > 1:
        raise ValueError(f"give one spatial arm: {' and '.join(given)} were both given")
    if getattr(args, "links", None) is not None:
        raise ValueError(f"give --links (a planar arm) or {given[0]} (a spatial arm), not both")
    options = {"task": task, "orientation_scale": scale}
    if args.base is not None and args.urdf is None:
        raise ValueError("--base goes with --urdf (a named robot has its base)")
    if args.robot is not None:
        if args.tip is not None:
            options["tip"] = args.tip
        return robot(args.robot, **options)
    if args.urdf is not None:
        if args.tip is None:
            raise ValueError("--urdf needs --tip FRAME: the frame whose pose is the task")
        return from_urdf(args.urdf, base=args.base, tip=args.tip, **options)
    if args.tip is not None:
        raise ValueError("--tip goes with --urdf or --robot; a DH table ends at its tool")
    return from_dh_file(args.dh, **options)


def arm_of(args) -> PlanarArm:
    """The arm of the options (``--links`` or a spatial arm's), ``--task``, ``--orientation-scale``.

    Also checks ``--xd`` (and ``--xi``) against the task (``X Y``, or ``X Y PHI_DEG`` for
    the planar pose task; ``X Y Z`` or ``X Y Z RX RY RZ`` for a spatial arm) and turns
    its angles into radians for the library; the values as typed stay in
    ``args.xd_shown`` (``args.xi_shown``) for the outputs (degrees at the edges).
    """
    task = getattr(args, "task", None)
    scale = getattr(args, "orientation_scale", None)
    spatial = _spatial_arm(args, task or "pose", 1.0 if scale is None else scale)
    task = task or ("pose" if spatial is not None else "position")
    if scale is not None and task != "pose":
        raise ValueError("--orientation-scale applies to --task pose only")
    if spatial is not None:
        return _checked_points(args, spatial)
    links = PAPER_LINKS if getattr(args, "links", None) is None else args.links
    try:
        arm = PlanarArm(links, task=task, orientation_scale=1.0 if scale is None else scale)
    except ValueError as exc:
        # The library names its parameter ("links: ..."); the user typed --links.
        message = str(exc).removeprefix("links: ").removeprefix("links ")
        if message.startswith("orientation_scale"):
            rest = message.removeprefix("orientation_scale")
            raise ValueError(f"--orientation-scale{rest}") from None
        raise ValueError(f"--links: {message}") from None
    return _checked_points(args, arm)


#: What ``--xd`` holds for each kind of arm and task dimension.
_POINT_WORDS = {
    (True, 2): "X Y", (True, 3): "X Y PHI_DEG", (False, 3): "X Y Z", (False, 6): "X Y Z RX RY RZ"
}  # fmt: skip


def _checked_points(args, arm):
    """``arm``, after ``--xd``/``--xi`` are checked against its task and turned into radians."""
    planar = isinstance(arm, PlanarArm)
    for name in ("xd", "xi"):
        point = getattr(args, name, None)
        if point is None:
            continue
        if len(point) != arm.m:
            need = _POINT_WORDS[(planar, arm.m)]
            kind = "" if planar else "spatial "
            raise ValueError(
                f"--{name} needs {arm.m} values ({need}) for the {kind}{arm.task} task, "
                f"got {len(point)}"
            )
        setattr(args, f"{name}_shown", list(point))
        if planar and arm.m == 3:
            setattr(args, name, [point[0], point[1], math.radians(point[2])])
        elif arm.m == 6:
            setattr(args, name, [*point[:3], *(math.radians(v) for v in point[3:])])
    return arm


def shown_task_point(arm: PlanarArm, x) -> list[float]:
    """A task point for the user: a planar pose's orientation in degrees, within (−180, 180];
    a spatial pose's rotation vector in degrees."""
    x = [float(v) for v in x]
    if isinstance(arm, PlanarArm) and arm.m == 3:
        x[2] = float(to_degrees(x[2]))
    elif arm.m == 6:
        x[3:] = [math.degrees(v) for v in x[3:]]
    return x


def arm_words(arm) -> str:
    """The arm in a line of text: its links, or a spatial arm's name and joints."""
    if isinstance(arm, PlanarArm):
        return f"links {arm.links.tolist()}"
    return f"{arm.name} ({arm.n} joints, the {arm.task} task; joint limits not applied)"


def shown_xd(args) -> list[float]:
    """``--xd`` as the user typed it (the pose task's orientation in degrees)."""
    return list(getattr(args, "xd_shown", args.xd))


def method_option(parser: argparse.ArgumentParser) -> None:
    """``--method auto|closed-form|numeric``: which engine answers (the answers agree)."""
    parser.add_argument(
        "--method",
        choices=tuple(METHODS),
        default="auto",
        help="closed-form (the planar 3R positioner), numeric (any arm with one degree of "
        "redundancy: continuation and Newton from a covering), or auto (default: the closed "
        "form where the arm has one); the answers agree within the stated tolerances",
    )


def xd_option(parser: argparse.ArgumentParser, *, required: bool = True, extra: str = "") -> None:
    """``--xd X Y [PHI_DEG]``: the desired position (or pose); ``extra`` ends its help."""
    parser.add_argument(
        "--xd",
        nargs="+",
        type=float,
        required=required,
        metavar="X",
        help="desired (target) end-effector position X Y, in the length unit of --links, or "
        f"pose X Y PHI_DEG with --task pose (the orientation in degrees){extra}",
    )


def output_options(figure: str | None) -> argparse.ArgumentParser:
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


def common_options(figure: str | None, links: str) -> argparse.ArgumentParser:
    """Options every subcommand shares: the arm, the target and the outputs."""
    parent = argparse.ArgumentParser(add_help=False, parents=[output_options(figure)])
    links_option(parent, links)
    task_options(parent)
    xd_option(parent)
    return parent


def law_options(
    parser: argparse.ArgumentParser, *, gain: str | None = "", max_speed: bool = True
) -> None:
    """``--gain``, ``--max-speed`` and ``--weight``: the control law's options (eqs. 5-6, 10)."""
    if gain is not None:
        parser.add_argument(
            "--gain",
            type=float,
            default=DEFAULT_LAW.gain,
            metavar="K",
            help=f"gain K_e in 1/s, within {RATES} (default {DEFAULT_LAW.gain:g}){gain}",
        )
    if max_speed:
        parser.add_argument(
            "--max-speed",
            type=float,
            default=None,
            metavar="V",
            help="cap on the commanded end-effector speed, in length units of --links per "
            f"second, within {RATES} (default: none)",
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


def control_law(args) -> ControlLaw:
    """The control law of the options :func:`law_options` added."""
    return ControlLaw(
        gain=getattr(args, "gain", DEFAULT_LAW.gain),
        max_speed=getattr(args, "max_speed", None),
        weight=args.weight,
    )


def failed_joint_option(parser: argparse.ArgumentParser, text: str) -> None:
    """``--joint I``: the one failed joint (from 1), required; ``text`` is its help."""
    parser.add_argument("--joint", type=int, required=True, metavar="I", help=text)


def time_budget_option(parser: argparse.ArgumentParser) -> None:
    """``--time-budget T`` and its tolerance ``--arrival-tol R``: converging within ``T`` seconds.

    Without a budget the failed arm converges eventually (the paper); with one, it
    must come within ``R × reach`` of ``x_d`` (and stay there) within ``T``.
    """
    parser.add_argument(
        "--time-budget",
        type=float,
        default=None,
        metavar="T",
        help="count a failed arm as converging only if it reaches x_d (within the arrival "
        f"tolerance, default {DEFAULT_SETTINGS.arrival_tol:g} times the reach: see "
        "--arrival-tol) within T seconds (times scale as 1/K_e; default: eventually, as "
        "the paper)",
    )
    parser.add_argument(
        "--arrival-tol",
        type=float,
        default=DEFAULT_SETTINGS.arrival_tol,
        metavar="R",
        help="the arrival tolerance of the time to converge and of --time-budget, as a "
        "fraction of the arm's reach, in (0, 1): the failed arm has reached x_d once "
        "|x_d - x| <= R times the reach from then on (default "
        f"{DEFAULT_SETTINGS.arrival_tol:g}, the simulation's own tolerance: an error of "
        "the order of the reach then takes about 20/K_e s or more, so a shorter budget "
        "counts no lock)",
    )


def arrival_tol_of(args, arm: PlanarArm) -> float:
    """The absolute arrival tolerance of ``--arrival-tol`` (a fraction of ``arm``'s reach).

    Raises
    ------
    ValueError
        Naming ``--arrival-tol``, for a value outside ``(0, 1)``.
    """
    try:
        relative = SweepSettings(arrival_tol=args.arrival_tol).arrival_tol
    except ValueError as exc:
        raise ValueError(option_message(str(exc))) from None
    return relative * arm.reach


def zero_band_option(parser: argparse.ArgumentParser) -> None:
    """``--zero-band B``: the half-width of the sink test's zero band (section IV-C)."""
    parser.add_argument(
        "--zero-band",
        type=float,
        default=DEFAULT_ZERO_BAND,
        metavar="B",
        help="half-width of the zero band of the sink test, on the dimensionless "
        f"det(J_bar_i) / |J_bar_i|_F^2, in [0, 1) (default {DEFAULT_ZERO_BAND})",
    )
