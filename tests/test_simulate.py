"""Monte-Carlo simulation of controllers (`symgame simulate`).

The runs must agree with the exact lifted value (a 99 % Clopper-Pearson interval of 20,000
runs with a fixed seed contains it, for several scenarios and refinements), a controller
that drives into a wall never reaches the goal, and a seed fixes the runs.
"""

from __future__ import annotations

import json
from itertools import product
from pathlib import Path

import numpy as np
import pytest

import lang
from symgame.cli import main
from symgame.controller import ControllerTables, Observation
from symgame.explicit.engine import ExplicitEngine
from symgame.model import Heading, Refinement
from symgame.progress import Progress
from symgame.simulate import COLLISION, SUCCESS, TIMEOUT, clopper_pearson, consistency, simulate
from symgame.results import SolveOptions
from symgame.world import build_world
from symgame.world.cells import cell_tables

EX = Path(__file__).resolve().parent.parent / "examples"


def _synthesised(path: str, refinement: Refinement, **consts: int):
    scenario = lang.load_file(EX / path, {k: str(v) for k, v in consts.items()})
    options = SolveOptions(refinement=refinement, mdp=False, naive=False)
    result = ExplicitEngine().solve(scenario, options, Progress(None))
    return result.strategy, result.strategy.controller(), result.lifted.value


@pytest.mark.parametrize("path, refinement, consts", [
    pytest.param("sc1_grid.sg", Refinement.NONE, {"W": 5, "H": 5}, marks=pytest.mark.slow),
    ("sc1_grid.sg", Refinement.ONE_STEP, {"W": 5, "H": 5}),
    pytest.param("sc2_cross.sg", Refinement.ONE_STEP, {"N": 8}, marks=pytest.mark.slow),
    ("sc5_corridor_components.sg", Refinement.COMPONENTS, {"L": 8}),
    pytest.param("sc5_corridor.sg", Refinement.MULTI_STEP, {"L": 8}, marks=pytest.mark.slow),
    pytest.param("sc4_rooms_cameras.sg", Refinement.ONE_STEP, {}, marks=pytest.mark.slow),
])
def test_runs_agree_with_the_lifted_value(path, refinement, consts):
    strategy, ctrl, lifted = _synthesised(path, refinement, **consts)
    sim = simulate(strategy.world, strategy.tables, ctrl, runs=20_000, seed=7, max_steps=2_000)
    ok, (low, high) = consistency(sim, lifted, 0.99)
    assert ok, (path, refinement, sim.count(SUCCESS), lifted, low, high)
    assert sim.count(TIMEOUT) == 0 and sim.blocked_moves == 0
    assert sim.count(SUCCESS) + sim.count(COLLISION) == sim.runs
    # and the check can fail: a value 0.02 off is outside the interval of these runs
    assert not consistency(sim, max(0.0, lifted - 0.02) if lifted > 0.5 else lifted + 0.02, 0.99)[0]


def _always_forward(scenario) -> ControllerTables:
    """One memory state, every observation of the world known, always ``fwd``."""
    world = build_world(scenario)
    xy = [tuple(int(v) for v in c) for c in world.grid.free_cells]
    movers = [(c,) for c in xy] + [("far",)]
    obs = [Observation(robot=(x, y, h.name), turn=t, movers=m)
           for (x, y), h, t, m in product(xy, Heading, (0, 1), movers)]
    initial = Observation(robot=(*scenario.robot.start, scenario.robot.heading.name), turn=0, movers=("far",))
    return ControllerTables(observations=obs, initial_observation=obs.index(initial), initial_memory=0,
                            memory_size=1, update={(0, o): 0 for o in range(len(obs))}, action={0: 0})


