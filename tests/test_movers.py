"""Mover movement models (docs/semantics.md section 10.1, issue 14 item 1).

`stay 0` and `chase 0` are the uniform model bit for bit; the explicit, symbolic and hybrid
engines agree on the new examples and on random worlds that draw the new parameters; the
exported MDP, lifted chain and game agree with Storm; hand-computed values; the language's
errors.
"""

from __future__ import annotations

import json
import dataclasses
from fractions import Fraction
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds

import lang
from lang.errors import LanguageError
from lang.printer import format_scenario
from symgame.cli import main
from symgame.engines import get_engine
from symgame.model import Mover, MoverRule, Refinement, Region, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.world import build_world

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-6


def _solve(engine: str, scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP, **kw):
    opts = SolveOptions(refinement=refinement, tolerance=1e-9, **kw)
    return get_engine(engine).solve(scenario, opts, silent())


def _with_model(scenario: Scenario, **model) -> Scenario:
    return dataclasses.replace(scenario, movers=tuple(dataclasses.replace(m, **model) for m in scenario.movers))


def _assert_same(a, b, lifted_counts: bool = False) -> None:
    for model in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, model), getattr(b, model)
        if x is None or y is None:
            assert x is None and y is None, model
            continue
        assert x.value == pytest.approx(y.value, abs=TOL), model
        if model != "lifted" or lifted_counts:
            assert (x.states, x.choices, x.transitions) == (y.states, y.choices, y.transitions), model


# -- language ----------------------------------------------------------------------------------

BASE = "grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); obstacle (2, 1);\n"


def test_models_parse_exactly_and_round_trip():
    s = lang.load_string(BASE + "mover A at (3, 0) stay 0.1 chase 0.6; mover B at (0, 2) toward (3, 2) 1/3;"
                                "mover C at (1, 2) avoid 1;")
    a, b, c = s.movers
    assert (a.stay, a.rule, a.weight) == (Fraction(1, 10), MoverRule.CHASE, Fraction(3, 5))
    assert (b.rule, b.weight, b.target) == (MoverRule.TOWARD, Fraction(1, 3), (3, 2))
    assert c.rule is MoverRule.AVOID and c.weight == 1
    assert lang.load_string(format_scenario(s)) == s


@pytest.mark.parametrize("clauses, message", [
    ("stay 1.5", "outside [0, 1]"),
    ("chase -1/2", "outside [0, 1]"),
    ("stay 0.5 chase 0.6", "above 1"),
    ("chase 0.1 avoid 0.1", "at most one of chase, avoid, toward"),
    ("toward (9, 0) 0.5", "outside the 4 x 3 grid"),
    ("toward (2, 1) 0.5", "a 'toward' target must be a free cell"),
    ("stay 1/0", "division by zero"),
])
def test_model_errors_point_at_the_clause(clauses, message):
    with pytest.raises(LanguageError) as err:
        lang.load_string(BASE + f"mover A at (3, 0) {clauses};", "m.sg")
    text = str(err.value)
    assert message in text and text.startswith("m.sg:2:")


# -- world tables --------------------------------------------------------------------------------


def test_tables_are_exact_distributions_and_shared():
    s = lang.load_string(BASE + "mover A at (3, 0) stay 1/3 chase 1/2; mover B at (0, 2) stay 1/3 chase 1/2;"
                                "mover C at (1, 2) toward (3, 2) 0.5; mover D at (1, 0);")
    w = build_world(s)
    assert w.moves[0] is w.moves[1] and w.moves[0].robot_dependent and not w.moves[2].robot_dependent
    assert w.moves[3].uniform is w.mover
    F = w.grid.n_free
    for t in w.moves:
        cells = np.repeat(np.arange(F), F)
        rc = np.tile(np.arange(F), F)
        row, new, num, den = t.exact_steps(cells, rc)
        total = [Fraction(0)] * cells.size
        for r, a, b in zip(row, num, den):
            total[r] += Fraction(int(a), int(b))
        assert set(total) == {Fraction(1)}


@pytest.mark.parametrize("model", [dict(stay=Fraction(0)), dict(rule=MoverRule.CHASE, weight=Fraction(0)),
                                   dict(rule=MoverRule.AVOID, weight=Fraction(0))])
