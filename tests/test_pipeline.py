"""The solve pipeline of `symgame.pipeline` (issue 10 item 2) and the engines' strategies (item 3).

The world is built once per engine and scenario (the refinement loop reuses it), each solve
times its own phases (no cumulative times read back from a shared `Progress`), and every
engine's strategy exports the same table and an equally safe controller, through the CLI's
``strategy`` and ``synthesize -o``, without the explicit engine.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import lang
import symgame.world
from symgame.cli import main
from symgame.engines import get_engine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.synthesis import synthesize

ROOT = Path(__file__).resolve().parent.parent
CORRIDOR = ROOT / "examples" / "sc5_corridor.sg"
ENGINES = ("explicit", "symbolic", "hybrid")


def _count_worlds(monkeypatch) -> list[int]:
    """Count every `World` built from now on (the constructor, whoever calls it)."""
    built: list[int] = []
    real = symgame.world.World

    def counting(*args, **kwargs):
        built.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(symgame.world, "World", counting)
    return built


def _out_of_reach(scenario) -> float:
    """Return a threshold no refinement reaches but the MDP allows: the loop tries every step."""
    return get_engine("explicit").solve(scenario, SolveOptions(lift=False, naive=False), silent()).mdp.value


@pytest.mark.parametrize("engine", ["explicit", "hybrid"])
def test_synthesize_builds_the_world_once(monkeypatch, engine):
    scenario = lang.load_file(CORRIDOR, {"L": 6})
    threshold = _out_of_reach(scenario)
    built = _count_worlds(monkeypatch)
    result = synthesize(scenario, get_engine(engine), threshold=threshold, progress=silent())
    solved = [s for s in result.steps if s.result is not None]
    assert len(solved) >= 4  # none, one-step, components, multi-step caps: many solves ...
    assert len(built) == 1  # ... of one world


def test_a_new_scenario_gets_its_own_world(monkeypatch):
    engine = get_engine("explicit")
    built = _count_worlds(monkeypatch)
    a = lang.load_file(CORRIDOR, {"L": 5})
    b = lang.load_file(CORRIDOR, {"L": 6})
    options = SolveOptions(lift=False, mdp=False, naive=False)
    ra, rb = engine.solve(a, options, silent()), engine.solve(b, options, silent())
    assert len(built) == 2
    assert ra.game.states != rb.game.states


@pytest.mark.parametrize("engine", ENGINES)
def test_each_solve_times_its_own_phases(engine):
    """Times come from the solve itself: a progress that has run before does not add to them."""
    scenario = lang.load_file(ROOT / "examples" / "tiny_3x3.sg")
    progress = silent()
    for phase in ("world", "build game", "solve game", "build lifted", "solve lifted", "build mdp", "solve mdp",
                  "build naive", "solve naive", "convert game"):
        progress.times[phase] = 1000.0  # as if a long solve had used this progress before
    result = get_engine(engine).solve(scenario, SolveOptions(), progress)
    for name in ("game", "lifted", "mdp", "naive"):
        m = getattr(result, name)
        assert 0 < m.build_seconds < 1000 and 0 < m.solve_seconds < 1000, name
    assert all(0 <= t < 1000 for t in result.times.values())
    assert result.game.solve_seconds == result.times["solve game"]


def test_synthesize_reports_per_step_times():
    scenario = lang.load_file(CORRIDOR, {"L": 6})
    result = synthesize(scenario, get_engine("explicit"), threshold=_out_of_reach(scenario), progress=silent())
    assert sum(s.result is not None for s in result.steps) >= 4
    for step in result.steps[1:]:
        if step.result is not None:  # each step's model times lie within that step's own time
            g = step.result.game
            assert g.build_seconds + g.solve_seconds <= step.seconds, step.step.label


@pytest.mark.parametrize("engine", ["explicit", "hybrid"])
def test_a_strategy_evaluates_to_its_lifted_value(engine):
    """`Strategy.evaluate` (the controller on the world POMDP) lies in the lifted chain's interval."""
    from symgame.strategy import Strategy

    scenario = lang.load_file(ROOT / "examples" / "tiny_3x3.sg")
    result = get_engine(engine).solve(scenario, SolveOptions(mdp=False, naive=False), silent())
    strategy: Strategy = result.strategy
    assert strategy.world.scenario is scenario and strategy.refinement is Refinement.ONE_STEP
    value = strategy.evaluate()
    assert result.lifted.lower - 1e-9 <= value <= result.lifted.upper + 1e-9


# -- every engine's strategy through the CLI ---------------------------------------------------

