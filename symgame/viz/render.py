"""``symgame render``: a picture of a scenario, a view, the game's values or R's strategy.

The pixels come from `symgame.viz.frame.draw_frame` (docs/semantics.md sections 1-4, the
visible cells from the world layer's visibility relation); this module adds what a reader
needs around them with matplotlib: a title saying what is shown, a legend, axis ticks in
cell coordinates and, for ``--values``, a colour bar. The values and the arrows come from
one solve with the engine of ``--engine``: the values from the engine's far-block values
(`symgame.results.SolveResult.far_values`), the arrows from its strategy through the
`symgame.strategy.Strategy` protocol (`symgame.viz.layers`, sections 6 to 8).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from symgame.errors import UnsupportedError
from symgame.model import Heading, Refinement, Scenario
from symgame.results import SolveResult
from symgame.viz import frame as fr
from symgame.viz import require


def add_parser(sub) -> None:
    """Register ``symgame render`` on the CLI's subparsers."""
    from symgame.cli import _add_scenario_args, add_engine_arg, add_precision_args

    p = sub.add_parser("render", help="draw the scenario, a view, the game's values or the strategy (PNG/SVG)",
                       description="Draw the grid, static obstacles, goal, cameras, regions, R with its heading and "
                                   "the movers' start cells. --view shades the cells visible from a pose; --values "
                                   "draws the game's lower value per R cell (best heading, every mover far away); "
                                   "--strategy draws R's move per cell and heading at the observation 'no mover seen', "
                                   "from the strategy of the engine chosen with --engine. "
                                   "Needs the viz extra: pip install 'symgame[viz]'.")
    _add_scenario_args(p)
    p.add_argument("-o", "--output", required=True, help="output picture, .png or .svg")
    p.add_argument("--view", default=None, metavar="X,Y,HEADING",
                   help="shade the cells visible from R at cell (X, Y) facing HEADING (N, E, S or W)")
    p.add_argument("--values", action="store_true", help="heat map of the game's lower value over R's cell")
    p.add_argument("--strategy", action="store_true", help="arrows: R's move per cell and heading")
    p.add_argument("--refine", choices=[r.value for r in Refinement], default=None,
                   help="refinement of the game for --values/--strategy (default: the scenario's, else one-step)")
    p.add_argument("--cap", type=int, default=None, help="multi-step history cap")
    add_engine_arg(p)
    add_precision_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--cell-px", type=int, default=None, help="pixels per cell (default: about 800 pixels in all)")


def parse_pose(text: str, scenario: Scenario) -> fr.Pose:
    """Return the pose of ``X,Y,HEADING``; `UnsupportedError` says what was expected."""
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 3 or parts[2].upper() not in Heading.__members__:
        raise UnsupportedError(f"--view {text!r}: expected X,Y,HEADING with HEADING one of N, E, S, W, e.g. 2,3,E")
    try:
        x, y = int(parts[0]), int(parts[1])
    except ValueError:
        raise UnsupportedError(f"--view {text!r}: X and Y must be integers") from None
    if not scenario.is_free((x, y)):
        raise UnsupportedError(f"--view {text!r}: ({x}, {y}) is not a free cell of the "
                               f"{scenario.width} x {scenario.height} grid")
    return fr.Pose(x, y, int(Heading[parts[2].upper()]))