def test_zero_models_are_uniform_bit_for_bit(model):
    s = lang.load_file(ROOT / "examples" / "tiny_3x3.sg")
    z = _with_model(s, **model)
    assert (z != s) == ("rule" in model)  # `stay 0` is the default model itself
    w, wz = build_world(s), build_world(z)
    for name in ("move_src", "move_dst", "move_prob", "moves", "degree"):
        assert np.array_equal(getattr(w.mover, name), getattr(wz.mover, name))
    assert (wz.history_moves != w.history_moves).nnz == 0
    a, b = _solve("explicit", s), _solve("explicit", z)
    for m in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, m), getattr(b, m)
        assert (x.value, x.states, x.choices, x.transitions) == (y.value, y.states, y.choices, y.transitions)


# -- hand-computed cases --------------------------------------------------------------------------


def test_a_chaser_in_a_1x3_corridor_always_catches_r():
    # R at (0, 0) facing E, goal (2, 0), chaser (chase 1/2) at (2, 0); the only free cells are
    # (0, 0), (1, 0), (2, 0). If R steps to (1, 0), the chaser's only neighbour is (1, 0):
    # both the chase half and the uniform half move onto R. If R turns instead, the chaser
    # moves to (1, 0) for sure; at its next turn it moves onto R with 1/2 + 1/2 * 1/2 = 3/4
    # and back to (2, 0) with 1/4, which is the start again (R facing another way, and it
    # needs a turn per chaser move to wait). So V = (1/4) V: the MDP value is exactly 0.
    s = lang.load_string("grid 3 x 1; robot at (0, 0) facing E; goal (2, 0); mover C at (2, 0) chase 1/2; view 1;")
    r = _solve("explicit", s)
    assert r.mdp.value == pytest.approx(float(Fraction(0)), abs=1e-9)


def test_an_avoider_in_a_1x4_corridor_by_hand():
    # R at (0, 0) facing E, goal (3, 0), mover at (2, 0) with avoid 1/2 (the other half
    # uniform). The naive strategy goes fwd, fwd, fwd:
    #  1. R to (1, 0). The mover (distance 1 from R) avoids to (3, 0) (distance 2) with 1/2;
    #     uniformly it goes to (1, 0) (collision) or (3, 0) with 1/4 each: P(3, 0) = 3/4.
    #  2. R to (2, 0). The mover at (3, 0) has only (2, 0), which is not farther: the avoid
    #     half stays, the uniform half moves onto R: survive 1/2.
    #  3. R to (3, 0): the goal (a goal that is also a collision counts as success).
    # Naive value = 3/4 * 1/2 = 3/8.
    s = lang.load_string("grid 4 x 1; robot at (0, 0) facing E; goal (3, 0); mover A at (2, 0) avoid 1/2; view 1;")
    r = _solve("explicit", s)
    assert r.naive.value == pytest.approx(float(Fraction(3, 8)), abs=1e-9)
    assert r.naive.value <= r.mdp.value + 1e-9


def test_a_mover_that_stays_on_r_s_goal_by_hand():
    # 1 x 2 corridor, R at (0, 0) facing E, goal (1, 0) = the mover's start, stay 1: the mover
    # never moves, R steps onto the goal at once (goal and collision: success). Value 1.
    s = lang.load_string("grid 2 x 1; robot at (0, 0) facing E; goal (1, 0); mover A at (1, 0) stay 1; view 1;")
    r = _solve("explicit", s)
    assert r.mdp.value == pytest.approx(1.0, abs=1e-9) and r.game.value == pytest.approx(1.0, abs=1e-9)


# -- engines agree ------------------------------------------------------------------------------


SMALL = {  # tiny worlds: the pure MTBDD engine is slow when values do not compress
    "chase": "grid 3 x 3; robot at (0, 0) facing E; goal (2, 2); mover A at (2, 0) stay 0.25 chase 1/2; view 1;",
    "toward": "grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing E; goal (2, 2); "
              "mover B at (0, 2) stay 1/3 toward (2, 2) 0.5; view 1;",
    "avoid": "grid 3 x 3; robot at (0, 0) facing S; goal (2, 2); mover A at (2, 1) avoid 3/4; view 1;",
}
LARGER = {
    "chase": "grid 4 x 4; obstacle (1, 1); robot at (0, 0) facing E; goal (3, 3); mover A at (3, 0) stay 0.25 chase 1/2; view 1;",
    "two": "grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); mover A at (3, 0) stay 1/3; "
           "mover B at (0, 2) toward (3, 2) 0.5; view 1;",
}


