"""Pixel checks of `symgame render` and its frame renderer, read back from the image arrays.

The expected facts come from the scenario and from the strategy table of the explicit
engine (`Strategy.observation_table`), not from the drawing code: the goal and obstacle cells
have their colours, the view shades exactly the cells the semantics makes visible (checked
on cells chosen by hand), and each arrow's head lies on the side of the strategy's move.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

import lang
from symgame.explicit.engine import ExplicitEngine
from symgame.model import Heading, Refinement
from symgame.progress import Progress
from symgame.results import SolveOptions
from symgame.viz import frame as fr
from symgame.viz.layers import strategy_arrows, value_map
from symgame.world import build_world

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"
PX = 60


def _pixel(img: np.ndarray, x: int, y: int, u: float = 0.5, v: float = 0.5) -> tuple[int, ...]:
    return tuple(int(c) for c in img[int((y + v) * PX), int((x + u) * PX)])


def test_goal_and_obstacle_cells_have_their_colours():
    scenario = lang.load_file(EX / "sc4_rooms.sg")
    img = fr.draw_frame(build_world(scenario), cell_px=PX, mover_starts=False)
    assert img.shape == (20 * PX, 10 * PX, 3) and img.dtype == np.uint8
    gx, gy = next(iter(scenario.robot.goals))
    assert _pixel(img, gx, gy, 0.2, 0.2) == fr.GOAL
    assert _pixel(img, 0, 10) == fr.OBSTACLE  # the wall across row 10
    assert _pixel(img, 4, 10) == fr.FREE  # the doorway
    assert _pixel(img, 5, 5) == fr.FREE


def test_view_shades_only_visible_cells():
    scenario = lang.load_file(EX / "sc4_rooms.sg")
    img = fr.draw_frame(build_world(scenario), cell_px=PX, view=fr.Pose(4, 8, int(Heading.S)), mover_starts=False)
    # in range and in line of sight, through the doorway
    for cell in [(4, 11), (5, 11), (1, 5), (7, 9)]:
        assert _pixel(img, *cell, 0.2, 0.2) == fr.VIEW, cell
    # (1, 11): the segment from (4, 8) crosses the wall cell (2, 10); (8, 8): 4 columns away, out of range;
    # (4, 4): 4 rows away
    for cell in [(1, 11), (0, 11), (8, 8), (4, 4), (9, 19)]:
        assert _pixel(img, *cell, 0.2, 0.2) != fr.VIEW, cell


def _arrow_direction(img: np.ndarray, x: int, y: int, slot: int) -> tuple[int | None, tuple[int, ...] | None]:
    """Read the arrow of heading slot ``slot`` of cell (x, y): its direction and colour."""
    found = []
    cx, cy = 0.5 + 0.25 * Heading(slot).delta[0], 0.5 + 0.25 * Heading(slot).delta[1]
    for d in range(4):
        dx, dy = Heading(d).delta
        nx, ny = -dy, dx
        head = [_pixel(img, x, y, cx + 0.04 * dx + s * 0.06 * nx, cy + 0.04 * dy + s * 0.06 * ny) for s in (1, -1)]
        tail = [_pixel(img, x, y, cx - 0.04 * dx + s * 0.06 * nx, cy - 0.04 * dy + s * 0.06 * ny) for s in (1, -1)]
        if all(p != fr.FREE for p in head) and all(p == fr.FREE for p in tail):
            found.append((d, head[0]))
    if len(found) != 1:
        return None, None
    return found[0]


def test_arrows_point_the_strategy_way():
    scenario = lang.load_file(EX / "sc1_grid.sg", {"W": "5", "H": "5"})
    result = ExplicitEngine().solve(scenario, SolveOptions(lift=False, mdp=False, naive=False), Progress(None))
    table = result.strategy.observation_table().table
    strategy = result.strategy
    img = fr.draw_frame(strategy.world, cell_px=PX, arrows=strategy_arrows(strategy.world, strategy), mover_starts=False,
                        robot=fr.Pose(4, 4, 0))  # R drawn on the goal, out of the arrows' way
    checked = 0
    for (robot, movers), action in table.items():
        if movers != ("far",):
            continue
        x, y, h = robot
        slot = int(Heading[h])
        want = {"fwd": slot, "left": (slot - 1) % 4, "right": (slot + 1) % 4}[action]
        got, colour = _arrow_direction(img, x, y, slot)
        assert got == want, (robot, action, got)
        assert colour == (fr.ARROW_FWD if action == "fwd" else fr.ARROW_TURN)
        checked += 1
    assert checked >= 40  # most of the 24 x 4 far decisions are reachable


def test_value_map_holds_the_game_values():
    scenario = lang.load_file(EX / "sc1_grid.sg", {"W": "6", "H": "6"})
    result = ExplicitEngine().solve(scenario, SolveOptions(lift=False, mdp=False, naive=False, far_values=True),
                                    Progress(None))
    game, world = result.game, result.strategy.world
    values = value_map(world, result.far_values)
    # R starts at (0, 0) facing E with the mover out of view: that far block is the initial one,
    # and the map shows the best heading, so at least the game value
    assert values[0, 0] >= game.value - 1e-9
    finite = values[np.isfinite(values)]
    assert finite.size >= 30 and np.all((finite >= 0) & (finite <= 1 + 1e-9))
    lo, hi = 0.5, 1.0
    img = fr.draw_frame(world, cell_px=PX, values=values, value_range=(lo, hi), mover_starts=False,
                        robot=fr.Pose(5, 5, 0))
    for y in range(6):
        for x in range(6):
            if (x, y) == (5, 5):
                continue
            v = values[y, x]
            expect = fr.NO_VALUE if np.isnan(v) else tuple(int(c) for c in fr.VALUE_RAMP[int(round((v - lo) / (hi - lo) * 255))])
            assert _pixel(img, x, y, 0.2, 0.8) == expect, (x, y, v)


def test_render_command_writes_png_and_svg(tmp_path):
    from symgame.cli import main

    png = tmp_path / "sc4.png"
    assert main(["render", str(EX / "sc4_rooms_cameras.sg"), "-o", str(png), "--view", "4,8,S"]) == 0
    import matplotlib.image as mpimg

    pic = (mpimg.imread(png)[:, :, :3] * 255).round().astype(np.uint8)
    colours = {tuple(c) for c in pic.reshape(-1, 3)[:: 7]}
    assert fr.OBSTACLE in colours and fr.GOAL in colours and fr.CAMERA in colours
    svg = tmp_path / "sc1.svg"
    assert main(["render", str(EX / "sc1_grid.sg"), "-c", "W=6", "-c", "H=6", "-o", str(svg), "--values",
                 "--strategy"]) == 0
    assert svg.read_text().lstrip().startswith("<?xml")


def _run(*argv: str, env_path: str | None = None) -> subprocess.CompletedProcess:
    import os

    env = dict(os.environ)
    if env_path:
        env["PYTHONPATH"] = env_path + os.pathsep + env["PYTHONPATH"]
    return subprocess.run([sys.executable, "-m", "symgame.cli", *argv], capture_output=True, text=True, env=env,
                          cwd=ROOT)


def test_bad_render_input_is_exit_2(tmp_path, capsys):
    from symgame.cli import main

    sc4 = str(EX / "sc4_rooms.sg")
    assert main(["render", sc4, "-o", str(tmp_path / "x.png"), "--view", "0,10,N"]) == 2
    assert "not a free cell" in capsys.readouterr().err
    assert main(["render", sc4, "-o", str(tmp_path / "x.png"), "--view", "1,1,Q"]) == 2
    assert "HEADING one of N, E, S, W" in capsys.readouterr().err
    assert main(["render", sc4, "-o", str(tmp_path / "x.jpg")]) == 2
    assert ".png or .svg" in capsys.readouterr().err


def test_missing_viz_extra_is_named(tmp_path):
    # a matplotlib that cannot be imported, first on the path
    (tmp_path / "matplotlib").mkdir()
    (tmp_path / "matplotlib" / "__init__.py").write_text("raise ImportError('blocked for the test')\n")
    r = _run("render", "examples/tiny_3x3.sg", "-o", str(tmp_path / "x.png"), env_path=str(tmp_path))
    assert r.returncode == 2
    assert "pip install 'symgame[viz]'" in r.stderr and "Traceback" not in r.stderr
    r = _run("check", "examples/tiny_3x3.sg", env_path=str(tmp_path))
    assert r.returncode == 0  # the other commands do not need the extra


def _strategy(engine, path: str, refinement: Refinement, **consts: int):
    from symgame.engines import get_engine

    scenario = lang.load_file(EX / path, {k: str(v) for k, v in consts.items()})
    options = SolveOptions(refinement=refinement, lift=not refinement.memoryless, mdp=False, naive=False)
    return get_engine(engine).solve(scenario, options, Progress(None)).strategy


def test_arrows_of_every_engine_come_through_the_strategy_protocol():
    from symgame.viz.layers import far_actions

    explicit = _strategy("explicit", "sc1_grid.sg", Refinement.ONE_STEP, W=6, H=3)
    want = far_actions(explicit.world, explicit)
    assert np.count_nonzero(want >= 0) >= 20
    hybrid = _strategy("hybrid", "sc1_grid.sg", Refinement.ONE_STEP, W=6, H=3)  # the same sparse checker
    assert np.array_equal(far_actions(hybrid.world, hybrid), want)


def test_arrows_of_the_symbolic_engine():
    from symgame.viz.layers import far_actions

    explicit = _strategy("explicit", "sc1_grid.sg", Refinement.ONE_STEP, W=6, H=3)
    want = far_actions(explicit.world, explicit)
    symbolic = _strategy("symbolic", "sc1_grid.sg", Refinement.ONE_STEP, W=6, H=3)
    got = far_actions(symbolic.world, symbolic)
    assert np.array_equal(got >= 0, want >= 0)  # the same far observations are reached and decided


def test_history_arrows_are_the_moves_of_the_far_blocks():
    from symgame.explicit.engine import far_blocks
    from symgame.viz.layers import far_actions

    strategy = _strategy("explicit", "sc5_corridor_components.sg", Refinement.COMPONENTS, L=8)
    got = far_actions(strategy.world, strategy)
    blocks = far_blocks(strategy.world, strategy.tables, strategy.abstract)
    old = np.where(blocks >= 0, strategy.actions[np.maximum(blocks, 0)], -1)
    decided = got >= 0
    assert np.count_nonzero(decided) >= 8
    # where every memory at "no mover seen" agrees, the least informed far block (a memory there) agrees too
    reached = decided & (blocks >= 0)
    assert np.count_nonzero(reached) >= 8 and np.array_equal(got[reached], old[reached])


SMALL = """scenario "small"; grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); mover VC at (3, 0); view 1;"""
"""A world where R sees little (view 1), so most far blocks carry a history under the history refinements."""


def _far_values(engine: str, refinement: Refinement) -> tuple[np.ndarray, float]:
    from symgame.engines import get_engine

    options = SolveOptions(refinement=refinement, lift=False, mdp=False, naive=False, far_values=True)
    result = get_engine(engine).solve(lang.load_string(SMALL), options, Progress(None))
    return result.far_values, result.game.value


def _same_values(got: np.ndarray, want: np.ndarray, slack: float) -> None:
    assert np.array_equal(np.isnan(got), np.isnan(want))  # the same far blocks are reached
    assert np.nanmax(np.abs(got - want)) <= slack


def test_far_values_of_the_hybrid_engine_are_the_explicit_ones():
    for refinement in (Refinement.ONE_STEP, Refinement.COMPONENTS):  # multi-step: the render test below
        want, value = _far_values("explicit", refinement)
        assert np.count_nonzero(~np.isnan(want)) >= 30, refinement
        assert np.nanmin(want) <= value <= np.nanmax(want)  # the initial block is a far one here
        got, _ = _far_values("hybrid", refinement)
        _same_values(got, want, 1e-9)


def test_far_values_of_the_symbolic_engine_are_the_explicit_ones():
    # the MTBDD checker's value ADD, read at the far blocks (components: history bits per mover)
    want, _ = _far_values("explicit", Refinement.COMPONENTS)
    got, _ = _far_values("symbolic", Refinement.COMPONENTS)
    _same_values(got, want, 1e-6)


def test_render_values_come_from_the_chosen_engine(tmp_path, monkeypatch):
    from symgame.cli import main
    from symgame.explicit import engine as explicit_engine
    from symgame.viz import render

    def no_explicit_game(*args, **kwargs):
        raise AssertionError("render --values built the explicit game")

    drawn, solved = {}, {}

    def draw(world, **kwargs):
        drawn["values"] = kwargs["values"]
        return real_draw(world, **kwargs)

    def solve(args, scenario):
        solved["result"] = result = real_solve(args, scenario)
        return result

    want, _ = _far_values("explicit", Refinement.MULTI_STEP)  # before the explicit game is forbidden
    real_draw, real_solve = fr.draw_frame, render.solve_for_picture
    monkeypatch.setattr(explicit_engine, "build_abstract_game", no_explicit_game)
    monkeypatch.setattr(fr, "draw_frame", draw)
    monkeypatch.setattr(render, "solve_for_picture", solve)
    path = tmp_path / "small.sg"
    path.write_text(SMALL)
    assert main(["render", str(path), "-o", str(tmp_path / "v.png"), "--values", "--engine", "hybrid",
                 "--refine", "multi-step", "-q"]) == 0
    result = solved["result"]
    assert result.engine == "hybrid"
    picture = drawn["values"]
    assert np.array_equal(picture, value_map(result.strategy.world, result.far_values), equal_nan=True)
    assert np.count_nonzero(np.isfinite(picture)) >= 8
    _same_values(result.far_values, want, 1e-9)

