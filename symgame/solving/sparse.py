"""Turn-based stochastic games, MDPs and Markov chains as sparse matrices.

The data holder shared by every numeric algorithm in `symgame.solving` (paper section 2:
Definition "Probabilistic Game"; an MDP is a game without Player-2 states, a Markov chain
an MDP with one choice per state). The explicit engine builds these directly and the hybrid
engine converts its symbolic models into them.

Layout: the choices of state ``s`` are the rows ``row_start[s] : row_start[s + 1]`` of
``matrix`` (shape ``(n_choices, n_states)``, each row a probability distribution over
successor states). Every state has at least one choice (absorbing states carry a
self-loop). The objective is always ``P [ !bad U goal ]``: a state that is both goal and
bad counts as goal (docs/semantics.md section 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

PLAYER1 = 1
"""The maximiser (the robot)."""
PLAYER2 = 2
"""The minimiser (the adversary that resolves the abstraction)."""


@dataclass(frozen=True, eq=False)
class SparseGame:
    """A turn-based stochastic reach-avoid game in sparse matrix form.

    ``player[s]`` is 1 (maximiser) or 2 (minimiser). ``choice_label[k]`` is an optional
    integer tag of choice row ``k`` (e.g. R's movement), kept for strategy export.
    """

    player: np.ndarray
    row_start: np.ndarray
    matrix: sp.csr_array
    goal: np.ndarray
    bad: np.ndarray
    initial: int
    choice_label: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        """Return the number of states."""
        return int(self.player.shape[0])

    @property
    def n_choices(self) -> int:
        """Return the number of choices (rows of ``matrix``)."""
        return int(self.matrix.shape[0])

    @property
    def n_transitions(self) -> int:
        """Return the number of non-zero transition entries."""
        return int(self.matrix.nnz)

    def choice_owner(self) -> np.ndarray:
        """Return, for every choice row, the state it belongs to."""
        if self.n_choices == self.n_states:
            # every state has at least one choice, so here exactly one (a Markov chain)
            return np.arange(self.n_states, dtype=np.int64)
        counts = np.diff(self.row_start)
        return np.repeat(np.arange(self.n_states, dtype=np.int64), counts)

    def check(self) -> None:
        """Raise ``ValueError`` if the arrays are inconsistent (sizes, stochastic rows)."""
        n = self.n_states
        if self.row_start.shape != (n + 1,) or self.row_start[0] != 0:
            raise ValueError("row_start must have n_states + 1 entries starting at 0")
        if self.row_start[-1] != self.n_choices:
            raise ValueError("row_start[-1] must equal the number of choice rows")
        if np.any(np.diff(self.row_start) < 1):
            raise ValueError("every state needs at least one choice")
        if self.matrix.shape[1] != n:
            raise ValueError("matrix must have one column per state")
        sums = np.asarray(self.matrix.sum(axis=1)).ravel()
        if not np.allclose(sums, 1.0, atol=1e-9):
            bad_row = int(np.argmax(np.abs(sums - 1.0)))
            raise ValueError(f"choice row {bad_row} sums to {sums[bad_row]}, not 1")
        if self.goal.shape != (n,) or self.bad.shape != (n,):
            raise ValueError("goal and bad must have one entry per state")
        if not 0 <= self.initial < n:
            raise ValueError(f"initial state {self.initial} out of range 0..{n - 1}")


def markov_chain(matrix: sp.csr_array, goal: np.ndarray, bad: np.ndarray, initial: int) -> SparseGame:
    """Return the Markov chain with transition ``matrix`` as a one-choice-per-state game."""
    n = matrix.shape[0]
    return SparseGame(
        player=np.full(n, PLAYER1, dtype=np.int8),
        row_start=np.arange(n + 1, dtype=np.int64),
        matrix=sp.csr_array(matrix),
        goal=np.asarray(goal, dtype=bool),
        bad=np.asarray(bad, dtype=bool),
        initial=int(initial),
    )
