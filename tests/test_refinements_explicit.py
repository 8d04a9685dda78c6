"""The history refinements of the explicit engine: multi-step, regions, components.

SEMANTICS.md section 7. The refined games are compared with the literal per-state
reference `oracle_game` (counts and values), checked against the soundness relations
``none <= one-step <= refined <= lifted(refined) <= MDP``, and against the section's claims
about the SC5 corridor (components flat in the length, static bands flat only while a band
has at most 8 rows, one-step falling). Component labels are checked against a plain flood
fill.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds_with_regions

from loose_history import LooseComponentHistory, LooseRegionHistory
from explicit_checks import assert_matches_oracle
from oracle_game import build_oracle
from symgame.explicit.controllers import controller_from_lifted, evaluate_controller
from symgame.regions import block_regions
from symgame.world.cells import cell_tables, invisible_components
from symgame.explicit.game import build_abstract_game, describe_blocks
from symgame.world.history import FAR, KNOWN, VISIBLE, REST_REGION, ComponentHistory, RegionHistory, make_history
from symgame.explicit.lifting import block_actions, build_lifted_chain
from symgame.explicit.mdp import build_world_mdp
from symgame.model import Heading, Mover, Refinement, Region, Robot, Scenario
from symgame.results import UnsupportedError
from symgame.solving import reach_probabilities, solve_game
from symgame.world import build_world, is_visible

TOL = 1e-6
REFINED = (Refinement.MULTI_STEP, Refinement.REGIONS, Refinement.COMPONENTS)


def grid(width, height, view, start=(0, 0), heading=Heading.S, goal=None, movers=None, obstacles=(),
         cameras=(), regions=(), cap=None) -> Scenario:
    """Return a scenario; by default the goal and the mover's start are the lower-right corner."""
    goal = goal or (width - 1, height - 1)
    return Scenario(width=width, height=height, obstacles=frozenset(obstacles),
                    robot=Robot(start, heading, frozenset({goal})), movers=movers or (Mover("VC", goal),),
                    view_range=view, cameras=frozenset(cameras), regions=tuple(regions), history_cap=cap)


def band(width: int, y0: int, y1: int, name: str) -> Region:
    """Return the region of rows ``y0..y1`` (inclusive) of a ``width``-wide grid."""
    return Region(name, frozenset((x, y) for x in range(width) for y in range(y0, y1 + 1)))


def corridor(length: int, bands: bool = True) -> Scenario:
    """Return SC5 (SEMANTICS.md s. 9): 4 x L, R at (0,0) facing S, goal and mover at (3, L-1), view 3."""
    b = length // 4
    edges = [0, b, 2 * b, 3 * b, length]
    regions = [band(4, edges[i], edges[i + 1] - 1, f"band{i + 1}") for i in range(4)] if bands else []
    return grid(4, length, 3, regions=regions)


def game_value(scenario: Scenario, refinement: Refinement, **kw):
    """Return ``(abstract game, game value, strategy actions)``."""
    w = build_world(scenario)
    t = cell_tables(w)
    a = build_abstract_game(w, t, refinement, **kw)
    sol = solve_game(a.game, tolerance=1e-11, method="gauss-seidel")
    return a, float(sol.values[a.game.initial]), block_actions(a, sol.player1_strategy)


def lifted_value(scenario: Scenario, abstract, actions) -> float:
    w = build_world(scenario)
    lifted = build_lifted_chain(w, cell_tables(w), abstract, actions)
    return float(reach_probabilities(lifted.chain, tolerance=1e-12, method="jacobi")[lifted.chain.initial])


def mdp_value(scenario: Scenario) -> float:
    m = build_world_mdp(build_world(scenario)).game
    return float(solve_game(m, tolerance=1e-11, method="gauss-seidel").values[m.initial])


# --- the literal reference --------------------------------------------------------------

