"""The arm and the control law (§II, eqs. 1–7): kinematics, generalized inverses, the one
velocity field, checked targets, the attraction certificate.

Every public name of the layer's modules is available here, imported on first
use (this file is written by ``tools/write_facades.py``).
"""

from fttools.util.lazy import attach

_NAMES = {
    "CheckedTarget": "fttools.model.checked",
    "ControlLaw": "fttools.model.law",
    "PlanarArm": "fttools.model.arm",
    "RobotSpec": "fttools.model.robots",
    "SpatialArm": "fttools.model.spatial",
    "TaskSpace": "fttools.model.task",
    "VelocityField": "fttools.model.field",
    "arm_from_dict": "fttools.model.spatial",
    "as_control_law": "fttools.model.law",
    "attraction_certificate": "fttools.model.certificate",
    "check_target": "fttools.model.checked",
    "checked_orientation_scale": "fttools.model.arm",
    "cofactors": "fttools.model.minors",
    "critical_radii": "fttools.model.ik3r",
    "example_robot_data_dir": "fttools.model.robots",
    "extrema_3r": "fttools.model.ik3r",
    "feasible_arcs": "fttools.model.ik3r",
    "field_jacobian": "fttools.model.field",
    "finite_difference_jacobian": "fttools.model.field",
    "from_dh": "fttools.model.robots",
    "from_dh_file": "fttools.model.robots",
    "from_urdf": "fttools.model.robots",
    "generalized_inverse": "fttools.model.inverse",
    "gram_inverse": "fttools.model.inverse",
    "hat": "fttools.model.so3",
    "ik_3r_branches": "fttools.model.ik3r",
    "inverse_kinematics_3r": "fttools.model.ik3r",
    "is_attracting": "fttools.model.field",
    "jacobian_lipschitz": "fttools.model.certificate",
    "locked_mask": "fttools.model.field",
    "newton_rest": "fttools.model.field",
    "pinv": "fttools.model.inverse",
    "planar_solve": "fttools.model.field",
    "planar_solve_links": "fttools.model.field",
    "q1_extremum_angles_many": "fttools.model.ik3r",
    "require_capability": "fttools.model.arm",
    "robot": "fttools.model.robots",
    "signed_minor": "fttools.model.minors",
    "signed_minor_derivative": "fttools.model.minors",
    "signed_minors": "fttools.model.minors",
    "signed_minors_derivative": "fttools.model.minors",
    "singular_value_ratio": "fttools.model.inverse",
    "so3_exp": "fttools.model.so3",
    "so3_log": "fttools.model.so3",
    "so3_right_jacobian_inverse": "fttools.model.so3",
    "target_position": "fttools.model.checked",
    "two_link_ik": "fttools.model.ik3r",
}
_MODULES = (
    "arm",
    "certificate",
    "checked",
    "field",
    "ik3r",
    "inverse",
    "law",
    "minors",
    "robots",
    "so3",
    "spatial",
    "task",
)

__getattr__, __dir__, __all__ = attach(__name__, _MODULES, _NAMES)
