"""The shield's fixpoint (symgame.explicit.shield), its JSON file, its runtime and ``symgame shield``."""

from __future__ import annotations

import functools

import json
import subprocess
import sys

import numpy as np
import pytest

from symgame.cli import main
from symgame.explicit.game import build_abstract_game
from symgame.explicit.lifting import build_lifted_chain
from symgame.explicit.mdp import MOVE
from symgame.explicit.shield import (COMPARE_SLACK, _restricted, compute_shield, decision_rows, shield_tables)
from symgame.model import Refinement
from symgame.shield import Shield, ShieldError, ShieldTables
from symgame.solving import reach_probabilities, solve_game
from symgame.world import build_world
from symgame.world.cells import cell_tables

import lang
from conftest import ROOT

CASES = [("tiny_3x3.sg", None), ("sc1_grid.sg", (("W", 5), ("H", 5)))]
SC1 = (("W", 5), ("H", 5))


@functools.lru_cache(maxsize=None)
def _shield(name, constants, p, rule="route"):
    world, _, abstract = _game(name, constants)
    return compute_shield(abstract, world, p, rule=rule)


@functools.lru_cache(maxsize=None)
def _game(name, constants=None, refinement=Refinement.ONE_STEP):
    scenario = lang.load_file(ROOT / "examples" / name, dict(constants or ()))
    world = build_world(scenario)
    tables = cell_tables(world)
    return world, tables, build_abstract_game(world, tables, refinement)


def _decisions(abstract, world, result):
    """Return per decision memory: rows, labels, allowed, game values, strategy mask."""
    game = abstract.game
    owner = game.choice_owner()
    dec = np.flatnonzero(result.decision_row)
    out = {}
    for r in dec:  # test only: a readable per-block view
        out.setdefault(int(owner[r]), []).append(int(r))
    return out


@pytest.mark.parametrize("name,constants,rule,p", [
    ("tiny_3x3.sg", None, "route", 0.3), ("sc1_grid.sg", SC1, "route", 0.8), ("tiny_3x3.sg", None, "value", 0.5),
    pytest.param("tiny_3x3.sg", None, "route", 0.8, marks=pytest.mark.slow),
    pytest.param("sc1_grid.sg", SC1, "route", 0.3, marks=pytest.mark.slow),
    pytest.param("sc1_grid.sg", SC1, "value", 0.8, marks=pytest.mark.slow)])
def test_guarantee_and_allowed_values(name, constants, rule, p):
    world, _, abstract = _game(name, constants)
    res = _shield(name, constants, p, rule)
    assert res.game_value >= p  # these examples allow p
    assert res.guaranteed >= p - COMPARE_SLACK
    assert res.guaranteed <= res.game_value + 1e-7
    label = abstract.game.choice_label
    for b, rows in _decisions(abstract, world, res).items():
        allowed = [r for r in rows if res.sets.allowed[r]]
        assert allowed, f"block {b} allows nothing"
        best = max(res.q_game[r] for r in rows)
        low = [r for r in allowed if res.q_game[r] < p - 1e-7]
        if low:  # a movement below p only as the fallback, and then it is a best one
            assert allowed == low and len(allowed) == 1 and res.strategy_row[allowed[0]]
            assert res.q_game[allowed[0]] >= best - 1e-7
            assert res.sets.fallback[b]
        assert len({int(label[r]) for r in allowed}) == len(allowed)


@pytest.mark.parametrize("name,constants", [CASES[0], pytest.param(*CASES[1], marks=pytest.mark.slow)])
def test_threshold_zero_allows_every_movement(name, constants):
    res = _shield(name, constants, 0.0)
    assert np.array_equal(res.sets.allowed[res.decision_row], np.ones(int(res.decision_row.sum()), bool))
    assert not res.sets.fallback.any()


def test_all_actions_of_value_p_let_a_looping_agent_fail():
    """The naive shield (every movement of game value >= p) guarantees far less than p: turning forever."""
    world, _, abstract = _game("sc1_grid.sg", SC1)
    game = abstract.game
    p = 0.3
    sol = solve_game(game, method="gauss-seidel")
    q = game.matrix @ sol.values
    decision = decision_rows(abstract, world)
    owner = game.choice_owner()
    naive = decision & (q >= p)
    empty = np.bincount(owner[naive], minlength=game.n_states) == 0
    naive |= decision & empty[owner]  # a block where nothing reaches p keeps every movement
    state = np.zeros(game.n_states, bool)
    state[owner[decision]] = True
    worst = solve_game(_restricted(game, naive | ~decision, state), method="gauss-seidel").values[game.initial]
    assert worst < 0.1 < p
    assert _shield("sc1_grid.sg", SC1, p).guaranteed >= p


@pytest.mark.parametrize("name,constants", [CASES[1], pytest.param(*CASES[0], marks=pytest.mark.slow)])
def test_every_obeying_block_strategy_is_at_least_guaranteed(name, constants):
    """Exact lifted values (the world POMDP) of obeying strategies: worst choice, and random choices."""
    world, tables, abstract = _game(name, constants)
    res = _shield(name, constants, 0.8)
    game = abstract.game
    owner = game.choice_owner()
    rng = np.random.default_rng(7)
    dec = np.flatnonzero(res.decision_row & res.sets.allowed)
    for trial in range(3):
        key = res.sets.q_worst[dec] if trial == 0 else rng.random(dec.size)  # trial 0: the worst movement
        order = np.lexsort((key, owner[dec]))
        first = np.ones(order.size, bool)
        first[1:] = owner[dec][order][1:] != owner[dec][order][:-1]
        pick = dec[order][first]
        actions = np.full(abstract.n_blocks, MOVE, dtype=np.int64)
        actions[owner[pick]] = game.choice_label[pick]
        lifted = build_lifted_chain(world, tables, abstract, actions)
        value = reach_probabilities(lifted.chain, tolerance=1e-12, method="gauss-seidel")[lifted.chain.initial]
        assert value >= res.guaranteed - 1e-6, trial