ORACLE_CASES = [
    # corridor: R in the middle splits the invisible area (components); one region + implicit rest
    pytest.param(grid(2, 6, 1, regions=[band(2, 0, 2, "top")]), REFINED, id="corridor-2x6"),
    # bands of 4 rows, R sees 3: a band can be hidden only ahead of R before a step and only
    # behind it after (R's step drops it: no cell stays hidden from both ends)
    pytest.param(grid(2, 8, 1, regions=[band(2, 0, 3, "upper"), band(2, 4, 7, "lower")]),
                 (Refinement.REGIONS, Refinement.COMPONENTS), id="corridor-2x8-bands"),
    # three bands and a camera
    pytest.param(grid(3, 5, 1, regions=[band(3, 0, 1, "a"), band(3, 2, 3, "b"), band(3, 4, 4, "c")], cameras={(2, 2)}),
                 (Refinement.REGIONS, Refinement.COMPONENTS), id="corridor-3x5-camera"),
    pytest.param(grid(3, 5, 1, cameras={(2, 2)}, cap=3), (Refinement.MULTI_STEP,), id="corridor-3x5-camera-cap3"),
    # obstacles, a partial region (the rest is implicit), R facing E
    pytest.param(grid(4, 4, 1, heading=Heading.E, obstacles={(1, 1), (2, 1), (1, 2)}, movers=(Mover("VC", (3, 0)),),
                      regions=[Region("L", frozenset({(0, 1), (0, 2), (0, 3), (1, 3)}))], cap=4),
                 REFINED, id="4x4-obstacles"),
    pytest.param(grid(3, 3, 1, heading=Heading.E), (Refinement.MULTI_STEP,), id="sc1-3x3-view1"),
    # a mover walled into the corner (3, 0): it stays put; R sees it only from (2, 1), across a corner
    pytest.param(grid(4, 4, 1, start=(1, 1), heading=Heading.E, obstacles={(2, 0), (3, 1)}, movers=(Mover("VC", (3, 0)),),
                      regions=[Region("corner", frozenset({(3, 0)}))], cap=3),
                 REFINED, id="stuck-mover"),
    # two movers
    pytest.param(grid(2, 4, 1, movers=(Mover("A", (1, 3)), Mover("B", (0, 2))),
                      regions=[band(2, 0, 1, "a"), band(2, 2, 3, "b")], cap=2),
                 REFINED, id="two-movers-2x4"),
    # hidden cells whose every move ends in view: a hidden move drops their component (the
    # former rule kept it; value 0 with it)
    pytest.param(grid(4, 3, 1, heading=Heading.S, obstacles={(1, 0), (1, 1), (3, 1)}, movers=(Mover("VC", (2, 2)),)),
                 (Refinement.COMPONENTS,), id="lone-hidden-cell"),
]


@pytest.mark.parametrize("scenario, refinements", ORACLE_CASES)
def test_refined_games_equal_the_literal_reference(scenario, refinements):
    assert_matches_oracle(scenario, refinements)


LOOSE = {Refinement.REGIONS: LooseRegionHistory, Refinement.COMPONENTS: LooseComponentHistory}


def loose_game_value(scenario: Scenario, refinement: Refinement) -> float:
    """Return the game value under the former rule for a hidden mover's move (the test oracle)."""
    w = build_world(scenario)
    t = cell_tables(w)
    a = build_abstract_game(w, t, refinement, history=LOOSE[refinement](w, t))
    return float(solve_game(a.game, tolerance=1e-11, method="gauss-seidel").values[a.game.initial])


LOOSE_CASES = [c if c.id == "lone-hidden-cell" else pytest.param(*c.values, id=c.id, marks=pytest.mark.slow)
               for c in ORACLE_CASES if c.id in ("4x4-obstacles", "stuck-mover", "lone-hidden-cell")]


@pytest.mark.parametrize("scenario, refinements", LOOSE_CASES)
def test_the_loose_oracle_is_the_former_rule_in_both_implementations(scenario, refinements):
    # the per-state reference with loose=True and the loose History subclasses are two
    # independent writings of the former rule: the same game, so the oracle is what it claims
    w = build_world(scenario)
    t = cell_tables(w)
    for refinement in refinements:
        if refinement not in LOOSE:
            continue
        ref = build_oracle(scenario, refinement=refinement.value, loose=True)
        a = build_abstract_game(w, t, refinement, history=LOOSE[refinement](w, t))
        c = a.counts
        assert (c.player1_states, c.choices, c.transitions) == (ref.player1_states, ref.choices, ref.transitions)
        assert solve_game(a.game, tolerance=1e-12, method="gauss-seidel").values[0] == pytest.approx(ref.value, abs=1e-7)


