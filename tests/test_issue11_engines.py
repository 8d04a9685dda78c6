"""Issue 11 item 7: the symbolic engine's stopping and the engines' lifted chains (docs/certified.md).

* The symbolic engine once ignored the tolerance: its extrapolated stopping rule ran until a
  sweep changed nothing (a 7 x 7 grid with a wall: 2249 sweeps). With interval iteration its
  sweeps follow the precision, as the explicit engine's do.
* The engines break ties alike (the symbolic attractors take the explicit engine's layers,
  docs/symbolic.md "Ties"), so on issue 11's 5 x 4 grid all three lift the same chain; they
  could still pick different strategies where their values differ by more than the tie
  tolerance. What holds in every engine is that the lifted interval lies in
  ``[game.lower, mdp.upper]`` and that the engines' game intervals overlap.
"""

from __future__ import annotations

import pytest

import lang
from symgame.engines import get_engine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions

WALL_4X4 = """scenario "4 x 4, a wall with a gap";
grid 4 x 4;
obstacle (1, 1);
obstacle (1, 2);
obstacle (1, 3);
robot at (0, 0) facing E;
goal (3, 3);
mover VC at (3, 3);
view 2;
"""

GRID_5X4 = """scenario "issue 11's 5 x 4 grid";
grid 5 x 4;
obstacle (3, 1);
obstacle (3, 2);
robot at (0, 0) facing E;
goal (4, 3);
mover VC at (4, 3);
view 2;
camera (4, 2);
camera (1, 3);
"""


def _solve(engine: str, text: str, precision: float, **flags: bool):
    options = SolveOptions(refinement=Refinement.ONE_STEP, precision=precision, **flags)
    return get_engine(engine).solve(lang.load_string(text), options, silent())


def test_symbolic_game_sweeps_follow_the_precision_on_a_wall_grid() -> None:
    only_game = {"lift": False, "mdp": False, "naive": False}
    sym = _solve("symbolic", WALL_4X4, 1e-2, **only_game).game
    coarse = _solve("explicit", WALL_4X4, 1e-2, **only_game).game
    fine = _solve("explicit", WALL_4X4, 1e-8, **only_game).game
    assert sym.upper - sym.lower <= 1e-2
    assert sym.lower <= coarse.upper + 1e-12 and coarse.lower <= sym.upper + 1e-12
    # measured: symbolic 125 / 94 sweeps at 1e-2, explicit 105 / 73 at 1e-2 and 278 / 162 at 1e-8.
    # Run until nothing changes, the symbolic engine would need more sweeps than either engine at 1e-8
    assert sym.details["iterations"] <= 2 * coarse.details["iterations"]
    assert sym.details["iterations"] < fine.details["iterations"]
    assert sym.details["upper_iterations"] <= 2 * coarse.details["upper_iterations"]


@pytest.mark.slow
def test_every_engine_lifts_within_game_lower_and_mdp_upper_on_the_5x4_grid() -> None:
    results = {engine: _solve(engine, GRID_5X4, 1e-6) for engine in ("explicit", "hybrid", "symbolic")}
    mdp_upper = min(r.mdp.upper for r in results.values())
    for engine, r in results.items():
        assert r.game.upper - r.game.lower <= 1e-6 and r.lifted.upper - r.lifted.lower <= 1e-6, engine
        assert r.game.lower <= r.lifted.upper + 1e-12, engine
        assert r.lifted.lower <= mdp_upper + 1e-12, engine
        # the models the engines build are the same, and so is the strategy: the same lifted chain
        assert (r.game.states, r.game.transitions) == (results["explicit"].game.states,
                                                       results["explicit"].game.transitions), engine
        assert (r.lifted.states, r.lifted.transitions) == (results["explicit"].lifted.states,
                                                           results["explicit"].lifted.transitions), engine
        assert r.lifted.value == pytest.approx(results["explicit"].lifted.value, abs=1e-6), engine
    games = [r.game for r in results.values()]
    assert max(g.lower for g in games) <= min(g.upper for g in games) + 1e-12  # the game intervals overlap
