"""The contract every engine keeps, as one test class run once per engine (tests/test_engine_contract.py).

A subclass of `EngineContract` names an engine (``ENGINE``) and what it certifies; every
test of the class then runs on that engine, the way one suite runs per backend. The oracle
is the explicit engine (docs/semantics.md sections 5-8), and above it two references that
share no code with any engine: the literal abstract game of tests/oracle_game.py (counts
and value) and the numbers of docs/semantics.md section 5 (SC1 3 x 3). The contract:

* counts: game (states, Player-1 and Player-2 states, choices, transitions), MDP and
  naive chain equal those of the explicit builders exactly (no engine result involved);
  the game's also the literal reference's;
* values: game, MDP and naive equal the oracle's within `TOL`; the game's the literal
  reference's; the lifted value equals the oracle's whenever both engines chose the same
  strategy (each engine lifts its own, and ties may be broken differently);
* intervals: ``lower <= value <= upper``, at most the precision wide at the initial state,
  ``value`` the guaranteed side; an engine that does not certify a model says so;
* the bound chain ``game <= lifted <= MDP`` and ``naive <= MDP`` on the intervals, with
  one recorded check per pair;
* options: models switched off are ``None``; unsupported or impossible options raise
  the documented errors;
* a strategy is returned, also without the lifted chain; an engine whose strategies are
  observation tables (`TableContract`) has the oracle's observations in them and refuses a
  table for a strategy with memory.

Solves are cached per (engine, world, options), so the tests of a class share them.
"""

from __future__ import annotations

import functools

import pytest

from oracle_game import build_oracle
from symgame.engines import get_engine
from symgame.errors import ModelTooLarge, UnsupportedError
from symgame.model import Heading, Mover, Refinement, Robot, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions, SolveResult, bounds_of
from symgame.world.graphs import MOVEMENTS

TOL = 1e-6
PRECISION = 1e-7
"""The contract's ``--precision``: tight enough that values compare to `TOL`."""
MODELS = ("game", "lifted", "mdp", "naive")


def _sc1(width: int, height: int, view: int, movers=None, cameras=(), obstacles=(), heading=Heading.E) -> Scenario:
    goal = (width - 1, height - 1)
    return Scenario(width=width, height=height, obstacles=frozenset(obstacles),
                    robot=Robot((0, 0), heading, frozenset({goal})), movers=movers or (Mover("VC", goal),),
                    view_range=view, cameras=frozenset(cameras))


WORLDS = {
    # SC1 3 x 3: fully observable with r = 3 (docs/semantics.md section 5: 290 states, 506 choices, 0.832264)
    "sc1-3x3": _sc1(3, 3, 3),
    "sc1-4x4": _sc1(4, 4, 3),
    # r = 1: partially observable, the bounds separate
    "sc1-3x3-r1": _sc1(3, 3, 1),
    "sc1-3x3-r0": _sc1(3, 3, 0),
    "camera-4x3": _sc1(4, 3, 1, cameras={(2, 1)}),
    "obstacles-4x3": _sc1(4, 3, 2, obstacles={(1, 1), (2, 1)}, heading=Heading.S, movers=(Mover("VC", (3, 0)),)),
    "two-movers-3x2": _sc1(3, 2, 1, movers=(Mover("A", (2, 1)), Mover("B", (0, 1)))),
}
EVERY_WORLD = tuple(w for w in WORLDS if w != "sc1-4x4")
"""The worlds of the slow classes (sc1-4x4 serves only the known values)."""
KNOWN = {"sc1-3x3": (290, 506, 0.832264), "sc1-4x4": (967, 1762, 0.955596)}
"""docs/semantics.md section 5: world MDP states, choices and Pmax of SC1 3 x 3 and 4 x 4."""
MEMORYLESS = (Refinement.NONE, Refinement.ONE_STEP)


@functools.lru_cache(maxsize=None)
def solved(engine: str, world: str, refinement: Refinement = Refinement.ONE_STEP, **options) -> SolveResult:
    """Return ``engine``'s result on ``WORLDS[world]`` (cached: the contract's tests share the solves)."""
    opts = SolveOptions(refinement=refinement, **{"precision": PRECISION, **options})
    return get_engine(engine).solve(WORLDS[world], opts, silent())


