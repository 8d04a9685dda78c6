"""The history refinements in the symbolic and hybrid engines (issue "refinements", part 1 and 4).

SEMANTICS.md section 7. Three levels:

* the history relations of `symgame.symbolic.history` against the explicit engine's
  vectorised rules (`symgame.world.history`), pair by pair over every history code;
* symbolic game sizes against the explicit engine and the literal per-state reference
  (`oracle_game`), exactly;
* values: hybrid == explicit == symbolic (game and lifted to 1e-6) on the reference worlds,
  on every example and on random worlds, and the soundness chain
  ``one-step <= refined <= lifted(refined) <= MDP`` in the hybrid engine.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_engines_agree import TINY, _assert_same
from strategies import worlds_with_regions
from test_refinements_explicit import ORACLE_CASES, REFINED, band, grid, repro_4x4

import lang
from oracle_game import build_oracle
from symgame.engines import get_engine
from symgame.world.cells import cell_tables
from symgame.explicit.game import build_abstract_game
from symgame.world.history import MultiStepHistory
from symgame.model import Heading, Mover, Refinement, Region, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.symbolic.construct import build_game, model_counts, symbolic_world
from symgame.world import build_world

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-6


def _solve(engine: str, scenario: Scenario, refinement: Refinement, cap: int | None = None, mdp: bool = False):
    opts = SolveOptions(refinement=refinement, history_cap=cap, mdp=mdp, naive=False, tolerance=1e-9)
    return get_engine(engine).solve(scenario, opts, silent())


# --- the history relations against the explicit rules ------------------------------------

def _info_of(sw, m, j: int = 0, nxt: bool = False) -> np.ndarray:
    """Return the explicit history code of each minterm's history of mover ``j`` (next one if ``nxt``)."""
    hist = sw.history.history
    p = "'" if nxt else ""
    if isinstance(hist, MultiStepHistory):
        hm = m.decode(f"hm{j}{p}")
        last = sw.world.grid.index_of[m.decode(f"ly{j}{p}"), m.decode(f"lx{j}{p}")]
        return np.where(hm == 0, 0, hist.encode(np.maximum(last, 0), np.maximum(hm, 1)))
    return sum(m.decode(f"h{j}_{b}{p}") << b for b in range(hist.n_bits))


def _cells(sw, m, xv: str, yv: str) -> np.ndarray:
    return sw.world.grid.index_of[m.decode(yv), m.decode(xv)]


def _valid_codes(sw) -> np.ndarray:
    """Return every history code of mover 0 that the encoding can hold (``n_info`` of them)."""
    return np.arange(sw.history.history.n_info, dtype=np.int64)


def _code_bdd(sw, codes: np.ndarray, nxt: bool = False):
    """Return the BDD of the history variables holding one of ``codes`` (canonical encodings)."""
    hist = sw.history.history
    p = "'" if nxt else ""
    xy = sw.world.grid.free_cells
    if isinstance(hist, MultiStepHistory):
        last, moves = hist.decode(codes)
        plain = last < 0
        return sw.enc.relation({f"hm0{p}": np.where(plain, 0, moves),
                                f"lx0{p}": np.where(plain, 0, xy[np.maximum(last, 0), 0]),
                                f"ly0{p}": np.where(plain, 0, xy[np.maximum(last, 0), 1])})
    return sw.enc.relation({f"h0_{b}{p}": (codes >> b) & 1 for b in range(hist.n_bits)})


RELATION_WORLDS = [
    pytest.param(grid(2, 6, 1, regions=[band(2, 0, 2, "top")]), id="corridor-2x6"),
    pytest.param(grid(4, 4, 1, heading=Heading.E, obstacles={(1, 1), (2, 1), (1, 2)}, movers=(Mover("VC", (3, 0)),),
                      regions=[Region("L", frozenset({(0, 1), (0, 2), (0, 3), (1, 3)}))], cap=4), id="4x4-obstacles"),
    pytest.param(grid(3, 5, 1, regions=[band(3, 0, 1, "a"), band(3, 2, 3, "b")], cameras={(2, 2)}),
                 id="3x5-camera"),
]