def test_a_lone_hidden_cell_drops_out_of_the_components_after_a_hidden_move():
    s = ORACLE_CASES[-1].values[0]
    tight = game_value(s, Refinement.COMPONENTS)[1]
    # measured: 0.05 against 0 with the former rule
    assert tight > loose_game_value(s, Refinement.COMPONENTS) + 1e-2


# --- issue 17: the region rule after a hidden move, on the 4 x 4 world ----------------------

def repro_4x4() -> Scenario:
    """Return the 4 x 4 world of docs/semantics.md section 7 with 2 x 2 block regions."""
    return block_regions(grid(4, 4, 2, heading=Heading.E, obstacles={(0, 2), (2, 2)}), 2)


def test_the_worked_example_of_the_hidden_move_rule():
    # R at (2, 1) sees all but (1, 3), (2, 3), (3, 3). A mover in region b0_1 is on (1, 3);
    # its moves go to (0, 3) and (1, 2) (in view) or (2, 3) (hidden, region b1_1)
    s = repro_4x4()
    w = build_world(s)
    t = cell_tables(w)
    h = RegionHistory(w, t)
    bit = {name: 1 << b for b, name in enumerate(h.names)}
    p = np.array([w.grid.index((2, 1))])
    hidden = {tuple(int(v) for v in w.grid.free_cells[c]) for c in range(t.n_cells) if not t.visible(p, np.array([c]))[0]}
    assert hidden == {(1, 3), (2, 3), (3, 3)}
    info = np.array([bit["b0_1"]])
    assert h.after_mover(info, p).tolist() == [bit["b1_1"]]
    assert LooseRegionHistory(w, t).after_mover(info, p).tolist() == [bit["b0_1"] | bit["b1_1"]]


def test_the_tighter_rule_raises_the_4x4_value_and_its_controller_keeps_it():
    s = repro_4x4()
    a, v, actions = game_value(s, Refinement.REGIONS)
    assert v == pytest.approx(0.643634, abs=1e-6)  # issue 17, from an independent implementation
    assert loose_game_value(s, Refinement.REGIONS) == pytest.approx(0.635816, abs=1e-6)
    w = build_world(s)
    t = cell_tables(w)
    lifted = build_lifted_chain(w, t, a, actions)
    lv = float(reach_probabilities(lifted.chain, tolerance=1e-12, method="jacobi")[lifted.chain.initial])
    assert v <= lv + TOL <= mdp_value(s) + 2 * TOL
    # the controller written from the lifted chain remembers the tighter region sets
    ctrl = controller_from_lifted(w, t, lifted, actions, a)
    assert evaluate_controller(w, t, ctrl) == pytest.approx(lv, abs=1e-8)


def test_the_reference_cases_exercise_every_refinement():
    # each refined game is strictly finer than one-step on some reference world, so the
    # comparison above checks the new statuses and not only the one-step part
    s = grid(2, 6, 1, regions=[band(2, 0, 2, "top")])
    one = game_value(s, Refinement.ONE_STEP)[1]
    for refinement in REFINED:
        assert game_value(s, refinement)[1] > one + 1e-3, refinement


# --- soundness relations ----------------------------------------------------------------

def _check_chain(scenario: Scenario, refined: list[tuple[Refinement, dict]]) -> None:
    """Check none <= one-step <= refined <= lifted(refined) <= MDP for each refined game."""
    v_none = game_value(scenario, Refinement.NONE)[1]
    v_one = game_value(scenario, Refinement.ONE_STEP)[1]
    v_mdp = mdp_value(scenario)
    assert v_none <= v_one + TOL
    for refinement, kw in refined:
        a, v, actions = game_value(scenario, refinement, **kw)
        lv = lifted_value(scenario, a, actions)
        assert v_one <= v + TOL, (refinement, kw)
        assert v <= lv + TOL, (refinement, kw)
        assert lv <= v_mdp + TOL, (refinement, kw)


