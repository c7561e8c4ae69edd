"""Figures from results (the top layer): arms and paths, boxes, workspace maps, phase portraits.

Every function takes an optional ``ax`` (a new figure's axes when omitted)
and returns what it drew, so figures in the book are assembled from these
pieces and users can restyle them. Joint axes are labelled with the paper's
joint numbers (from 1) and drawn in degrees on ``(-180°, 180°]``. The result
objects that have a figure draw it with their ``.plot()``, which delegates here.

* :mod:`fttools.plotting.arm`: the arm, its task-space and joint-space paths;
* :mod:`fttools.plotting.axes`: joint and task axes, limits, the check of a result's type;
* :mod:`fttools.plotting.boxes`: bounding boxes, post-failure reachability (§III, Fig. 1);
* :mod:`fttools.plotting.phase`: basins and rest points (§IV-B, Fig. 2), sinks (§IV-C, Fig. 3);
* :mod:`fttools.plotting.maps`: workspace maps of the measures (§V, Fig. 4);
* :mod:`fttools.plotting.sequence`: a task of several moves;
* :mod:`fttools.plotting.spatial`: a spatial arm in 3-D, its manifolds in planes of two joints.
"""

from __future__ import annotations

from fttools.plotting.arm import plot_arm, plot_joint_path, plot_joint_path_3d, plot_task_path
from fttools.plotting.axes import (
    limits_around,
    setup_joint_axes,
    setup_joint_axes_3d,
    setup_task_axes,
)
from fttools.plotting.boxes import plot_box, plot_box_3d, plot_reachability
from fttools.plotting.maps import (
    map_legend,
    plot_measure_difference,
    plot_measure_map,
    plot_workspace_measures,
)
from fttools.plotting.phase import plot_phase_portrait, plot_sink_segments
from fttools.plotting.sequence import plot_sequence
from fttools.plotting.spatial import plot_manifold_projections, plot_spatial_arm

__all__ = [
    "limits_around",
    "map_legend",
    "plot_arm",
    "plot_box",
    "plot_box_3d",
    "plot_joint_path",
    "plot_joint_path_3d",
    "plot_manifold_projections",
    "plot_measure_difference",
    "plot_measure_map",
    "plot_phase_portrait",
    "plot_reachability",
    "plot_sequence",
    "plot_sink_segments",
    "plot_spatial_arm",
    "plot_task_path",
    "plot_workspace_measures",
    "setup_joint_axes",
    "setup_joint_axes_3d",
    "setup_task_axes",
]