def legend_handles(scenario: Scenario, *, view: bool, strategy: bool, values: bool, run: bool = False) -> list:
    """Return matplotlib legend handles for the layers shown."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    def c(rgb) -> tuple[float, float, float]:
        return tuple(v / 255 for v in rgb)

    h = [Patch(facecolor=c(fr.OBSTACLE), label="static obstacle"),
         Patch(facecolor=c(fr.GOAL), label="goal"),
         Line2D([], [], marker="^", color="none", markerfacecolor=c(fr.ROBOT), markersize=10, label="robot R (heading)")]
    if not run:
        h.append(Line2D([], [], marker="o", color="none", markeredgecolor=c(fr.MOVER), markerfacecolor="none",
                        markeredgewidth=2, markersize=10, label="mover start"))
    if scenario.cameras:
        h.append(Line2D([], [], marker="s", color="none", markeredgecolor=c(fr.CAMERA), markerfacecolor="none",
                        markeredgewidth=2, markersize=10, label="camera cell"))
    if scenario.regions:
        h.append(Line2D([], [], color=c(fr.REGION_EDGE), linewidth=2, label="region border"))
    if view:
        h.append(Patch(facecolor=c(fr.VIEW), edgecolor="0.6", label="visible from R"))
    if values:
        h.append(Patch(facecolor=c(fr.NO_VALUE), edgecolor="0.6", label="block not reached"))
    if strategy:
        h.append(Line2D([], [], color=c(fr.ARROW_FWD), marker=">", label="forward (slot = heading)"))
        h.append(Line2D([], [], color=c(fr.ARROW_TURN), marker=">", label="turn to the arrow's heading"))
        h.append(Patch(facecolor=c(fr.FREE), edgecolor="0.6", label="no arrow: block not reached"))
    return h


def value_range(values: np.ndarray) -> tuple[float, float]:
    """Return the colour scale of a value map: from its smallest value (rounded down to 0.05) to 1."""
    finite = values[np.isfinite(values)]
    lo = float(np.floor(finite.min() * 20) / 20) if finite.size else 0.0
    return (min(lo, 0.95), 1.0)


def save_figure(img: np.ndarray, scenario: Scenario, path: str | Path, title: str, handles: list,
                values: tuple[float, float] | None = None) -> None:
    """Write ``img`` (a frame) with its title, legend and (for values) colour bar to ``path``."""
    mpl = require("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    W, H = scenario.width, scenario.height
    fig_w = 6.5 + (1.2 if values is not None else 0.0)
    fig, ax = plt.subplots(figsize=(fig_w, 5.2 * max(H / W, 0.5) + 1.6), dpi=120)
    ax.imshow(img, extent=(-0.5, W - 0.5, H - 0.5, -0.5), interpolation="nearest")
    step = max(1, (max(W, H) + 9) // 10)
    ax.set_xticks(range(0, W, step))
    ax.set_yticks(range(0, H, step))
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")
    ax.set_title(title, fontsize=10)
    if values is not None:
        sm = plt.cm.ScalarMappable(cmap=ListedColormap(fr.VALUE_RAMP / 255.0), norm=mpl.colors.Normalize(*values))
        fig.colorbar(sm, ax=ax, fraction=0.046, pad=0.04, label="game value (lower bound)")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, bbox_inches="tight", pad_inches=0.15)  # keep the legend below the axes in the picture
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run ``symgame render``."""
    from symgame.cli import _load
    from symgame.files import check_output
    from symgame.viz.layers import strategy_arrows, value_map
    from symgame.world import build_world

    suffix = Path(args.output).suffix.lower()
    if suffix not in (".png", ".svg"):
        raise UnsupportedError(f"-o {args.output}: expected a .png or .svg file name")
    require("matplotlib")
    check_output(args.output, [args.file])  # before the computation, as every command that writes
    if args.cell_px is not None and not 2 <= args.cell_px <= 200:
        raise UnsupportedError(f"--cell-px {args.cell_px}: expected 2 .. 200 pixels")
    scenario = _load(args)
    if scenario.graph is not None:
        return _run_graph(args, scenario)
    pose = parse_pose(args.view, scenario) if args.view else None
    world = build_world(scenario)
    values = arrows = None
    name = scenario.name or Path(args.file).stem
    parts = [name]
    refinement = Refinement(args.refine) if args.refine else (scenario.refinement or Refinement.ONE_STEP)
    result = solve_for_picture(args, scenario)
    if args.values:
        values = value_map(world, result.far_values)
        parts.append(f"game value per R cell (best heading, movers far), {refinement.value}; "
                     f"initial {result.game.value:.4f}, {result.engine} engine")
    if args.strategy:
        arrows = strategy_arrows(result.strategy.world, result.strategy)
        memo = "" if refinement.memoryless else " where the memory does not matter"
        parts.append(f"R's move per cell and heading with no mover seen{memo}, {refinement.value}, "
                     f"{result.engine} engine")
    if pose is not None:
        parts.append(f"cells visible from ({pose.x}, {pose.y}) facing {Heading(pose.heading).name}, "
                     f"range {scenario.view_range}, line of sight")
    px = args.cell_px or (fr.default_cell_px(scenario.width, scenario.height) if not args.strategy
                          else max(fr.default_cell_px(scenario.width, scenario.height), 40))
    scale = value_range(values) if values is not None else (0.0, 1.0)
    img = fr.draw_frame(world, cell_px=px, view=pose, values=values, value_range=scale, arrows=arrows)
    handles = legend_handles(scenario, view=pose is not None, strategy=arrows is not None, values=values is not None)
    save_figure(img, scenario, args.output, "\n".join(parts), handles, values=scale if values is not None else None)
    print(f"wrote {args.output} ({scenario.width} x {scenario.height} grid, {px} pixels per cell)")
    return 0


def solve_for_picture(args: argparse.Namespace, scenario: Scenario) -> SolveResult | None:
    """Return the solve that ``--values`` and ``--strategy`` draw, with the engine of ``--engine``.

    One solve: the game, with its far-block values for ``--values`` and, for a history
    refinement's ``--strategy``, its lifted chain (the controller reads it). None when the
    picture shows neither.
    """
    from symgame.cli import _options, _solve
    from symgame.results import SolveOptions

    if not (args.values or args.strategy):
        return None
    base = _options(args, scenario)
    return _solve(args, scenario, SolveOptions(refinement=base.refinement, history_cap=base.history_cap,
                                               lift=args.strategy and not base.refinement.memoryless, mdp=False,
                                               naive=False, precision=base.precision, far_values=args.values))


def _run_graph(args: argparse.Namespace, scenario: Scenario) -> int:
    """Run ``symgame render`` on a graph world (docs/semantics.md section 10.4): ``--view NODE``."""
    from symgame.viz.graph_picture import save_graph_figure
    from symgame.viz.layers import far_actions, value_map
    from symgame.world import build_world

    g = scenario.graph
    assert g is not None
    world = build_world(scenario)
    view = None
    parts = [scenario.name or Path(args.file).stem]
    if args.view:
        if args.view not in g.names:
            raise UnsupportedError(f"--view {args.view!r}: on a graph world give a node name, one of "
                                   f"{', '.join(g.names)}")
        view = g.names.index(args.view)
        parts.append(f"nodes visible from {args.view}")
    values = actions = None
    refinement = Refinement(args.refine) if args.refine else (scenario.refinement or Refinement.ONE_STEP)
    result = solve_for_picture(args, scenario)
    if args.values:
        values = value_map(world, result.far_values)[0]
        parts.append(f"game value per R node (movers far), {refinement.value}; initial {result.game.value:.4f}, "
                     f"{result.engine} engine")
    if args.strategy:
        actions = far_actions(world, result.strategy)
        parts.append(f"R's action per node (movers far), {refinement.value}, {result.engine} engine")
    save_graph_figure(world, args.output, "\n".join(parts), view=view, values=values, actions=actions)
    print(f"wrote {args.output} (graph of {g.n_nodes} nodes)")
    return 0
