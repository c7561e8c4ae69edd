"""fttools: failure tolerance of redundant manipulators with undetected locked-joint failures.

A reproduction of Goel, Maciejewski & Balakrishnan, "Undetected Locked-Joint
Failures in Kinematically Redundant Manipulators: A Workspace Analysis".
One module per idea of the paper, in four layers (a module imports only its
own layer and those below; ``tests/test_layering.py`` checks it):

core
  ``arm``       kinematics, Jacobian, null vectors, post-failure Jacobian (eqs. 1–4)
  ``inverse``   pseudoinverse and weighted generalized inverse (eq. 5, Theorem 1)
  ``ik3r``      closed-form inverse kinematics and extremum configurations of the 3R arm
  ``law``       the control law: gain, speed limit, weight W (eqs. 5–6, 10)
  ``field``     the one velocity field σ P G (x_d − f(q)), its Jacobian, the Newton rest solver
  ``ode``       batched Dormand–Prince integrators
  ``circle``    angles and unions of arcs on the circle
  ``paper``     the paper's stated facts (x_d, the box bounds, the grid), typed once
  ``validation``, ``errors``, ``store``, ``containers``, ``report``  checks, exceptions,
                keyed result files, sequence results, small tables
theory
  ``motion``    batched healthy and failed-arm simulation and its outcomes (eqs. 3, 5–7)
  ``manifolds`` self-motion manifolds, in closed form or traced (§III, Fig. 1)
  ``tracing``   the tracer: numeric continuation of self-motion manifolds (§III)
  ``boxes``     extremum equations and bounding boxes (§III, eqs. 8–9)
  ``sampling``  batched samples of the 3R arm's self-motion manifolds (§III, §V)
  ``stationary`` Theorem 1 and the rest configurations of a failed arm (§IV-A, eqs. 10–16)
  ``stability``  linearisation, sinks and saddles, a python-control system (§IV-B, eq. 17)
  ``basins``    separatrices and brute-force basin maps (§IV-B, Fig. 2)
  ``stationary_manifolds`` tracing the stationary manifolds of a failed joint (§IV-C)
  ``sinks``     sink and non-sink segments, the zero band, sink ranges (§IV-C, Fig. 3)
  ``measures``  the six measures R100, Ravg, Rsens, F100, Favg, Fsens (§V)
analysis
  ``grid``      the grid of initial positions over the workspace (§V)
  ``target``    what §V computes once for x_d: the boxes B_xd and the sink ranges
  ``procedure`` §V at every trajectory point: typed point flags, settings, measures per case
  ``chunked``   the chunk driver: executors (processes, Dask), cache keys, resume
  ``results``   one base for grid results: measures per case, summary, JSON, files
  ``workspace`` the sweep of §V and its result (Fig. 4), and the driver of grid analyses
  ``truth``     beyond the paper: every lock simulated, next to the guarantees
  ``reference`` an independent §V sharing no engine code, that the engine is checked against
top
  ``plotting``  drawing arms, joint-space paths and workspace maps (Figs. 1–4)
  ``cli``       the ``fttools`` command line
"""

from importlib.metadata import PackageNotFoundError, version

from fttools.compat import MOVED_MODULES, REMOVED_IN, install
from fttools.util.lazy import attach

