"""Integrators and compiled kernels: DOP853 and Dormand–Prince 5(4) steps, the stiff
continuation, the healthy-path and failed-motion kernels of the planar 3R arm, the
healthy-path and failed-motion kernels of any planar chain.

Every public name of the layer's modules is available here, imported on first
use (this file is written by ``tools/write_facades.py``).
"""

from fttools.util.lazy import attach

_NAMES = {
    "BatchSolution": "fttools.engine.ode",
    "as_columns": "fttools.engine.ode",
    "chain_check": "fttools.engine.chain_kernel",
    "chain_failed_motions": "fttools.engine.chain_kernel",
    "chain_frames": "fttools.engine.spatial_chain",
    "chain_jacobian": "fttools.engine.spatial_chain",
    "chain_kinematics": "fttools.engine.chain",
    "chain_paths": "fttools.engine.chain_paths",
    "chain_rhs": "fttools.engine.chain_kernel",
    "chain_solve": "fttools.engine.chain",
    "continue_stiff": "fttools.engine.ode",
    "dp_step": "fttools.engine.ode",
    "embedded_error_norm": "fttools.engine.dp_steps",
    "erroneous_newton": "fttools.engine.rest_newton",
    "error_norm": "fttools.engine.ode",
    "failed_check": "fttools.engine.failed_kernel",
    "failed_rhs": "fttools.engine.failed_kernel",
    "gauss_eliminate": "fttools.engine.chain",
    "gram_solve": "fttools.engine.planar3r",
    "integrate": "fttools.engine.ode",
    "integrate_at": "fttools.engine.ode",
    "planar_failed_motions": "fttools.engine.failed_kernel",
    "planar_paths": "fttools.engine.healthy_kernel",
    "recurrence_start": "fttools.engine.torus",
    "recurrence_step": "fttools.engine.torus",
    "row_step_factor": "fttools.engine.dp_steps",
    "section_crossing": "fttools.engine.torus",
    "small_det": "fttools.engine.chain",
    "solution": "fttools.engine.dp_steps",
    "solve_in_place": "fttools.engine.rest_newton",
    "spatial_erroneous_newton": "fttools.engine.spatial_newton",
    "stage_state": "fttools.engine.dp_steps",
    "start_guess": "fttools.engine.dp_steps",
    "start_step": "fttools.engine.dp_steps",
    "step_factor": "fttools.engine.ode",
    "take_step": "fttools.engine.rest_newton",
    "trace_closed_curve": "fttools.engine.trace_kernel",
    "wrap": "fttools.engine.torus",
    "wrapped_difference": "fttools.engine.torus",
}
_MODULES = (
    "chain",
    "chain_kernel",
    "chain_paths",
    "dop853",
    "dp_steps",
    "failed_kernel",
    "healthy_kernel",
    "ode",
    "planar3r",
    "rest_newton",
    "spatial_chain",
    "spatial_newton",
    "torus",
    "trace_kernel",
)

__getattr__, __dir__, __all__ = attach(__name__, _MODULES, _NAMES)