@pytest.mark.parametrize("scenario", RELATION_WORLDS)
@pytest.mark.parametrize("refinement", REFINED)
def test_history_relations_equal_the_explicit_rules(scenario, refinement):
    world = build_world(scenario)
    sw = symbolic_world(world, refinement=refinement)
    hist, h, enc, rel = sw.history.history, sw.history, sw.enc, sw.rel
    F = world.grid.n_free
    codes = _valid_codes(sw)
    valid = _code_bdd(sw, codes)
    hv = h.vars(0)
    R, C, T = ("rx", "ry"), ("cx0", "cy0"), ("mx0'", "my0'")
    inv = ~np.asarray(world.visible.toarray(), dtype=bool)

    # allowed(H, p, c) on hidden cells == admits(info, p, c)
    m = enc.enumerate(h.allowed(0, R, C) & valid & rel.hidden(R, C), [hv, R, C])
    got = set(zip(_info_of(sw, m).tolist(), _cells(sw, m, "rx", "ry").tolist(), _cells(sw, m, "cx0", "cy0").tolist()))
    info, p, c = (a.ravel() for a in np.meshgrid(codes, np.arange(F), np.arange(F), indexing="ij"))
    sel = inv[p, c]
    info, p, c = info[sel], p[sel], c[sel]
    ok = hist.admits(info, p, c)
    assert got == set(zip(info[ok].tolist(), p[ok].tolist(), c[ok].tolist()))

    # after_mover(H, p, H') is the function after_mover(info, p)
    m = enc.enumerate(h.after_mover(0, R) & valid & rel.free(R), [hv, R, h.vars(0, nxt=True)])
    got = set(zip(_info_of(sw, m).tolist(), _cells(sw, m, "rx", "ry").tolist(), _info_of(sw, m, nxt=True).tolist()))
    info, p = (a.ravel() for a in np.meshgrid(codes, np.arange(F), indexing="ij"))
    assert got == set(zip(info.tolist(), p.tolist(), hist.after_mover(info, p).tolist()))

    # disappear(c, p, H') is the function disappear(c, p) (from every free cell)
    m = enc.enumerate(h.disappear(0, C, R, T) & rel.free(R) & rel.free(C), [C, R, h.vars(0, nxt=True)])
    got = set(zip(_cells(sw, m, "cx0", "cy0").tolist(), _cells(sw, m, "rx", "ry").tolist(), _info_of(sw, m, nxt=True).tolist()))
    c, p = (a.ravel() for a in np.meshgrid(np.arange(F), np.arange(F), indexing="ij"))
    assert got == set(zip(c.tolist(), p.tolist(), hist.disappear(c, p).tolist()))

    # after_robot along every forward step e = p * 4 + d, identity on turns (p == q)
    Q = ("rx'", "ry'")
    steps = rel.cell_step(R, Q)
    m = enc.enumerate(h.after_robot(0, R, Q) & valid & steps, [hv, R, Q, h.vars(0, nxt=True)])
    got = set(zip(_info_of(sw, m).tolist(), _cells(sw, m, "rx", "ry").tolist(), _cells(sw, m, "rx'", "ry'").tolist(),
                  _info_of(sw, m, nxt=True).tolist()))
    nbr = world.grid.neighbours.reshape(-1)
    edges = np.flatnonzero(nbr >= 0)
    info, e = (a.ravel() for a in np.meshgrid(codes, edges, indexing="ij"))
    want = set(zip(info.tolist(), (e // 4).tolist(), nbr[e].tolist(), hist.after_robot(info, e).tolist()))
    info, p = (a.ravel() for a in np.meshgrid(codes, np.arange(F), indexing="ij"))
    want |= set(zip(info.tolist(), p.tolist(), p.tolist(), info.tolist()))
    assert got == want

    # the initial history of a mover hidden from each R cell
    for p0 in range(F):
        m = enc.enumerate(h.initial(0, p0), [hv])
        assert _info_of(sw, m).tolist() == [hist.initial_info(p0)], p0


# --- sizes --------------------------------------------------------------------------------

@pytest.mark.parametrize("scenario, refinements", ORACLE_CASES)
def test_symbolic_game_sizes_equal_the_literal_reference(scenario, refinements):
    world = build_world(scenario)
    for refinement in refinements:
        ref = build_oracle(scenario, refinement=refinement.value)
        c = model_counts(build_game(symbolic_world(world, refinement=refinement)))
        assert (c.player1_states, c.player2_states, c.choices, c.transitions) == (
            ref.player1_states, ref.player2_states, ref.choices, ref.transitions), refinement


def _explicit_counts(world, refinement, cap=None):
    kw = {"history_cap": cap} if cap is not None else {}
    c = build_abstract_game(world, cell_tables(world), refinement, **kw).counts
    return c.player1_states, c.player2_states, c.choices, c.transitions


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds_with_regions(), st.integers(1, 3))
def test_symbolic_game_sizes_equal_explicit_on_random_worlds(scenario, cap):
    world = build_world(scenario)
    for refinement in REFINED:
        c = model_counts(build_game(symbolic_world(world, refinement=refinement, history_cap=cap)))
        assert (c.player1_states, c.player2_states, c.choices, c.transitions) == _explicit_counts(
            world, refinement, cap), refinement


# --- values: hybrid == explicit == symbolic -------------------------------------------------

@pytest.mark.parametrize("scenario, refinements", ORACLE_CASES)
def test_hybrid_and_symbolic_equal_explicit_on_the_reference_worlds(scenario, refinements):
    for refinement in refinements:
        explicit = _solve("explicit", scenario, refinement)
        _assert_same(_solve("hybrid", scenario, refinement), explicit)
        if len(scenario.movers) == 1:  # pure MTBDD iteration: two movers run in the slow test
            _assert_same(_solve("symbolic", scenario, refinement), explicit)


@pytest.mark.slow
def test_symbolic_equals_explicit_with_two_movers_and_every_refinement():
    two = [case for case in ORACLE_CASES if len(case.values[0].movers) > 1]
    assert two
    for case in two:
        scenario, refinements = case.values
        for refinement in refinements:
            _assert_same(_solve("symbolic", scenario, refinement), _solve("explicit", scenario, refinement))


def _tiny_example(name: str) -> Scenario:
    path = ROOT / "examples" / name
    names = {n for n, _ in lang.load_file(path).constants}
    return lang.load_file(path, {k: v for k, v in TINY.items() if k in names})


EXAMPLES = sorted(p.name for p in (ROOT / "examples").glob("*.sg"))
SMALL = [n for n in EXAMPLES if _tiny_example(n).free_cell_count <= 200]
LARGE = [n for n in EXAMPLES if n not in SMALL]


def _example_refinements(scenario: Scenario, full: bool = True) -> list[tuple[Refinement, int | None]]:
    """Return the refinements to compare on an example: components always, the others if ``full``."""
    out = [(Refinement.COMPONENTS, None)]
    if full:
        out.append((Refinement.MULTI_STEP, 3))
        if scenario.regions:
            out.append((Refinement.REGIONS, None))
    return out


def test_examples_split_covers_every_file():
    assert set(SMALL) | set(LARGE) == set(EXAMPLES) and SMALL and LARGE


@pytest.mark.parametrize("name", SMALL)
def test_hybrid_equals_explicit_with_every_refinement_on_the_examples(name):
    s = _tiny_example(name)
    # up to 100 free cells every refinement; the two-room maps (192 cells) components only here
    for refinement, cap in _example_refinements(s, full=s.free_cell_count <= 100):
        _assert_same(_solve("hybrid", s, refinement, cap), _solve("explicit", s, refinement, cap))


AT_FILE_SIZE = [n for n in EXAMPLES if not n.startswith("sc3_random")]
"""The examples compared at file size. Not the three 25 x 25 SC3 maps (555 free cells, no
constants to shrink them): each needs over 10 minutes here for both engines and every
refinement (2026-12-18, on this 2-core machine under load: sc3_random_s1 was stopped by
the 600 s per-test timeout, its explicit components game alone ran over 6 minutes, while
SC1 10 x 10 took 43 s and SC2 12 x 12 92 s). So no test compares the engines' refinements
on maps of that size; random maps are compared up to 5 x 5 (tests/strategies.py)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", AT_FILE_SIZE)
def test_hybrid_equals_explicit_with_every_refinement_on_the_examples_at_file_size(name):
    s = lang.load_file(ROOT / "examples" / name)
    for refinement, cap in _example_refinements(s):
        _assert_same(_solve("hybrid", s, refinement, cap), _solve("explicit", s, refinement, cap))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds_with_regions(), st.integers(1, 3))
def test_engines_agree_and_stay_sound_on_random_worlds(scenario, cap):
    hybrid_one = _solve("hybrid", scenario, Refinement.ONE_STEP, mdp=True)
    for refinement in REFINED:
        explicit = _solve("explicit", scenario, refinement, cap, mdp=True)
        hybrid = _solve("hybrid", scenario, refinement, cap, mdp=True)
        _assert_same(hybrid, explicit)
        assert hybrid_one.game.value <= hybrid.game.value + TOL, refinement
        assert hybrid.game.value <= hybrid.lifted.value + TOL, refinement
        assert hybrid.lifted.value <= hybrid.mdp.value + TOL, refinement
        if scenario.free_cell_count <= 6 and len(scenario.movers) == 1:
            _assert_same(_solve("symbolic", scenario, refinement, cap, mdp=True), explicit)


@pytest.mark.parametrize("engine", ["explicit", "hybrid", pytest.param("symbolic", marks=pytest.mark.slow)])
def test_the_4x4_regions_value_of_issue_17_in_every_engine(engine):
    # the value of an independent implementation of the tighter rule after a hidden move
    r = _solve(engine, repro_4x4(), Refinement.REGIONS, mdp=True)
    assert r.game.value == pytest.approx(0.643634, abs=1e-6)
    assert r.game.value <= r.lifted.value + TOL and r.lifted.value <= r.mdp.value + TOL


def test_sc5_components_stay_flat_in_the_hybrid_engine():
    # SEMANTICS.md section 7: with components the corridor's length does not matter
    values = []
    for length in (24, 32):
        s = lang.load_file(ROOT / "examples" / "sc5_corridor_components.sg", {"L": length})
        values.append(_solve("hybrid", s, Refinement.COMPONENTS).game.value)
    assert values[0] == pytest.approx(values[1], abs=1e-4)


def test_sc4_cameras_raise_the_value_in_the_hybrid_engine_with_components():
    plain = _solve("hybrid", lang.load_file(ROOT / "examples" / "sc4_rooms.sg"), Refinement.COMPONENTS).game.value
    cams = _solve("hybrid", lang.load_file(ROOT / "examples" / "sc4_rooms_cameras.sg"), Refinement.COMPONENTS).game.value
    assert cams > plain + 1e-3


def test_a_world_built_for_one_refinement_refuses_another():
    world = build_world(grid(2, 4, 1))
    sw = symbolic_world(world, refinement=Refinement.COMPONENTS)
    with pytest.raises(ValueError, match="built for refinement 'components'"):
        build_game(sw, Refinement.MULTI_STEP)
    # none and one-step share a world without history variables
    plain = symbolic_world(world, refinement=Refinement.ONE_STEP)
    assert model_counts(build_game(plain, Refinement.NONE)).player1_states <= model_counts(
        build_game(plain)).player1_states