def test_soundness_relations_on_fixed_worlds():
    s = grid(5, 5, 1, heading=Heading.E, obstacles={(2, 1), (2, 2), (1, 3)}, cameras={(4, 0)},
             regions=[band(5, 0, 1, "top"), band(5, 2, 4, "bottom")])
    _check_chain(s, [(Refinement.MULTI_STEP, {}), (Refinement.MULTI_STEP, {"history_cap": 2}),
                     (Refinement.REGIONS, {}), (Refinement.COMPONENTS, {})])
    two = grid(4, 3, 1, heading=Heading.E, movers=(Mover("A", (3, 2)), Mover("B", (0, 2))),
               regions=[band(4, 0, 0, "row0")])
    _check_chain(two, [(Refinement.MULTI_STEP, {"history_cap": 3}), (Refinement.REGIONS, {}),
                       (Refinement.COMPONENTS, {})])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds_with_regions(), st.integers(1, 3))
def test_soundness_relations_on_random_worlds(scenario, cap):
    refined = [(Refinement.MULTI_STEP, {"history_cap": cap}), (Refinement.REGIONS, {}), (Refinement.COMPONENTS, {})]
    if len(scenario.movers) == 1:
        refined.append((Refinement.MULTI_STEP, {}))  # without cap: the diameter
    _check_chain(scenario, refined)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds_with_regions())
def test_the_tighter_hidden_move_rule_never_lowers_the_value(scenario):
    # both rules are sound; the package's is tighter, so its guarantee is never smaller
    for refinement in (Refinement.REGIONS, Refinement.COMPONENTS):
        assert loose_game_value(scenario, refinement) <= game_value(scenario, refinement)[1] + TOL, refinement


def _with_stays(world, stay: float):
    """Return ``world`` whose history moves include a stay on every cell (as a ``stay`` mover model gives)."""
    T = world.mover.transition.toarray() * (1 - stay) + stay * np.eye(world.grid.n_free)
    return dataclasses.replace(world, history_moves=sp.csr_array(T > 0))


@pytest.mark.parametrize("stay", [0.0, 0.25])
@pytest.mark.parametrize("kind", ["regions", "components"])
def test_the_hidden_move_rule_reads_the_movers_transition_table(kind, stay):
    # docs/semantics.md section 7: the new sets are those of the hidden cells one move from a
    # hidden cell of a possible set, for any transition table; with stays that includes
    # every possible set (it has a hidden cell, and the mover may stay there)
    s = grid(5, 4, 1, heading=Heading.E, obstacles={(2, 1), (2, 2)}, regions=[band(5, 0, 1, "top")])
    w = _with_stays(build_world(s), stay)
    t = cell_tables(w)
    h = RegionHistory(w, t) if kind == "regions" else ComponentHistory(w, t)
    T = w.history_moves.toarray() > 0
    F = t.n_cells
    vis = w.visible.toarray()
    for p in range(F):
        hid = np.flatnonzero(~vis[p])
        label = h.region_of if kind == "regions" else h.components.labels[p]
        present = sorted({int(label[c]) for c in hid})
        for a in present:
            expect = {int(label[c2]) for c in hid if label[c] == a for c2 in np.flatnonzero(T[c]) if not vis[p, c2]}
            got = int(h.after_mover(np.array([1 << a]), np.array([p]))[0])
            assert got == sum(1 << b for b in expect), (p, a)
            if stay > 0:
                assert (got >> a) & 1, (p, a)


def test_a_larger_cap_never_lowers_the_value_and_cap_one_is_one_step():
    s = grid(5, 4, 1, heading=Heading.E, obstacles={(2, 1), (2, 2)})
    a1, v1, _ = game_value(s, Refinement.MULTI_STEP, history_cap=1)
    one, v_one, _ = game_value(s, Refinement.ONE_STEP)
    # with cap 1 a lost mover is plain far at once: exactly the one-step game
    assert (a1.counts.player1_states, a1.counts.choices) == (one.counts.player1_states, one.counts.choices)
    assert v1 == pytest.approx(v_one, abs=1e-9)
    values = [game_value(s, Refinement.MULTI_STEP, history_cap=c)[1] for c in (1, 2, 4, None)]
    assert all(a <= b + TOL for a, b in zip(values, values[1:]))
    assert values[-1] > values[0] + 1e-3


def test_one_region_covering_everything_is_one_step():
    s = grid(4, 4, 1, heading=Heading.E, obstacles={(1, 2), (2, 1)})
    all_free = Region("all", frozenset((x, y) for x in range(4) for y in range(4) if s.is_free((x, y))))
    a, v, _ = game_value(s, Refinement.REGIONS, regions=(all_free,))
    one, v_one, _ = game_value(s, Refinement.ONE_STEP)
    assert a.counts.player1_states == one.counts.player1_states
    assert v == pytest.approx(v_one, abs=1e-9)