@pytest.mark.slow  # 15.6 s for one parameter on the loaded 2-core machine (pure MTBDD engine)
@pytest.mark.parametrize("name", list(SMALL))
@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP, Refinement.MULTI_STEP,
                                        Refinement.REGIONS, Refinement.COMPONENTS])
def test_engines_agree_on_models(name, refinement):
    s = lang.load_string(SMALL[name])
    if refinement is Refinement.REGIONS:
        s = dataclasses.replace(s, regions=(Region("top", frozenset((x, 0) for x in range(3))),
                                            Region("rest", frozenset((x, y) for x in range(3) for y in (1, 2)
                                                                     if s.is_free((x, y))))))
    e = _solve("explicit", s, refinement)
    _assert_same(_solve("hybrid", s, refinement), e)
    _assert_same(_solve("symbolic", s, refinement), e)
    assert e.game.value <= e.lifted.value + TOL and e.lifted.value <= e.mdp.value + TOL


@pytest.mark.slow
@pytest.mark.parametrize("name", list(LARGER))
@pytest.mark.parametrize("refinement", [Refinement.ONE_STEP, Refinement.MULTI_STEP, Refinement.COMPONENTS])
def test_engines_agree_on_larger_model_worlds(name, refinement):
    s = lang.load_string(LARGER[name])
    e = _solve("explicit", s, refinement)
    _assert_same(_solve("hybrid", s, refinement), e)
    if name == "chase":
        _assert_same(_solve("symbolic", s, refinement), e)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sc5_pursuer.sg", "sc4_exit_crowd.sg"])
def test_hybrid_equals_explicit_on_the_model_examples(name):
    s = lang.load_file(ROOT / "examples" / name)
    _assert_same(_solve("hybrid", s, s.refinement or Refinement.ONE_STEP), _solve("explicit", s, s.refinement or Refinement.ONE_STEP))


# -- Storm --------------------------------------------------------------------------------------


@pytest.mark.slow  # 5.0 s for one parameter on the loaded 2-core machine
@pytest.mark.parametrize("name", list(SMALL) + ["two"])
def test_exports_agree_with_storm(name):
    from test_storm_oracle import CHAIN_PROPERTY, MDP_PROPERTY, explicit, game_value, lifted_text, storm_value

    from symgame.export.prism import export

    s = lang.load_string(SMALL.get(name) or LARGER[name])
    text = export(s, "prism-mdp", SolveOptions())
    assert "/" in text.split("module mover1", 1)[1].split("endmodule", 1)[0]  # exact rationals
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        r = explicit(s, refinement)
        assert storm_value(text, MDP_PROPERTY, exact=True) == pytest.approx(r.mdp.value, abs=TOL)
        assert storm_value(lifted_text(s, r), CHAIN_PROPERTY, exact=True) == pytest.approx(r.lifted.value, abs=TOL)
        assert game_value(export(s, "prism-smg", SolveOptions(refinement=refinement))) == pytest.approx(r.game.value, abs=TOL)
        assert r.game.value <= r.lifted.value + TOL <= r.mdp.value + 2 * TOL


@st.composite
def model_worlds(draw):
    s = draw(worlds())
    free = [(x, y) for y in range(s.height) for x in range(s.width) if s.is_free((x, y))]
    movers = []
    for m in s.movers:
        stay = Fraction(draw(st.integers(0, 4)), 4)
        rule = draw(st.sampled_from([None, MoverRule.CHASE, MoverRule.AVOID, MoverRule.TOWARD]))
        weight = Fraction(draw(st.integers(0, 4 - stay.numerator)), 4) if rule else Fraction(0)
        target = draw(st.sampled_from(free)) if rule is MoverRule.TOWARD else None
        movers.append(Mover(m.name, m.start, stay=stay, rule=rule, weight=weight, target=target))
    return dataclasses.replace(s, movers=tuple(movers))


@pytest.mark.slow  # several hybrid and explicit solves per example
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model_worlds(), st.sampled_from([Refinement.ONE_STEP, Refinement.MULTI_STEP, Refinement.COMPONENTS]))
def test_engines_agree_on_random_models(scenario, refinement):
    e = _solve("explicit", scenario, refinement)
    _assert_same(_solve("hybrid", scenario, refinement), e)
    assert e.game.value <= e.lifted.value + TOL and e.lifted.value <= e.mdp.value + TOL
    assert e.naive.value <= e.mdp.value + TOL