@functools.lru_cache(maxsize=None)
def built_counts(world: str, refinement: Refinement) -> dict[str, tuple]:
    """Return the sizes of every model as the explicit builders make them (no engine involved).

    ``{"game": (states, choices, transitions, Player-1 states, Player-2 states),
    "mdp": (states, choices, transitions), "naive": (states, None, transitions)}``.
    """
    from symgame.explicit.game import build_abstract_game
    from symgame.explicit.mdp import build_fixed_policy_chain, build_world_mdp
    from symgame.world import build_world
    from symgame.world.cells import cell_tables
    from symgame.world.routes import naive_actions

    w = build_world(WORLDS[world])
    c = build_abstract_game(w, cell_tables(w), refinement).counts
    mdp = build_world_mdp(w).game
    naive = build_fixed_policy_chain(w, naive_actions(w)).game
    return {"game": (c.states, c.choices, c.transitions, c.player1_states, c.player2_states),
            "mdp": (mdp.n_states, mdp.n_choices, mdp.n_transitions),
            "naive": (naive.n_states, None, naive.n_transitions)}


@functools.lru_cache(maxsize=None)
def literal(world: str, refinement: Refinement):
    """Return the literal reference game (tests/oracle_game.py) of ``WORLDS[world]``."""
    return build_oracle(WORLDS[world], refinement=refinement.value)


def observation_table(result: SolveResult) -> dict | None:
    """Return the result's strategy as an observation table (the `symgame.strategy.Strategy`
    protocol every engine's strategy implements), or None when the result has no strategy."""
    strategy = result.strategy
    if strategy is None:
        return None
    return strategy.observation_table().table