CASES = {"tiny-one-step": ("tiny_3x3.sg", {}, "one-step"), "corridor-none": ("sc5_corridor.sg", {"L": 5}, "none")}
"""Small examples where every engine runs and the symbolic engine's strategy is the explicit one's.

(The engines rank progress alike, docs/symbolic.md "Ties", but the symbolic engine's own
lower iterate may still decide a tie otherwise: sc1_grid 4x4 gets another action in one block,
lifted 438 states against 440, values 9e-9 apart, as tests/baselines/solve.json records.)"""


def _cli(capsys, *argv: str) -> str:
    code = main(list(argv))
    out = capsys.readouterr().out
    assert code == 0, out
    return out


def _strategy_file(tmp_path, capsys, engine: str, case: tuple, fmt: str) -> Path:
    example, consts, refinement = case
    out = tmp_path / f"{engine}-{fmt}.json"
    _cli(capsys, "strategy", str(ROOT / "examples" / example), *[a for k, v in consts.items() for a in ("-c", f"{k}={v}")],
         "--refine", refinement, "--format", fmt, "--engine", engine, "-o", str(out), "-q")
    return out


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("engine", ["symbolic", "hybrid"])
def test_every_engine_writes_the_same_strategy_table(tmp_path, capsys, engine, case):
    """The table of a BDD strategy (listed from its minterms) is the explicit engine's file."""
    mine = json.loads(_strategy_file(tmp_path, capsys, engine, CASES[case], "table").read_text())
    theirs = json.loads(_strategy_file(tmp_path, capsys, "explicit", CASES[case], "table").read_text())
    assert theirs["entries"]  # a strategy with decisions
    assert mine == theirs


def _evaluate(capsys, path: Path) -> dict:
    return json.loads(_cli(capsys, "evaluate", str(path), "--json"))


@pytest.mark.parametrize("case", list(CASES) + ["tiny-multi-step"])
@pytest.mark.parametrize("engine", ["symbolic", "hybrid"])
def test_every_engine_writes_an_equally_safe_controller(tmp_path, capsys, engine, case):
    """``strategy`` writes each engine's controller; its exact evaluation is the explicit one's."""
    spec = CASES.get(case, ("tiny_3x3.sg", {}, "multi-step"))
    mine_path = _strategy_file(tmp_path, capsys, engine, spec, "controller")
    theirs_path = _strategy_file(tmp_path, capsys, "explicit", spec, "controller")
    mine, theirs = json.loads(mine_path.read_text()), json.loads(theirs_path.read_text())
    # the same observations and as many memories (numbered by each engine's block order) ...
    assert mine["observations"] == theirs["observations"] and mine["memory_size"] == theirs["memory_size"]
    assert len(mine["update"]) == len(theirs["update"]) and len(mine["action"]) == len(theirs["action"])
    # ... and the same exact safety, within the certified interval of the lifted value the engine reported
    value, explicit_value = _evaluate(capsys, mine_path)["value"], _evaluate(capsys, theirs_path)["value"]
    assert value == pytest.approx(explicit_value, abs=1e-9)
    assert value == pytest.approx(mine["lifted_value"], abs=1e-6)


@pytest.mark.parametrize("engine", ["symbolic", "hybrid"])
def test_synthesize_o_works_with_every_engine(tmp_path, capsys, engine):
    outs = {}
    for eng in ("explicit", engine):
        out = tmp_path / f"{eng}.json"
        _cli(capsys, "synthesize", str(ROOT / "examples" / "tiny_3x3.sg"), "--threshold", "0.5", "--engine", eng,
             "-o", str(out), "-q")
        outs[eng] = _evaluate(capsys, out)
    assert outs[engine]["value"] == pytest.approx(outs["explicit"]["value"], abs=1e-9)


@pytest.mark.parametrize("engine", ["symbolic", "hybrid"])
def test_prism_dtmc_export_with_every_engine(tmp_path, capsys, engine):
    texts = {}
    for eng in ("explicit", engine):
        out = tmp_path / f"{eng}.prism"
        _cli(capsys, "export", str(ROOT / "examples" / "tiny_3x3.sg"), "--format", "prism-dtmc", "--engine", eng,
             "-o", str(out), "-q")
        # the header notes the game value, which the MTBDD checker gives without an interval
        texts[eng] = [line for line in out.read_text().splitlines() if "Game value" not in line]
    assert texts[engine] == texts["explicit"]


def test_exporters_and_the_strategy_command_run_no_engine_themselves():
    """The exporters take a strategy; they import no engine (and the CLI no engine internals)."""
    import ast

    for path in sorted((ROOT / "symgame" / "export").glob("*.py")) + [ROOT / "symgame" / "cli.py"]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.endswith(".engine") and node.module != "symgame.symbolic.hybrid", \
                    f"{path.name} imports {node.module}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