# -- refinements with movers that may stay (docs/semantics.md section 10.1) ---------------------

LONE = ("grid 4 x 3; obstacle (1, 0), (1, 1), (3, 1); robot at (0, 0) facing S; goal (3, 2); "
        "mover VC at (2, 2) stay 1/2; view 1;")


def test_a_staying_movers_component_stays_possible_and_the_other_reading_loses_it():
    # From some R cell a hidden cell has only visible free neighbours (a lone hidden
    # component). A mover hidden there that may stay is still there after its turn: the
    # component must stay possible. The other reading (the uniform moves only, no stay)
    # drops it, so Player 2 would have nowhere to put a mover that is really there: the
    # game it builds has a mover-turn block with no concrete state at all, which is not a
    # game (the solver refuses it); the real mover is in that block's observation.
    from symgame.errors import InternalError
    from symgame.solving.qualitative import SolvingError
    from symgame.world.history import ComponentHistory
    from symgame.explicit.game import build_abstract_game
    from symgame.solving import solve_game
    from symgame.world.cells import cell_tables

    s = lang.load_string(LONE)
    w = build_world(s)
    other = dataclasses.replace(w, history_moves=sp.csr_array(w.mover.transition, dtype=bool))
    t = cell_tables(w)
    right, wrong = ComponentHistory(w, t), ComponentHistory(other, t)
    vis = w.visible.toarray()
    adj = w.mover.adjacency().toarray()
    found = 0
    for p in range(t.n_cells):
        labels = right.components.labels[p]
        for c in np.flatnonzero(~vis[p]):
            if vis[p, np.flatnonzero(adj[c])].all():  # every free neighbour of c is visible from p
                a = int(labels[c])
                assert int(right.after_mover(np.array([1 << a]), np.array([p]))[0]) >> a & 1
                assert not int(wrong.after_mover(np.array([1 << a]), np.array([p]))[0]) >> a & 1
                found += 1
    assert found
    r = _solve("explicit", s, Refinement.COMPONENTS)
    assert r.game.value <= r.lifted.value + TOL <= r.mdp.value + 2 * TOL
    with pytest.raises((SolvingError, InternalError), match="no allowed hidden cell|no choice"):
        a = build_abstract_game(other, cell_tables(other), Refinement.COMPONENTS)
        solve_game(a.game, tolerance=1e-10)


def test_a_stay_counts_in_the_multi_step_counter():
    # The counter counts the mover's turns, a stay like a move: after a turn that ends out
    # of view, (l, m) becomes (l, m + 1), and the stay cell l (distance 0) stays allowed.
    from symgame.world.history import MultiStepHistory
    from symgame.world.cells import cell_tables

    s = lang.load_string(LONE)
    w = build_world(s)
    h = MultiStepHistory(w, cell_tables(w))
    F = w.grid.n_free
    cells = np.arange(F)
    info = h.disappear(cells, np.zeros(F, dtype=np.int64))
    for m in range(1, h.cap):
        last, moves = h.decode(info)
        assert (moves[last >= 0] == m).all()
        assert h.admits(info, np.zeros(F, dtype=np.int64), np.where(last >= 0, last, 0))[last >= 0].all()
        info = h.after_mover(info, np.zeros(F, dtype=np.int64))
    r = _solve("explicit", s, Refinement.MULTI_STEP)
    assert r.game.value <= r.lifted.value + TOL <= r.mdp.value + 2 * TOL


# A forced path r0 -> r1 -> r2 -> r3 -> door -> g (one action "go", so every engine's
# strategy is the same and lifted = MDP = the exact safety); the mover walks m0 - m1 - door;
# R sees m0 from r0 and m1 from door, nothing else (every node sees itself). A second, out of
# reach corridor p0 .. p4 only makes the mover graph's diameter 4, so the multi-step
# counter reaches 3 before it is capped.
STAY_PATH = """graph {{
  node r0 at (0, 0); node r1 at (1, 0); node r2 at (2, 0); node r3 at (3, 0); node door at (4, 0);
  node g at (5, 0); node m0 at (2, 2); node m1 at (3, 2);
  node p0 at (0, 4); node p1 at (1, 4); node p2 at (2, 4); node p3 at (3, 4); node p4 at (4, 4);
  edge m0 - m1 - door;
  edge p0 - p1 - p2 - p3 - p4;
  action go: r0 -> r1, r1 -> r2, r2 -> r3, r3 -> door, door -> g;
  sees r0: m0;
  sees door: m1;
}}
robot at r0;
goal g;
mover VC at m0{stay};
"""