# --- SC5: the corridor ----------------------------------------------------------------

def test_sc5_components_are_flat_and_one_step_falls():
    comp = {L: game_value(corridor(L, bands=False), Refinement.COMPONENTS)[1] for L in (16, 24, 32)}
    one = {L: game_value(corridor(L, bands=False), Refinement.ONE_STEP)[1] for L in (16, 24, 32)}
    # measured: 0.974268, 0.974146, 0.974135 -- L = 16 still feels the corridor's ends
    assert comp[24] == pytest.approx(comp[32], abs=1e-4)
    assert comp[16] == pytest.approx(comp[32], abs=2e-4)
    assert one[16] > one[24] + 5e-3 > one[32] + 1e-2
    assert all(comp[L] > one[L] for L in comp)


def test_sc5_bands_are_flat_only_while_a_band_has_at_most_8_rows():
    # L = 16, 24, 32: bands of 4, 6, 8 rows; L = 40: 10 rows, longer than the 7 rows R sees
    bands = {L: game_value(corridor(L), Refinement.REGIONS)[1] for L in (16, 24, 32, 40)}
    assert max(bands[16], bands[24], bands[32]) - min(bands[16], bands[24], bands[32]) < 5e-4
    assert bands[40] < bands[32] - 1e-2


@pytest.mark.slow
@pytest.mark.parametrize("length", [40, 60, 80, 100])
def test_sc5_components_stay_flat_for_long_corridors(length):
    ref = game_value(corridor(32, bands=False), Refinement.COMPONENTS)[1]
    assert game_value(corridor(length, bands=False), Refinement.COMPONENTS)[1] == pytest.approx(ref, abs=1e-4)


def _blocks(scenario: Scenario, refinement: Refinement, **kw) -> int:
    w = build_world(scenario)
    return build_abstract_game(w, cell_tables(w), refinement, **kw).n_blocks


def test_multi_step_grows_cubically_in_the_corridor_and_the_cap_tames_it():
    blocks = {L: _blocks(corridor(L, bands=False), Refinement.MULTI_STEP) for L in (8, 12)}
    capped = {L: _blocks(corridor(L, bands=False), Refinement.MULTI_STEP, history_cap=4) for L in (8, 12)}
    # (12/8)^2 = 2.25 (quadratic), (12/8)^3 = 3.375 (cubic); measured 4.3 and 1.95
    assert blocks[12] / blocks[8] > 3.0
    assert capped[12] / capped[8] < 2.25


# --- the tables and the block description ------------------------------------------------

def _flood_components(s: Scenario, p) -> list[frozenset]:
    free = [(x, y) for y in range(s.height) for x in range(s.width) if s.is_free((x, y))]
    left = {c for c in free if not is_visible(s, p, c)}
    out = []
    while left:
        seed = left.pop()
        comp, todo = {seed}, [seed]
        for x, y in todo:
            for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if n in left:
                    left.discard(n)
                    comp.add(n)
                    todo.append(n)
        out.append(frozenset(comp))
    return out


@pytest.mark.parametrize("scenario", [
    grid(6, 5, 1, obstacles={(2, 0), (2, 1), (2, 2), (4, 3), (4, 4), (0, 3)}, cameras={(5, 0)}),
    grid(7, 3, 2, obstacles={(3, 1)}),
])
def test_component_tables_match_a_flood_fill(scenario):
    w = build_world(scenario)
    t = cell_tables(w)
    comp = invisible_components(w, t)
    xy = [tuple(int(v) for v in c) for c in w.grid.free_cells]
    assert comp.max_components >= 2  # the worlds split their invisible areas
    for p, pxy in enumerate(xy):
        mine = [frozenset(xy[c] for c in np.flatnonzero(comp.labels[p] == k)) for k in range(comp.n_components[p])]
        ref = _flood_components(scenario, pxy)
        assert set(mine) == set(ref) and len(mine) == len(ref)
        assert [len(k) for k in mine] == list(comp.sizes[p, :len(mine)])
        # numbered by first cell
        assert [min(w.grid.index(c) for c in k) for k in mine] == sorted(min(w.grid.index(c) for c in k) for k in mine)
        for d in range(4):
            q = w.grid.neighbours[p, d]
            if q < 0:
                continue
            for a, ka in enumerate(mine):
                # the components of q holding a cell of ka that q does not see either
                expect = {int(comp.labels[q, w.grid.index(c)]) for c in ka if not is_visible(scenario, xy[q], c)}
                bits = {b for b in range(comp.max_components) if (int(comp.transfer[p * 4 + d, a]) >> b) & 1}
                assert bits == expect