#: The public API: each name → the module that defines it, imported on first use
#: (so ``import fttools`` loads no numba, matplotlib or python-control). Tolerances
#: and other constants stay in their modules (``fttools.theory.timing.PREDICTION_RANGE``).
_NAMES = {
    # the paper's arm and control law (§II, eqs. 1–7)
    "PlanarArm": "fttools.model.arm",
    "ControlLaw": "fttools.model.law",
    "pinv": "fttools.model.inverse",
    "generalized_inverse": "fttools.model.inverse",
    "AngleSet": "fttools.util.circle",
    # motion of the healthy and the failed arm (eqs. 3, 5–7)
    "commanded_task_velocity": "fttools.theory.velocities",
    "commanded_joint_velocity": "fttools.theory.velocities",
    "actual_joint_velocity": "fttools.theory.velocities",
    "actual_task_velocity": "fttools.theory.velocities",
    "healthy_motion": "fttools.theory.healthy",
    "HealthyMotion": "fttools.theory.healthy",
    "simulate_motion": "fttools.theory.motion",
    "MotionOptions": "fttools.theory.options",
    "MotionResult": "fttools.theory.outcomes",
    "Outcome": "fttools.theory.outcomes",
    # self-motion manifolds and boxes (§III, Fig. 1)
    "self_motion_manifolds": "fttools.theory.manifolds",
    "SelfMotion": "fttools.theory.manifolds",
    "SelfMotionManifold": "fttools.theory.manifolds",
    "bounding_boxes": "fttools.theory.boxes",
    "ReachabilityBoxes": "fttools.theory.boxes",
    "ManifoldBox": "fttools.theory.boxes",
    # Theorem 1, stability, sinks, basins, time (§IV, Figs. 2–3)
    "theorem1": "fttools.theory.stationary",
    "rest_configurations": "fttools.theory.stationary",
    "erroneous_configurations": "fttools.theory.stationary",
    "stationary_points": "fttools.theory.stability",
    "failed_arm_system": "fttools.theory.stability",
    "stationary_manifolds": "fttools.theory.stationary_manifolds",
    "analyse_sinks": "fttools.theory.sinks",
    "SinkAnalysis": "fttools.theory.sinks",
    "basin_map": "fttools.theory.basins",
    "separatrices": "fttools.theory.basins",
    "predicted_time_to_converge": "fttools.theory.timing",
    # the workspace analysis (§V, Fig. 4) and the task class
    "SweepSettings": "fttools.analysis.settings",
    "RunOptions": "fttools.analysis.chunked",
    "workspace_grid": "fttools.analysis.grid",
    "WorkspaceGrid": "fttools.analysis.grid",
    "analyse_target": "fttools.analysis.target",
    "TargetAnalysis": "fttools.analysis.target",
    "memory_estimate": "fttools.analysis.memory",
    "sweep": "fttools.analysis.sweep",
    "SweepResult": "fttools.analysis.sweep",
    "initial_sweep": "fttools.analysis.initial",
    "InitialSweepResult": "fttools.analysis.initial",
    "truth_sweep": "fttools.analysis.truth",
    "TruthResult": "fttools.analysis.truth",
    "analyse_sequence": "fttools.analysis.sequence",
    "SequenceResult": "fttools.analysis.sequence",
    # errors
    "JointNumberError": "fttools.errors",
    "MemoryLimitError": "fttools.errors",
    "MissingMainGuardError": "fttools.errors",
    "SingularConfigurationError": "fttools.errors",
    "UnreachableTargetError": "fttools.errors",
}

#: Layers and top-level modules, available as attributes (``ft.plotting``, ``ft.theory``).
_SUBMODULES = (
    "analysis", "cli", "engine", "errors", "model", "paper", "plotting", "reference",
    "theory", "util",
)  # fmt: skip

#: Old names, kept for one release (``CHANGELOG.md``): the flat module paths of 0.1
#: as attributes (``ft.motion``; their imports are kept by :mod:`fttools.compat`).
_DEPRECATED = {
    old.rpartition(".")[2]: (targets[0], REMOVED_IN) for old, targets in MOVED_MODULES.items()
} | {
    "sink_analysis": ("fttools.theory.sinks.analyse_sinks", REMOVED_IN),
    "sequence_analysis": ("fttools.analysis.sequence.analyse_sequence", REMOVED_IN),
}

install()
__getattr__, __dir__, __all__ = attach(__name__, _SUBMODULES, _NAMES, _DEPRECATED)
__all__ = [*__all__, "__version__"]

try:
    __version__ = version("fttools")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0+unknown"