def _exact_moves_history(world, tables):
    """Return the other reading of the multi-step rule: every turn is a move (a stay does
    not count), so after ``m`` turns the mover is exactly ``m`` moves from ``l``: only cells at
    a distance ``d <= m`` with ``d = m`` modulo 2 (a grid or path is bipartite)."""
    from symgame.world.history import MultiStepHistory

    class ExactMoves(MultiStepHistory):
        def admits(self, info, rcell, cells):
            last, moves = self.decode(info)
            d = self.dist[np.maximum(last, 0), np.asarray(cells, dtype=np.int64)]
            return (last < 0) | ((d <= moves) & ((moves - d) % 2 == 0))

        def count(self, info, rcell):
            info = np.asarray(info, dtype=np.int64)
            rcell = np.broadcast_to(np.asarray(rcell, dtype=np.int64), info.shape)
            out = self.tables.n_invisible(rcell).astype(np.int64)
            hidden = self.world.visible.toarray() == 0
            cells = np.arange(self.n_cells)
            for i in np.flatnonzero(info > 0):  # a tiny test world: a loop is fine
                out[i] = int((self.admits(np.full(cells.size, info[i]), rcell[i], cells) & hidden[rcell[i]]).sum())
            return out

    return ExactMoves(world, tables)


@pytest.mark.parametrize("engine", ["explicit", "hybrid", "symbolic"])
def test_a_stay_counts_in_the_multi_step_game_value(engine):
    # docs/semantics.md 10.1: the multi-step counter counts the mover's turns, a stay like a
    # move, and a cell at any distance d <= m from the last seen cell l stays allowed.
    # By hand, stay s = 1/2. R goes r0 -> r1 (VC, seen at m0, is lost: known at m0); VC's
    # turn 1 ends hidden: (l, m) = (m0, 1); R -> r2, turn 2: m = 2; R -> r3, turn 3: m = 3,
    # and no cell of VC's corridor was visible on the way, so no choice of Player 2 showed
    # VC. At m = 3 the allowed set is {m0, m1, door} (distances 0, 1, 2); R's step onto
    # door finds VC there if Player 2 puts it there: a collision, game value 0.
    # Exact safety (lifted = MDP, R has one action): VC's cells after turns 1, 2, 3 are
    # m0 1/2, m1 1/2; m0 3/8, m1 1/2, door 1/8; m0 5/16, m1 1/2, door 3/16. R is caught on
    # door with 3/16, and by VC's move m1 -> door (1/4) with 1/2 * 1/4: 1 - 3/16 - 1/8 = 11/16.
    # The other reading (every turn a move, exactly m moves from l: d = m mod 2) allows only
    # m1 at m = 3: VC then shows at m1 and catches R with 1/4, value 3/4 > 11/16: unsound.
    # With stay 0 the same reading gives 1/2, exactly the safety (VC is on m1 after 3 moves).
    from symgame.explicit.game import build_abstract_game
    from symgame.solving import solve_game
    from symgame.world.cells import cell_tables

    s = lang.load_string(STAY_PATH.format(stay=" stay 1/2"))
    r = _solve(engine, s, Refinement.MULTI_STEP)
    assert r.game.value == pytest.approx(float(Fraction(0)), abs=TOL)
    assert r.lifted.value == pytest.approx(float(Fraction(11, 16)), abs=TOL)
    assert r.mdp.value == pytest.approx(float(Fraction(11, 16)), abs=TOL)
    if engine != "explicit":
        return
    for stay, other, safety in ((" stay 1/2", Fraction(3, 4), Fraction(11, 16)), ("", Fraction(1, 2), Fraction(1, 2))):
        scenario = lang.load_string(STAY_PATH.format(stay=stay))
        w = build_world(scenario)
        t = cell_tables(w)
        game = build_abstract_game(w, t, Refinement.MULTI_STEP, history=_exact_moves_history(w, t)).game
        assert solve_game(game, tolerance=1e-12).values[game.initial] == pytest.approx(float(other), abs=TOL)
        assert _solve("explicit", scenario, Refinement.MULTI_STEP).lifted.value == pytest.approx(float(safety), abs=TOL)


