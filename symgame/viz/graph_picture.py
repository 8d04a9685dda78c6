"""``symgame render`` of a general world graph (docs/semantics.md section 10.4), with matplotlib.

A graph world has no grid to paint, so its picture is drawn as a graph: every node at its
coordinates (``y`` grows downwards, as on grids), the movers' undirected edges as grey
lines, R's labelled edges as thin arrows, the goal nodes green, camera nodes ringed blue,
regions as the nodes' face colours, R's start as a red triangle and the movers' starts as
purple rings. Optional layers, all read from the world layer and the solved game: the
nodes visible from a node (``--view NODE``: the world's visibility relation), the game's
lower value per R node with every mover far (``--values``, `symgame.viz.layers.value_map`)
and R's action label per node in that block (``--strategy``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symgame.viz import frame as fr
from symgame.viz import require
from symgame.world import World


def _rgb(c: tuple[int, int, int]) -> tuple[float, float, float]:
    return (c[0] / 255, c[1] / 255, c[2] / 255)


def save_graph_figure(world: World, path: str | Path, title: str, *, view: int | None = None,
                      values: np.ndarray | None = None, actions: np.ndarray | None = None) -> None:
    """Write the picture of ``world``'s graph to ``path`` (``.png`` or ``.svg``).

    ``view``: shade the nodes visible from this node; ``values``: a value per node (NaN where
    the block is not reached); ``actions``: R's action index per node (-1: none).
    """
    mpl = require("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    s = world.scenario
    g = s.graph
    assert g is not None
    xy = np.array(g.coords, dtype=np.float64).reshape(-1, 2)
    n = g.n_nodes
    fig, ax = plt.subplots(figsize=(7.5, 6.0), dpi=120)
    for a, b in g.links:
        ax.plot(xy[[a, b], 0], xy[[a, b], 1], color="0.75", linewidth=5, zorder=1, solid_capstyle="round")
    for a, k, b in g.steps:
        if a != b:
            ax.annotate("", xy=tuple(xy[a] + 0.78 * (xy[b] - xy[a])), xytext=tuple(xy[a] + 0.22 * (xy[b] - xy[a])),
                        arrowprops={"arrowstyle": "->", "color": "0.35", "lw": 0.8}, zorder=2)
    face = np.ones((n, 3))
    region_colours = [(0.85, 0.92, 1.0), (1.0, 0.9, 0.85), (0.9, 1.0, 0.88), (0.95, 0.88, 1.0), (1.0, 1.0, 0.8)]
    for r, region in enumerate(s.regions):
        for cell in region.cells:
            face[cell[0]] = region_colours[r % len(region_colours)]
    if view is not None:
        vis = world.visible.tocsr()
        face[vis.indices[vis.indptr[view]:vis.indptr[view + 1]]] = _rgb(fr.VIEW)
    cmap = None
    if values is not None:
        from matplotlib.colors import ListedColormap
        cmap = ListedColormap(fr.VALUE_RAMP / 255.0)
        lo = float(np.nanmin(values)) if np.isfinite(values).any() else 0.0
        norm = mpl.colors.Normalize(min(lo, 0.95), 1.0)
        for i in range(n):
            face[i] = cmap(norm(values[i]))[:3] if np.isfinite(values[i]) else _rgb(fr.NO_VALUE)
    edge = [_rgb(fr.CAMERA) if (i, 0) in s.cameras else "0.2" for i in range(n)]
    width = [3.0 if (i, 0) in s.cameras else 1.0 for i in range(n)]
    goal = [i for i in range(n) if (i, 0) in s.robot.goals]
    face[goal] = _rgb(fr.GOAL)
    ax.scatter(xy[:, 0], xy[:, 1], s=900, c=face, edgecolors=edge, linewidths=width, zorder=3)
    for i, name in enumerate(g.names):
        ax.annotate(name, xy=tuple(xy[i]), xytext=(0, -24), textcoords="offset points", ha="center", fontsize=7,
                    zorder=5)
        if actions is not None and actions[i] >= 0:
            ax.annotate(g.labels[int(actions[i])], xy=tuple(xy[i]), xytext=(0, 0), textcoords="offset points",
                        ha="center", va="center", fontsize=7, fontweight="bold", zorder=6,
                        bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.85})
    start = s.robot.start[0]
    ax.scatter([xy[start, 0] - 0.35], [xy[start, 1] - 0.35], s=120, marker="^", c=[_rgb(fr.ROBOT)], zorder=7)
    for m in s.movers:
        ax.scatter([xy[m.start[0], 0]], [xy[m.start[0], 1]], s=380, facecolors="none",
                   edgecolors=[_rgb(fr.MOVER)], linewidths=2, zorder=6)
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.margins(0.15)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title, fontsize=10)
    handles = [Patch(facecolor=_rgb(fr.GOAL), label="goal node"),
               Line2D([], [], marker="^", color="none", markerfacecolor=_rgb(fr.ROBOT), markersize=9, label="robot R"),
               Line2D([], [], marker="o", color="none", markeredgecolor=_rgb(fr.MOVER), markerfacecolor="none",
                      markeredgewidth=2, markersize=10, label="mover start"),
               Line2D([], [], color="0.75", linewidth=4, label="mover edge"),
               Line2D([], [], color="0.35", marker=">", linewidth=0.8, label="robot edge")]
    if s.cameras:
        handles.append(Line2D([], [], marker="o", color="none", markeredgecolor=_rgb(fr.CAMERA),
                              markerfacecolor="none", markeredgewidth=2, markersize=10, label="camera node"))
    if view is not None:
        handles.append(Patch(facecolor=_rgb(fr.VIEW), edgecolor="0.6", label="visible from R"))
    if values is not None and cmap is not None:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=norm)
        fig.colorbar(sm, ax=ax, fraction=0.046, pad=0.04, label="game value (lower bound)")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