def test_shield_raises_the_internal_threshold_when_needed():
    world, _, abstract = _game("sc1_grid.sg", SC1)
    res = compute_shield(abstract, world, 0.9)
    assert res.guaranteed >= 0.9 - COMPARE_SLACK
    assert res.sets.threshold >= 0.9


def test_json_round_trip_and_numpy_only(tmp_path):
    shield = Shield.from_scenario(ROOT / "examples/tiny_3x3.sg", 0.8)  # the public way, scenario embedded
    path = tmp_path / "shield.json"
    shield.save(path)
    again = Shield.load(path)
    for name in ("decisions", "decision_allowed", "robot_update", "mover_update", "block_observation", "fallback"):
        assert np.array_equal(getattr(again.tables, name), getattr(shield.tables, name)), name
    assert again.guaranteed == shield.guaranteed and again.tables.scenario == shield.tables.scenario
    code = (
        "import sys\n"
        "for m in ('scipy', 'lark', 'lang', 'dd', 'gymnasium'): sys.modules[m] = None\n"
        "from symgame.shield import Shield\n"
        f"s = Shield.load({str(path)!r}); s.reset()\n"
        "o = s.tables.observations[s.tables.block_observation[s.memory]]\n"
        "print(sorted(s.allowed(o)), s.guaranteed)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    o0 = shield.tables.observations[shield.tables.block_observation[shield.tables.initial_memory]]
    shield.reset()
    assert out[0] == str(sorted(shield.allowed(o0))).replace(" ", "")[0:len(out[0])]


def test_bad_shield_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ShieldError, match=r"x.json:1:2: not JSON"):
        Shield.load(p)
    p.write_text(json.dumps({"format": "symgame-controller/1"}))
    with pytest.raises(ShieldError, match="not a symgame shield"):
        Shield.load(p)
    with pytest.raises(ShieldError, match="malformed"):
        ShieldTables.from_json({"format": "symgame-shield/1"})


@functools.lru_cache(maxsize=None)
def _components_shield() -> Shield:
    world, _, abstract = _game("sc2_cross.sg", (("N", 6),), Refinement.COMPONENTS)
    return Shield(shield_tables(abstract, world, compute_shield(abstract, world, 0.5)))


def test_runtime_follows_the_blocks_of_the_game():
    """Along random obeying plays of the game, update() lands on the block the game reached."""
    shield = _components_shield()
    tables = shield.tables
    obs = tables.observations
    # walk the tables: R's move, then the mover's, picking successors at random
    rng = np.random.default_rng(3)
    ru, mu = tables.robot_update, tables.mover_update
    for _ in range(20):
        shield.reset()
        m = tables.initial_memory
        for _ in range(30):
            o = obs[tables.block_observation[m]]
            allowed = sorted(shield.allowed(o))
            if not allowed:
                break
            a = allowed[rng.integers(len(allowed))]
            r1 = ru[(ru[:, 0] == m) & (ru[:, 1] == a)]
            m1 = r1[rng.integers(len(r1)), 3]
            r2 = mu[mu[:, 0] == m1]
            if len(r2) == 0:  # goal or collision after R's move
                break
            m2 = r2[rng.integers(len(r2)), 2]
            trace = [obs[tables.block_observation[m1]], obs[tables.block_observation[m2]]]
            shield.update(trace[-1], a, trace=trace)
            assert shield.memory == m2
            m = m2


def test_history_refinement_needs_the_trace():
    shield = _components_shield()
    shield.reset()
    o = shield.tables.observations[shield.tables.block_observation[shield.memory]]
    a = min(shield.allowed(o))
    with pytest.raises(ShieldError, match="trace"):
        shield.update(o, a)
    assert shield._by_obs is None  # here R's turn does not tell the components apart
    world, _, abstract = _game("tiny_3x3.sg")
    one = Shield(shield_tables(abstract, world, _shield("tiny_3x3.sg", None, 0.8)))
    assert one._by_obs is not None  # one-step: a block at R's turn is its observation


def test_cli_shield(capsys, tmp_path):
    out = tmp_path / "s.json"
    code = main(["shield", str(ROOT / "examples/tiny_3x3.sg"), "--threshold", "0.5", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    doc = json.loads(out.read_text())
    assert doc["format"] == "symgame-shield/1" and doc["guaranteed"] >= 0.5
    assert f"guaranteed {doc['guaranteed']:.6f}" in text
    code = main(["shield", str(ROOT / "examples/sc1_grid.sg"), "--threshold", "1.5", "-o", str(out)])
    assert code == 2 and "threshold 1.5" in capsys.readouterr().err
    code = main(["shield", str(ROOT / "examples/tiny_3x3.sg"), "-o", str(out)])
    assert code == 2 and "--threshold" in capsys.readouterr().err
    code = main(["shield", str(ROOT / "examples/tiny_3x3.sg"), "--threshold", "0.9", "-o", str(out)])
    assert code == 0 and "note: the game value" in capsys.readouterr().out