def test_the_simulator_samples_a_models_table():
    from symgame.simulate import _sample_moves

    s = lang.load_string("grid 3 x 1; robot at (0, 0) facing E; goal (2, 0); mover C at (1, 0) stay 1/4 chase 1/2; view 1;")
    w = build_world(s)
    n = 40_000
    got = _sample_moves(w.move_table(0), np.full(n, 1), np.full(n, 0), np.random.default_rng(1))
    # from (1, 0) with R on (0, 0): stay 1/4, chase 1/2 to (0, 0), uniform 1/8 to each side
    freq = np.bincount(got, minlength=3) / n
    assert freq == pytest.approx([5 / 8, 1 / 4, 1 / 8], abs=0.01)


def test_check_summary_shows_each_movers_model(tmp_path, capsys):
    path = tmp_path / "models.sg"
    path.write_text("grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); mover A at (3, 0) stay 0.1 chase 0.6;"
                    "mover B at (2, 2) toward (0, 2) 1/3; mover C at (1, 2); mover D at (3, 1) stay 1/4 avoid 1/4;")
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert ("A at (3, 0) stay 1/10 chase 3/5, B at (2, 2) toward (0, 2) 1/3, C at (1, 2), "
            "D at (3, 1) stay 1/4 avoid 1/4") in out
    assert main(["check", str(path), "--json"]) == 0
    movers = json.loads(capsys.readouterr().out)["movers"]
    assert [m["model"]["rule"] for m in movers] == ["chase", "toward", None, "avoid"]
    assert movers[0]["model"] == {"stay": "1/10", "rule": "chase", "weight": "3/5", "target": None,
                                  "text": "stay 1/10 chase 3/5"}
    assert movers[1]["model"]["target"] == [0, 2] and movers[2]["model"]["text"] == "uniform"


# A world where the other reading of section 10.1 (the history rules read the uniform moves
# only, no stay) gives a game value *above* the lifted value, found by a search over tiny
# worlds (4 free cells). Free cells: the goal G = (1, 0), R's start (1, 1), the mover's cell
# M = (0, 1) and a cut-off cell (1, 3). M's only free neighbour is R's cell. R faces S, sees
# only its own cell (view 0) and needs three actions (two turns, then fwd onto G); after
# each of the first two the mover stays (1/2) or steps onto R (collision, 1/2); the goal
# ends the game right after the fwd. So every value is 1/2 * 1/2 = 1/4: game, lifted, MDP.
# Under the other reading a mover that stays on M, hidden, has no possible component (M's
# neighbours are all visible, and the uniform moves never stay): the game loses the mover
# and promises R more than the world can give.
STAYER = ("grid 2 x 4; obstacle (0, 0), (0, 2), (1, 2), (0, 3); robot at (1, 1) facing S; goal (1, 0); "
          "mover V at (0, 1) stay 1/2; view 0; refine components;")


def test_the_other_stay_reading_would_promise_more_than_the_lifted_value():
    from symgame.explicit.game import build_abstract_game
    from symgame.solving import solve_game
    from symgame.world.cells import cell_tables

    s = lang.load_string(STAYER)
    r = _solve("explicit", s, Refinement.COMPONENTS)
    for model in (r.game, r.lifted, r.mdp):
        assert model.value == pytest.approx(0.25, abs=TOL)  # 1/4, derived above
    for name in ("symbolic", "hybrid"):
        assert _solve(name, s, Refinement.COMPONENTS).game.value == pytest.approx(0.25, abs=TOL), name
    w = build_world(s)
    other = dataclasses.replace(w, history_moves=sp.csr_array(w.mover.transition, dtype=bool))
    a = build_abstract_game(other, cell_tables(other), Refinement.COMPONENTS)
    wrong = float(solve_game(a.game, tolerance=1e-12).values[a.game.initial])
    assert wrong == pytest.approx(0.5, abs=TOL)  # a "guarantee" of 1/2 above the true 1/4: the test catches it
    assert wrong > r.lifted.value + 0.1 and wrong > r.mdp.value + 0.1