class EngineContract:
    """The tests every engine passes; a subclass sets ``ENGINE`` and what the engine certifies."""

    ENGINE: str = ""
    UNCERTIFIED: frozenset[str] = frozenset()
    """Models whose value is a bound without a certified interval (``upper`` None)."""
    WORLD_NAMES: tuple[str, ...] = ("sc1-3x3-r1", "camera-4x3", "two-movers-3x2")
    """The worlds compared with the oracles in the default run (`EVERY_WORLD` with ``-m slow``)."""
    REFINEMENTS: tuple[Refinement, ...] = MEMORYLESS
    """The refinements compared on every world."""
    KNOWN_WORLDS: tuple[str, ...] = tuple(KNOWN)
    """The worlds of `KNOWN` checked against docs/semantics.md section 5."""

    def result(self, world: str, refinement: Refinement = Refinement.ONE_STEP, **options) -> SolveResult:
        return solved(self.ENGINE, world, refinement, **options)

    def oracle(self, world: str, refinement: Refinement = Refinement.ONE_STEP, **options) -> SolveResult:
        return solved("explicit", world, refinement, **options)

    def cases(self):
        return [(w, r) for w in self.WORLD_NAMES for r in self.REFINEMENTS]

    # --- counts -------------------------------------------------------------------------

    def test_counts_equal_the_oracle(self) -> None:
        for world, refinement in self.cases():
            r, want = self.result(world, refinement), built_counts(world, refinement)
            d = r.game.details
            assert (r.game.states, r.game.choices, r.game.transitions, d["player1_states"],
                    d["player2_states"]) == want["game"], (world, refinement)
            for name in ("mdp", "naive"):
                m = getattr(r, name)
                assert (m.states, m.choices, m.transitions) == want[name], (world, name)
            # the lifted chain is the engine's own strategy's: compared in the value test

    def test_game_counts_and_value_equal_the_literal_reference(self) -> None:
        for world, refinement in self.cases():
            r, ref = self.result(world, refinement), literal(world, refinement)
            d = r.game.details
            assert (d["player1_states"], d["player2_states"], r.game.choices, r.game.transitions) == (
                ref.player1_states, ref.player2_states, ref.choices, ref.transitions), (world, refinement)
            assert r.game.states == ref.player1_states + ref.player2_states
            assert r.game.value == pytest.approx(ref.value, abs=TOL), (world, refinement)

    def test_known_values_of_semantics_md(self) -> None:
        for world in self.KNOWN_WORLDS:
            states, choices, value = KNOWN[world]
            for refinement in self.REFINEMENTS:
                r = self.result(world, refinement)
                assert (r.mdp.states, r.mdp.choices) == (states, choices)
                # fully observable: the blocks are the MDP's states, and the three values coincide
                assert r.game.details["player1_states"] == states
                for name in ("game", "lifted", "mdp"):
                    assert getattr(r, name).value == pytest.approx(value, abs=TOL), (refinement, name)

    # --- values and intervals ------------------------------------------------------------

    def test_values_equal_the_oracle(self) -> None:
        for world, refinement in self.cases():
            mine, theirs = self.result(world, refinement), self.oracle(world, refinement)
            for name in ("game", "mdp", "naive"):
                assert getattr(mine, name).value == pytest.approx(getattr(theirs, name).value, abs=TOL), (world, name)
            mine_table, theirs_table = observation_table(mine), observation_table(theirs)
            if mine_table is not None and mine_table == theirs_table:  # the same strategy: the same lifted chain
                assert (mine.lifted.states, mine.lifted.transitions) == (theirs.lifted.states, theirs.lifted.transitions)
                assert mine.lifted.value == pytest.approx(theirs.lifted.value, abs=TOL), world

    def test_partial_observability_separates_the_bounds(self) -> None:
        r = self.result("sc1-3x3-r1")
        assert r.game.value < r.lifted.value - 1e-3 and r.lifted.value < r.mdp.value - 1e-3

    def test_intervals_are_certified(self) -> None:
        for world, refinement in self.cases():
            r, oracle = self.result(world, refinement), self.oracle(world, refinement)
            for name in MODELS:
                m = getattr(r, name)
                if name in self.UNCERTIFIED:
                    assert m.upper is None, (world, name)
                    continue
                assert m.lower <= m.value <= m.upper and m.upper - m.lower <= PRECISION, (world, name)
                assert m.value == (m.upper if name == "mdp" else m.lower), (world, name)
                if name != "lifted":  # the true value lies in both intervals
                    o = getattr(oracle, name)
                    assert m.lower <= o.upper + 1e-12 and o.lower <= m.upper + 1e-12, (world, name)
            if self.UNCERTIFIED:
                assert any("not certified" in c for c in r.checks)

    def test_bound_chain_holds_and_is_recorded(self) -> None:
        for world, refinement in self.cases():
            r = self.result(world, refinement)
            lo = {n: bounds_of(getattr(r, n))[0] for n in MODELS}
            hi = {n: bounds_of(getattr(r, n))[1] for n in MODELS}
            # uncertified values: the slack of `check_bounds` for them (docs/certified.md)
            slack = max(1e-6, 100 * PRECISION) if self.UNCERTIFIED else 1e-12
            assert lo["game"] <= hi["lifted"] + slack and lo["lifted"] <= hi["mdp"] + slack
            assert lo["naive"] <= hi["mdp"] + slack
            recorded = [c for c in r.checks if " <= " in c]
            for pair in (("game", "lifted"), ("lifted", "mdp"), ("naive", "mdp")):
                assert sum(c.startswith(pair[0]) and f" <= {pair[1]}" in c for c in recorded) == 1, (pair, r.checks)

    # --- options and errors --------------------------------------------------------------

    def test_models_switched_off_are_none(self) -> None:
        r = self.result("sc1-3x3-r1", lift=False, mdp=False, naive=False)
        assert r.game is not None and r.lifted is None and r.mdp is None and r.naive is None
        assert r.strategy is not None  # the strategy does not need the lifted chain
        full = self.result("sc1-3x3-r1")
        assert r.game.value == pytest.approx(full.game.value, abs=TOL)

    def test_a_state_limit_below_the_game_is_refused(self) -> None:
        with pytest.raises(ModelTooLarge, match="more than"):
            self.result("sc1-3x3-r1", max_states=10)
        # a limit the game fits in changes nothing
        fits = self.result("sc1-3x3-r1", max_states=10_000, lift=False, mdp=False, naive=False)
        assert fits.game.value == self.result("sc1-3x3-r1", lift=False, mdp=False, naive=False).game.value

    def test_unsupported_options_are_refused(self) -> None:
        with pytest.raises(UnsupportedError, match="history cap 0"):
            self.result("sc1-3x3-r1", Refinement.MULTI_STEP, history_cap=0)
        with pytest.raises(ValueError, match="must be > 0"):
            self.result("sc1-3x3-r1", precision=0.0)

    # --- the strategy -------------------------------------------------------------------

    def test_a_strategy_is_returned(self) -> None:
        for world, refinement in self.cases():
            assert self.result(world, refinement).strategy is not None


class TableContract(EngineContract):
    """The contract of an engine whose memoryless strategies come as observation tables."""

    def test_the_observation_table_has_the_oracles_observations(self) -> None:
        for world, refinement in self.cases():
            table = observation_table(self.result(world, refinement))
            theirs = observation_table(self.oracle(world, refinement))
            assert table and table.keys() == theirs.keys(), world  # the same reachable decisions
            assert set(table.values()) <= set(MOVEMENTS)

    def test_a_history_strategy_is_no_observation_table(self) -> None:
        r = self.result("sc1-3x3-r1", Refinement.COMPONENTS, mdp=False, naive=False)
        assert r.strategy is not None
        with pytest.raises(UnsupportedError, match="history|memoryless"):
            observation_table(r)
