"""fttools: failure tolerance of redundant manipulators with undetected locked-joint failures.

A reproduction of Goel, Maciejewski & Balakrishnan, "Undetected Locked-Joint
Failures in Kinematically Redundant Manipulators: A Workspace Analysis".

The public API is this package: ``import fttools as ft`` gives the arm and the
control law, the theory's entry points and the §V analyses (``ft.sweep``,
``ft.SweepSettings``, ``ft.analyse_target``, ``ft.initial_sweep``, ``ft.truth_sweep``,
``ft.analyse_sequence``, ``ft.RunOptions``), the outcomes, the errors and the paper's
facts, each imported on first use. Every other public name is in its layer's facade
(``fttools.theory.field_jacobian``) and in its module.

The layers are subpackages, lowest first; a module imports only its own layer and
those below, never through this facade, and the reference imports none of the code
it checks (``tests/test_layering.py``):

``errors, paper``  the exceptions; the paper's stated facts, typed once
``util/``  helpers every layer uses (no analysis)
  ``circle``  Angles on the circle
  ``containers``  A mixin that makes a result object behave as the sequence of its parts
  ``deprecation``  Old spellings kept for one release: renamed functions, keywords and
      positional arguments
  ``lazy``  Lazy public facades: a package's names imported from their modules on first
      use
  ``report``  Small tables for notebooks and the book (the util layer: presentation
      only)
  ``store``  Result files that are written atomically and recognised by a key
  ``validation``  Input checks shared by the modules: shapes, finiteness, joint numbers,
      counts, choices
``engine/``  integrators and compiled kernels (no arm, no law)
  ``chain``  A planar chain's kinematics and generalized inverse, compiled: shared by its
      two kernels (eq. 5)
  ``chain_kernel``  The compiled failed-motion kernel of any planar chain (numba): paper
      §II eqs. 3, 5–7, §IV
  ``chain_paths``  The compiled healthy-path kernel of any planar chain (numba): paper §V,
      eqs. 5–6
  ``dop853``  The Dormand–Prince 8(5,3) tableau with its 7th-order dense output (DOP853)
  ``dp_steps``  The Dormand–Prince 5(4) step of :mod:`fttools.engine.ode` for one
      trajectory, compiled
  ``failed_kernel``  The compiled failed-motion kernel of the 3R arm (numba): paper §II
      eqs. 3, 5–7, §IV
  ``healthy_kernel``  The compiled healthy-path kernel of the 3R arm (numba): paper §V,
      eqs. 5–6
  ``ode``  A batched Dormand–Prince 5(4) integrator with one step size per trajectory
  ``planar3r``  The 3R arm's weighted Gram solve, compiled: shared by the two kernels
      (paper eq. 5)
  ``rest_newton``  Newton on Theorem 1's square system for a planar chain, compiled: the
      rest points of a lock
  ``spatial_chain``  A spatial chain of revolute joints, compiled: its frames, ``f(q)`` and
      ``J`` (eqs. 1–2)
  ``spatial_newton``  Newton on Theorem 1's square system for a spatial chain, compiled:
      the rest points of a lock
  ``torus``  Angles on the torus, compiled: the recurrence test's geometry, shared by the
      failed kernels
  ``trace_kernel``  The self-motion tracer of a planar chain, compiled: one closed curve
      from its seed (§III)
``model/``  the arm and the control law (§II)
  ``arm``  Planar serial arms with revolute joints: kinematics (paper §II, eqs. 1–4)
  ``certificate``  A certificate that a failed arm reaches ``x_d``: accepted inside the
      region of attraction (§IV)
  ``checked``  A desired position checked once, at the boundary, and trusted inside
  ``field``  The one velocity field of the arm under the control law, healthy or failed
      (eqs. 3, 5–7)
  ``ik3r``  Closed-form inverse kinematics of the planar 3R arm (paper §III, eqs. 8–9)
  ``inverse``  Generalized inverses of the Jacobian (paper eq. 5 and Theorem 1)
  ``law``  The point-to-point control law of the paper (eqs. 5–6 and 10)
  ``minors``  The null vector of a Jacobian with one degree of redundancy, and its
      derivative (§III, eqs. 8–9)
  ``robots``  Spatial arms from where users have them: a URDF (through pinocchio), a DH
      table, a named robot
  ``so3``  Rotations: SO(3)'s exponential and logarithm, batched (the spatial pose task's
      orientation)
  ``spatial``  Spatial serial arms with revolute joints: kinematics and tasks (paper §II,
      eqs. 1–4, in 3-D)
  ``task``  The task space of a planar arm: the task error, its length, reachability,
      singular targets
``theory/``  the failed arm (§III–§IV)
  ``basins``  Basins of the failed arm's rest points and their boundaries (paper §IV-B,
      Fig. 2)
  ``boxes``  Bounding boxes of self-motion manifolds by the extremum equations (paper
      §III, eqs. 8–9)
  ``compiled_engine``  The compiled engines of the failed-arm motions: the planar 3R arm and
      any planar chain (paper §II eqs. 3, 5–7, §IV)
  ``convergence``  How fast a failed arm's motion converges at its end (paper §IV-B, eq.
      17)
  ``engine_base``  What a failed-arm engine receives and returns, and the pieces both
      engines share (§II, §IV)
  ``engines``  The failed-arm engines: one contract, a registry, and the choice by name
      (paper §II, §IV)
  ``healthy``  Nominal trajectories of the healthy arm along the straight task-space
      line (paper §II, §V)
  ``manifolds``  Self-motion manifolds: their types, the closed form of the 3R arm, the
      dispatcher (§III, Fig. 1)
  ``motion``  Motion of an arm with locked joints, to rest: the dispatcher (paper §II
      eqs. 3, 5–7, §IV)
  ``numpy_engine``  The numpy engine of the failed-arm motions: batched, for every arm
      (paper §II eqs. 3, 5–7, §IV)
  ``options``  The integration and stop settings of a failed-arm simulation, in one
      object (paper §II, §IV)
  ``outcomes``  How simulated motions of the failed arm end, and what is kept of them
      (paper §IV)
  ``reachable``  Whether a failed arm can still reach ``x_d`` with its locked angles
      (paper §III)
  ``rest_numeric``  Rest configurations of a failed arm by Newton from a covering: one
      degree of redundancy
  ``sampling``  Batched samples of the self-motion manifolds of the planar 3R arm (paper
      §III, §V)
  ``sink_scan``  Sink ranges by a scan of the lock angle (paper §IV-C), fast and
      vectorised
  ``sink_scan_numeric``  Sink ranges of any arm with one degree of redundancy, by
      continuation in the lock angle (§IV-C)
  ``sinks``  Sinks on the stationary manifolds: the zero band, sink segments and sink
      ranges (§IV-C)
  ``stability``  Linearised stability of the failed arm at its rest points (paper §IV-B,
      eq. 17)
  ``stationary``  Theorem 1 and the rest configurations of a failed arm (paper §IV-A,
      eqs. 10–16)
  ``stationary_manifolds``  Stationary manifolds of a failed joint: seeds, tracing,
      branches (paper §IV-C, Fig. 3)
  ``timing``  How long a failed arm takes to reach ``x_d``: the time to converge,
      predicted (§IV)
  ``tracing``  Numeric continuation of self-motion manifolds: the tracer (paper §III,
      Fig. 1)
  ``velocities``  Commanded and actual velocities of an arm with locked joints (paper
      §II, eqs. 3, 5–7)
``analysis/``  the workspace analysis of §V and the task class
  ``chunked``  The chunk driver: many samples in chunks, on any executor, saved as they
      finish, resumed
  ``driver``  The one grid driver: every grid analysis of §V runs on it, each giving
      only what differs
  ``grid``  The initial positions of §V: an equally spaced square grid over the
      workspace
  ``initial``  The analogous procedure for a given initial position (§V): which targets
      are safe to aim at
  ``measures``  The six failure-tolerance measures of §V from per-point guarantees
  ``memory``  The memory a grid analysis of §V needs, estimated before it starts, and
      its budget
  ``procedure``  The procedure of §V at the points of the nominal trajectories: typed
      point flags
  ``results``  One base for results over a grid of initial positions: measures per case,
      files, tables
  ``sequence``  Tasks that are sequences of point-to-point moves: the paper's general
      task class (§V)
  ``sequence_result``  The result of a task of point-to-point moves: its measures,
      breaks and findings, files, figure
  ``settings``  The settings of a §V analysis: the discretisation and the readings of
      the paper's definitions
  ``sweep``  The workspace analysis of §V: the six measures at every initial position of
      a grid (Fig. 4)
  ``target``  What §V computes once for the desired position: the boxes ``B_xd`` and the
      sink ranges
  ``truth``  How conservative are the guarantees? The truth by brute force (beyond the
      paper)
``reference/``  an independent §V from the paper alone, that the engine is checked against
``plotting/``, ``cli/``  figures from results (``result.plot()`` delegates there); the
  ``fttools`` command line
``compat``  the module paths of 0.1, deprecated (``CHANGELOG.md``)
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
    "scan_sink_range_numeric": "fttools.theory.sink_scan_numeric",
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
    "SequenceResult": "fttools.analysis.sequence_result",
    # errors
    "JointNumberError": "fttools.errors",
    "MemoryLimitError": "fttools.errors",
    "MissingMainGuardError": "fttools.errors",
    "ResultFileNotFoundError": "fttools.errors",
    "SingularConfigurationError": "fttools.errors",
    "UnreachableTargetError": "fttools.errors",
    "UnsupportedArmError": "fttools.errors",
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
