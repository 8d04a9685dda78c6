"""Explicit numeric solving of reach-avoid games, MDPs and Markov chains (paper section 2).

Every algorithm works on `SparseGame` (`symgame.solving.sparse`) and the objective
``P [ !bad U goal ]`` (goal wins over bad, docs/semantics.md section 3):

* `symgame.solving.qualitative` -- value-0 / value-1 states by graph fixpoints;
* `symgame.solving.bellman` -- Bellman operators on the undecided states, block Gauss-Seidel;
* `symgame.solving.interval` -- interval iteration: lower and upper bounds, end-component
  deflation, Player-2 replies (docs/certified.md);
* `symgame.solving.numeric` -- certified value iteration (`solve_game`, `certified_game`,
  `mdp_max_reach`);
* `symgame.solving.strategy` -- optimal memoryless strategies, strategies that guarantee a
  lower iterate, induced chains;
* `symgame.solving.markov` -- reach probabilities of Markov chains by a linear solve;
* `symgame.solving.kernels`, `symgame.solving.graph_kernels` -- optional compiled (numba)
  sweeps and graph searches of the game solver, with the numpy results bit for bit.
"""

from symgame.solving.markov import ChainSolution, reach_probabilities, solve_chain
from symgame.solving.numeric import GameSolution, mdp_max_reach, solve_game
from symgame.solving.qualitative import (
    Attractor,
    ChoiceGraph,
    SolvingError,
    almost_sure_attractor,
    almost_sure_states,
    positive_attractor,
    positive_states,
)
from symgame.solving.sparse import PLAYER1, PLAYER2, SparseGame, markov_chain
from symgame.solving.strategy import (
    fix_strategies,
    induced_chain,
    optimal_strategies,
    strategy_value,
)

__all__ = [
    "PLAYER1",
    "PLAYER2",
    "Attractor",
    "ChainSolution",
    "ChoiceGraph",
    "GameSolution",
    "SolvingError",
    "SparseGame",
    "almost_sure_attractor",
    "almost_sure_states",
    "fix_strategies",
    "induced_chain",
    "markov_chain",
    "mdp_max_reach",
    "optimal_strategies",
    "positive_attractor",
    "positive_states",
    "reach_probabilities",
    "solve_chain",
    "solve_game",
    "strategy_value",
]
