"""Every example scenario solved with and without the one-step refinement.

SEMANTICS.md sections 7-8: game <= lifted <= MDP, naive <= MDP, and the one-step
refinement never lowers the game value. Families are solved at small sizes in the default
run; the fixed 25 x 25 SC3 maps (about a million states each) only with ``-m slow``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import lang
from symgame.explicit.engine import ExplicitEngine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions

ROOT = Path(__file__).resolve().parent.parent
SMALL = {"W": 6, "H": 5, "N": 8, "L": 8}
SLOW = {"sc3_random_s1.sg", "sc3_random_s2.sg", "sc3_random_s3.sg"}
TOL = 1e-6


def _load(path: Path):
    names = {name for name, _ in lang.load_file(path).constants}
    return lang.load_file(path, {k: v for k, v in SMALL.items() if k in names})


def _params():
    for path in sorted((ROOT / "examples").glob("*.sg")):
        marks = [pytest.mark.slow] if path.name in SLOW else []
        yield pytest.param(path, id=path.name, marks=marks)


@pytest.mark.parametrize("path", list(_params()))
def test_bounds_hold_on_every_example(path):
    scenario = _load(path)
    results = {}
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        r = ExplicitEngine().solve(scenario, SolveOptions(refinement=refinement, tolerance=1e-9), silent())
        assert r.game.value <= r.lifted.value + TOL
        assert r.lifted.value <= r.mdp.value + TOL
        assert r.naive.value <= r.mdp.value + TOL
        results[refinement] = r
    assert results[Refinement.ONE_STEP].game.value >= results[Refinement.NONE].game.value - TOL
    assert results[Refinement.ONE_STEP].mdp.value == pytest.approx(results[Refinement.NONE].mdp.value, abs=1e-9)


def test_sc4_cameras_raise_the_game_value():
    plain = lang.load_file(ROOT / "examples/sc4_rooms.sg")
    cams = lang.load_file(ROOT / "examples/sc4_rooms_cameras.sg")
    opts = SolveOptions(refinement=Refinement.ONE_STEP, lift=False, mdp=False, naive=False, tolerance=1e-7)
    v0 = ExplicitEngine().solve(plain, opts, silent()).game.value
    v1 = ExplicitEngine().solve(cams, opts, silent()).game.value
    assert v1 > v0 + 0.01


@pytest.mark.parametrize("path", list(_params()))
def test_history_refinements_on_every_example(path):
    """Coarser game <= refined game <= lifted value of the refined strategy <= MDP value."""
    scenario = _load(path)
    engine = ExplicitEngine()
    one = engine.solve(scenario, SolveOptions(refinement=Refinement.ONE_STEP, lift=False, naive=False,
                                              tolerance=1e-9), silent())
    refinements = [(Refinement.COMPONENTS, None), (Refinement.MULTI_STEP, 2)]
    if scenario.regions:
        refinements.append((Refinement.REGIONS, None))
    for refinement, cap in refinements:
        r = engine.solve(scenario, SolveOptions(refinement=refinement, history_cap=cap, mdp=False, naive=False,
                                                tolerance=1e-9), silent())
        assert r.game.value >= one.game.value - TOL, refinement
        assert r.game.value <= r.lifted.value + TOL, refinement
        assert r.lifted.value <= one.mdp.value + TOL, refinement