def test_forward_into_the_wall_never_reaches_the_goal(tmp_path, capsys):
    scenario = lang.load_file(EX / "sc1_grid.sg", {"W": "5", "H": "5"})
    ctrl = _always_forward(scenario)
    world = build_world(scenario)
    sim = simulate(world, cell_tables(world), ctrl, runs=3_000, seed=1, max_steps=300)
    assert sim.count(SUCCESS) == 0
    assert sim.blocked_moves > 0 and sim.count(TIMEOUT) + sim.count(COLLISION) == sim.runs
    # the same through the command line, from a controller file
    path = tmp_path / "forward.json"
    doc = ctrl.to_json()
    doc["scenario"] = lang.format_scenario(scenario)
    path.write_text(json.dumps(doc))
    code = main(["simulate", str(EX / "sc1_grid.sg"), "-c", "W=5", "-c", "H=5", "--controller", str(path),
                 "--runs", "500", "--seed", "3", "--max-steps", "100", "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["successes"] == 0 and doc["blocked_moves"] > 0
    # a controller taking disabled movements has no exact value to compare with
    assert doc["lifted_value"] is None and doc["consistent"] is None


def test_same_seed_same_runs():
    strategy, ctrl, _ = _synthesised("sc1_grid.sg", Refinement.ONE_STEP, W=5, H=5)
    a = simulate(strategy.world, strategy.tables, ctrl, runs=4_000, seed=11, max_steps=500)
    b = simulate(strategy.world, strategy.tables, ctrl, runs=4_000, seed=11, max_steps=500)
    c = simulate(strategy.world, strategy.tables, ctrl, runs=4_000, seed=12, max_steps=500)
    assert np.array_equal(a.outcome, b.outcome) and np.array_equal(a.steps, b.steps)
    assert not np.array_equal(a.steps, c.steps)


def test_clopper_pearson_exact_ends():
    # k = 0: the upper end solves (1 - p)^n = alpha / 2
    assert clopper_pearson(0, 10, 0.95) == (0.0, pytest.approx(1 - 0.025 ** (1 / 10)))
    assert clopper_pearson(10, 10, 0.95) == (pytest.approx(0.025 ** (1 / 10)), 1.0)
    lo, hi = clopper_pearson(50, 100, 0.95)
    assert lo < 0.5 < hi and hi - lo == pytest.approx(0.2, abs=0.01)


def test_simulate_command_json_and_gif(tmp_path, capsys):
    gif = tmp_path / "run.gif"
    code = main(["simulate", str(EX / "sc1_grid.sg"), "-c", "W=6", "-c", "H=6", "--runs", "2000", "--seed", "5",
                 "--json", "-q", "--gif", str(gif), "--frames-of", "1"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("runs", "successes", "collisions", "timeouts", "success_rate", "ci95", "lifted_value", "mean_steps"):
        assert key in doc, key
    assert doc["runs"] == 2000 and doc["successes"] + doc["collisions"] + doc["timeouts"] == 2000
    lo, hi = doc["ci95"]
    assert lo <= doc["success_rate"] <= hi
    assert doc["mean_steps"] >= 10  # at least the 10 forward moves from (0, 0) to (5, 5)
    from PIL import Image

    from symgame.viz import frame as fr

    im = Image.open(gif)
    assert im.n_frames == doc["gif"]["frames"] >= 10
    first = np.asarray(im.convert("RGB"))
    px = first.shape[1] // 6
    assert tuple(first[px // 2, px // 2 + px // 5]) == fr.ROBOT  # R at (0, 0), its triangle points E
    assert tuple(first[5 * px + px // 2, 5 * px + px // 2]) == fr.MOVER  # the mover on its start cell


def test_inconsistency_is_warned(tmp_path, capsys):
    strategy, ctrl, lifted = _synthesised("sc1_grid.sg", Refinement.ONE_STEP, W=5, H=5)
    ctrl.lifted_value = lifted - 0.1  # a wrong recorded value in a controller file
    doc = ctrl.to_json()
    doc["scenario"] = lang.format_scenario(strategy.world.scenario)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(doc))
    assert main(["simulate", str(EX / "sc1_grid.sg"), "-c", "W=5", "-c", "H=5", "--controller", str(path),
                 "--runs", "5000", "--seed", "2"]) == 0
    cap = capsys.readouterr()
    assert "NOT consistent" in cap.out
    assert "warning: the lifted value" in cap.err and f"{lifted - 0.1:.6f}" in cap.err


def test_bad_simulate_input_is_exit_2(capsys):
    assert main(["simulate", str(EX / "tiny_3x3.sg"), "--runs", "0"]) == 2
    assert "--runs 0" in capsys.readouterr().err
    assert main(["simulate", str(EX / "tiny_3x3.sg"), "--gif", "x.png"]) == 2
    assert main(["simulate", str(EX / "tiny_3x3.sg"), "--controller", str(EX / "tiny_3x3.sg")]) == 2


def test_simulate_takes_the_strategy_of_any_engine(capsys):
    code = main(["simulate", str(EX / "tiny_3x3.sg"), "--runs", "3000", "--seed", "3",
                 "--engine", "symbolic", "--json", "-q"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert "symbolic engine" in doc["controller"]
    _, _, lifted = _synthesised("tiny_3x3.sg", Refinement.ONE_STEP)
    assert doc["lifted_value"] == pytest.approx(lifted, abs=1e-5) and doc["consistent"] is True


def test_the_animation_belief_holds_the_true_cells():
    from symgame.viz.animate import belief_supports

    strategy, ctrl, _ = _synthesised("sc1_grid.sg", Refinement.ONE_STEP, W=6, H=6)
    world = strategy.world
    tables = cell_tables(world)
    sim = simulate(world, tables, ctrl, runs=50, seed=1, max_steps=200, trace_run=3)
    supports = belief_supports(world, tables, sim.trace)
    assert len(supports) == len(sim.trace.positions) > 10
    sizes = []
    for sup, cells, p in zip(supports, sim.trace.cells, sim.trace.positions):
        assert sup[0, cells[0]]  # the true cell is always possible
        seen = tables.visible(np.array([world.view_of[p]]), np.array([cells[0]]))[0]
        assert sup[0].sum() == 1 if seen else not np.any(sup[0] & tables.visible(
            np.full(world.grid.n_free, world.view_of[p]), np.arange(world.grid.n_free)))
        sizes.append(int(sup[0].sum()))
    assert sizes[0] == 1 and max(sizes) > 1  # known at the start, then spreading out of view
