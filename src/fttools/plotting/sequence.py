"""Drawing a task of point-to-point moves: its path, and where along it failures break it.

The paper's task class (a path ``x_0 -> x_1 -> ... -> x_k``, each move run from
where the previous one arrived) as :func:`~fttools.analysis.sequence.analyse_sequence`
evaluates it.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from fttools.plotting.axes import require_type

__all__ = ["plot_sequence"]


#: Line styles of the joints' profiles: a second cue beside the colour.
_JOINT_STYLES = ("--", "-.", ":")


def plot_sequence(result, *, figsize=(7.2, 3.6)):
    """A task of moves: its path in the workspace, and where along it failures break it.

    Left, the positions ``x_0 … x_k`` and the moves between them inside the
    arm's workspace; right, for each point of the task (by its share of the
    task's length), the percentage of the initial configurations at which a
    lock there breaks the task's convergence guarantee, for an arbitrary joint
    (black, solid) and for each joint (a colour and a line style each), the
    positions marked along the top.

    Parameters
    ----------
    result : fttools.analysis.sequence_result.SequenceResult
    figsize : (float, float)
        The default is narrow enough for the book's column (672 px) to show its
        10-point text, drawn at 100 dpi, at no less than 9 points.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from fttools.analysis.sequence_result import SequenceResult

    require_type(result, SequenceResult, "result", "analyse_sequence")
    fig, (left, right) = plt.subplots(
        1, 2, figsize=figsize, width_ratios=(1, 1.5), layout="constrained"
    )
    theta = np.linspace(0, 2 * np.pi, 361)
    for radius in {float(result.arm.reach), float(result.arm.inner_radius)} - {0.0}:
        left.plot(radius * np.cos(theta), radius * np.sin(theta), color="0.6", lw=0.8)
    path = result.path[:, :2]  # a pose task's path drawn by its positions
    for j in range(result.n_moves):
        left.annotate(
            "", xy=path[j + 1], xytext=path[j],
            arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.4},
        )  # fmt: skip
    labelled = set()
    middle = np.unique(np.round(path, 9), axis=0).mean(axis=0)
    for x in path:
        key = tuple(np.round(x, 9))
        names = [
            f"$\\mathbf{{x}}_{{{k}}}$" for k, y in enumerate(path) if tuple(np.round(y, 9)) == key
        ]
        left.plot(*x, "o", color="tab:red", ms=5)
        if key not in labelled:
            # Above or below the point, away from the middle of the task: a label centred
            # on its point stays inside the panel and clear of the other labels.
            above = x[1] >= middle[1]
            left.annotate(" = ".join(names), x, textcoords="offset points",
                          xytext=(0, 6 if above else -6), ha="center",
                          va="bottom" if above else "top")  # fmt: skip
            labelled.add(key)
    reach = result.arm.reach
    left.set_xlim(-1.05 * reach, 1.05 * reach)
    left.set_ylim(-1.05 * reach, 1.05 * reach)
    left.set_aspect("equal")
    left.set_xlabel("$x_1$")
    left.set_ylabel("$x_2$")
    left.set_title("the task")

    lengths = np.linalg.norm(np.diff(path, axis=0), axis=-1)
    edges = np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
    points = result.breaks.shape[1]
    for c, case in enumerate(result.cases):
        label = "arbitrary joint" if case == "any" else f"joint {case}"
        if case == "any":
            style = {"color": "k", "lw": 1.8}
        else:
            style = {"color": f"C{c - 1}", "lw": 1.3, "ls": _JOINT_STYLES[(c - 1) % 3]}
        for j in range(result.n_moves):
            s = np.linspace(edges[j], edges[j + 1], points)
            right.plot(s, 100.0 * result.breaks[j, :, c], label=label if j == 0 else None, **style)
    for edge in edges:
        right.axvline(edge, color="0.8", lw=0.8, zorder=0)
    # The positions along the top, outside the axes: inside they would hide the profiles.
    top = right.secondary_xaxis("top")
    top.set_xticks(edges, [f"$\\mathbf{{x}}_{{{j}}}$" for j in range(len(edges))])
    right.set_xlim(0.0, 1.0)
    right.set_ylim(-2.0, 102.0)
    right.set_xlabel("share of the task's length")
    right.set_ylabel("configurations broken (%)")
    right.set_title("where a failure breaks the task")
    right.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=2, fontsize=10,
                 frameon=False)  # fmt: skip
    return fig
