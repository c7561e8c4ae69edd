"""The workspace analysis of §V and the task class: settings, the grid, the target
analysis, point flags, the six measures, the grid driver, sweeps, truth, sequences.

Every public name of the layer's modules is available here, imported on first
use (this file is written by ``tools/write_facades.py``).
"""

from fttools.util.lazy import attach

_NAMES = {
    "GridAnalysis": "fttools.analysis.driver",
    "GridResult": "fttools.analysis.results",
    "InitialSweepResult": "fttools.analysis.initial",
    "MemoryEstimate": "fttools.analysis.memory",
    "PointFlags": "fttools.analysis.procedure",
    "RunOptions": "fttools.analysis.chunked",
    "RunRecord": "fttools.analysis.chunked",
    "SequenceResult": "fttools.analysis.sequence_result",
    "SweepResult": "fttools.analysis.sweep",
    "SweepSettings": "fttools.analysis.settings",
    "TargetAnalysis": "fttools.analysis.target",
    "TruthResult": "fttools.analysis.truth",
    "WorkspaceGrid": "fttools.analysis.grid",
    "analyse_positions": "fttools.analysis.sweep",
    "analyse_sequence": "fttools.analysis.sequence",
    "analyse_target": "fttools.analysis.target",
    "analyse_targets": "fttools.analysis.target",
    "cache_keys": "fttools.analysis.chunked",
    "case_measures": "fttools.analysis.measures",
    "check_memory": "fttools.analysis.memory",
    "configuration_fractions": "fttools.analysis.measures",
    "evaluate_samples": "fttools.analysis.sweep",
    "evaluate_targets": "fttools.analysis.initial",
    "evaluate_truth": "fttools.analysis.truth",
    "executor_for": "fttools.analysis.chunked",
    "grid_options": "fttools.analysis.driver",
    "grid_parameters": "fttools.analysis.driver",
    "initial_sweep": "fttools.analysis.initial",
    "joint_labels": "fttools.analysis.measures",
    "measures_from_fractions": "fttools.analysis.measures",
    "memory_budget": "fttools.analysis.memory",
    "memory_estimate": "fttools.analysis.memory",
    "point_guarantees": "fttools.analysis.procedure",
    "procedure_flags": "fttools.analysis.procedure",
    "process_pool": "fttools.analysis.chunked",
    "radial_sink_ranges": "fttools.analysis.target",
    "require_main_guard": "fttools.analysis.chunked",
    "run_chunks": "fttools.analysis.chunked",
    "run_grid": "fttools.analysis.driver",
    "sample_measures": "fttools.analysis.measures",
    "sequence_parameters": "fttools.analysis.sequence_result",
    "sweep": "fttools.analysis.sweep",
    "sweep_parameters": "fttools.analysis.sweep",
    "sweep_settings": "fttools.analysis.settings",
    "task_path": "fttools.analysis.sequence",
    "trajectory_flags": "fttools.analysis.procedure",
    "trajectory_weights": "fttools.analysis.measures",
    "truth_sweep": "fttools.analysis.truth",
    "workspace_grid": "fttools.analysis.grid",
}
_MODULES = (
    "chunked",
    "driver",
    "grid",
    "initial",
    "measures",
    "memory",
    "procedure",
    "results",
    "sequence",
    "sequence_result",
    "settings",
    "sweep",
    "target",
    "truth",
)

__getattr__, __dir__, __all__ = attach(__name__, _MODULES, _NAMES)