def test_describe_blocks_rebuilds_every_block():
    s = grid(3, 5, 1, cameras={(2, 2)}, regions=[band(3, 0, 1, "a"), band(3, 2, 4, "b")])
    w = build_world(s)
    F = w.grid.n_free
    for refinement in (Refinement.ONE_STEP,) + REFINED:
        a, _, actions = game_value(s, refinement)
        d = describe_blocks(a, actions)
        kind, cell, info = d["kind"], d["mover_cell"], d["info"]
        status = np.where(kind == VISIBLE, cell, np.where(kind == KNOWN, F + cell, 2 * F + info))
        assert np.array_equal(a.space.encode(d["position"], d["turn"], status), a.block_keys)
        assert np.array_equal(d["robot_cell"], w.robot.cell[d["position"]])
        assert np.all((kind == FAR) == (cell < 0)) and np.all((kind == FAR) == (info >= 0))
        assert d["action"].shape == (a.n_blocks,)
        if refinement is Refinement.MULTI_STEP:
            cap = a.history.cap
            l, m = d["last_cell"], d["moves"]
            ms = (kind == FAR) & (l >= 0)
            assert np.all((m[ms] >= 1) & (m[ms] < cap))
            assert np.array_equal(info[ms], 1 + l[ms] * (cap - 1) + m[ms] - 1)
            assert np.all(m[(kind == FAR) & (l < 0)] == cap)
        if refinement is Refinement.REGIONS:
            masks = d["regions"][kind == FAR]
            assert a.history.names == ("a", "b")
            assert np.all((masks >= 1) & (masks < 4))
        if refinement is Refinement.COMPONENTS:
            masks = d["components"][kind == FAR]
            assert np.all(masks >= 1)


def test_initial_far_statuses_are_the_least_informative():
    s = grid(2, 6, 1, regions=[band(2, 0, 0, "top"), band(2, 1, 5, "bottom")])
    w = build_world(s)
    t = cell_tables(w)
    p0 = int(w.robot.cell[w.robot.initial])
    assert make_history(w, t, Refinement.MULTI_STEP).initial_info(p0) == 0  # plain far
    regions = make_history(w, t, Refinement.REGIONS)
    assert regions.initial_info(p0) == 0b10  # R sees all of row 0
    assert make_history(w, t, Refinement.REGIONS, regions=(band(2, 0, 5, "all"),)).initial_info(p0) == 0b1
    comps = make_history(w, t, Refinement.COMPONENTS)
    assert comps.initial_info(p0) == (1 << int(comps.components.n_components[p0])) - 1


def test_uncovered_cells_form_the_implicit_rest_region():
    s = grid(3, 3, 1, regions=[Region("corner", frozenset({(0, 0)}))])
    w = build_world(s)
    h = make_history(w, cell_tables(w), Refinement.REGIONS)
    assert h.names == ("corner", REST_REGION)
    assert h.region_cells(0) == [(0, 0)] and len(h.region_cells(1)) == 8


def test_bad_refinement_options_are_reported():
    s = grid(3, 3, 1)
    w = build_world(s)
    t = cell_tables(w)
    with pytest.raises(UnsupportedError, match="history cap 0"):
        build_abstract_game(w, t, Refinement.MULTI_STEP, history_cap=0)
    overlapping = (Region("a", frozenset({(0, 0), (1, 0)})), Region("b", frozenset({(1, 0)})))
    with pytest.raises(UnsupportedError, match="overlap"):
        build_abstract_game(w, t, Refinement.REGIONS, regions=overlapping)
    many = tuple(Region(f"r{i}", frozenset({(i % 9, i // 9)})) for i in range(63))
    big = grid(9, 8, 1)
    wb = build_world(big)
    with pytest.raises(UnsupportedError, match="at most 62"):
        build_abstract_game(wb, cell_tables(wb), Refinement.REGIONS, regions=many)
