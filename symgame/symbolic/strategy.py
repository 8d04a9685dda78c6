"""The strategy of the symbolic and hybrid engines: a BDD over (block, action).

docs/semantics.md sections 4 and 8. `SymbolicBlockStrategy` implements
`symgame.strategy.Strategy` without the explicit engine: its table keyed by observation is
the BDD's minterms over the reachable blocks at R's turn (`Encoding.enumerate`, one numpy
step per BDD level), and its controller is read off its symbolic lifted chain, listed as
sparse rows (`symgame.symbolic.sparse_convert.chain_to_sparse`): the memory of a lifted
state is its block (the state with each far mover's cell replaced by the canonical (0, 0),
as in `symgame.symbolic.construct.lift_strategy`), its observation R's position, the turn
and each mover's cell where R sees it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.controller import ControllerError, ControllerTables
from symgame.errors import UnsupportedError
from symgame.model import Heading, Refinement
from symgame.strategy import ObservationStrategy
from symgame.symbolic.construct import SymbolicWorld, build_lifted_chain
from symgame.symbolic.encoding import FAR, KNOWN, STAY, EncodingError
from symgame.symbolic.model import SymbolicModel
from symgame.world import World
from symgame.world.graphs import NO_HEADING


@dataclass(eq=False)
class SymbolicBlockStrategy:
    """A Player-1 strategy as a BDD over (block variables, ``a``), with its world and game."""

    bdd: Any
    sw: SymbolicWorld
    game: SymbolicModel
    refinement: Refinement
    lifted: SymbolicModel | None = None
    """The symbolic lifted chain, once built (the controller reads it)."""
    states: Any = None
    """Hybrid engine: the game's blocks in sparse order (`StateIndex`) ..."""
    actions: np.ndarray | None = None
    """... and the action per block there (the same strategy as arrays)."""

    @property
    def world(self) -> World:
        """Return the world the strategy plays in."""
        return self.sw.world

    def decisions(self) -> tuple[np.ndarray, np.ndarray, Any]:
        """Return the sorted block keys at R's turn (reachable, not absorbing), their actions, the minterms.

        Keys are packed over the game's state variables (`Encoding.pack`); a block with
        several actions in the BDD raises `ControllerError` (the strategy is not a function).
        """
        enc, game = self.sw.enc, self.game
        x_vars = tuple(game.x_vars)
        deciding = self.bdd & game.reachable & enc.eq("t", 0) & ~game.absorbing & ~enc.eq("a", STAY)
        try:
            m = enc.enumerate(deciding, [x_vars, ("a",)])
        except EncodingError as error:  # a block needs more bits than one int64 key
            raise UnsupportedError(f"the strategy's blocks cannot be listed: {error}") from None
        keys, actions = m.key(0), m.decode("a")
        order = np.argsort(keys, kind="stable")
        keys, actions = keys[order], actions[order]
        if np.any(keys[1:] == keys[:-1]):
            raise ControllerError("the strategy gives several actions to a block: internal error")
        return keys, actions, (m, order)

    def observation_table(self, scenario_name: str | None = None) -> ObservationStrategy:
        """Return the strategy as a table keyed by observation (R's turn, non-absorbing blocks).

        Only a memoryless strategy (refinement ``none`` or ``one-step``) is such a table; the
        history refinements' strategies need their memory (a controller).
        """
        if not self.refinement.memoryless:
            raise UnsupportedError(f"a {self.refinement.value} strategy keeps a history and is not a table "
                                   f"keyed by observation")
        _, actions, (m, order) = self.decisions()
        n = self.sw.n_movers

        def col(ref: str) -> np.ndarray:
            return m.decode(ref)[order]

        kinds = np.stack([col(f"k{j}") for j in range(n)], axis=1).reshape(actions.size, n)
        if np.any(kinds == KNOWN):
            raise UnsupportedError("a known-invisible status at R's turn cannot be keyed by observation")
        rx, ry, rh = col("rx"), col("ry"), col("rh")
        mx = np.stack([col(f"mx{j}") for j in range(n)], axis=1).reshape(actions.size, n)
        my = np.stack([col(f"my{j}") for j in range(n)], axis=1).reshape(actions.size, n)
        table: dict = {}
        names, has_heading = self.world.robot.actions, self.world.robot.has_heading
        for b in range(actions.size):  # output formatting only: one dict entry per decision
            movers = tuple("far" if kinds[b, j] == FAR else (int(mx[b, j]), int(my[b, j])) for j in range(n))
            robot = (int(rx[b]), int(ry[b]), Heading(int(rh[b])).name if has_heading else NO_HEADING)
            table[(robot, movers)] = names[int(actions[b])]
        return ObservationStrategy(table=table, refinement=self.refinement.value, scenario=scenario_name,
                                   movements=names)

    def controller(self) -> ControllerTables:
        """Return the finite-memory controller of this strategy (memory: the block)."""
        from symgame.explicit.controllers import controller_of_chain, observation_keys
        from symgame.symbolic.sparse_convert import chain_to_sparse
        from symgame.world.cells import cell_tables

        if self.lifted is None:
            self.lifted = build_lifted_chain(self.sw, self.bdd, self.refinement)
        try:
            view = chain_to_sparse(self.lifted)
        except EncodingError as error:  # a lifted state needs more bits than one int64 key
            raise UnsupportedError(f"the strategy's lifted chain cannot be listed as a controller: {error}") from None
        st, enc, world, n = view.states, self.sw.enc, self.world, self.sw.n_movers
        cols = {ref: st.decode(ref) for ref in st.x_vars}
        index_of = world.grid.index_of
        p = world.robot.position_of(index_of[cols["ry"], cols["rx"]], cols["rh"])
        cells = np.stack([index_of[cols[f"my{j}"], cols[f"mx{j}"]] for j in range(n)], axis=1).reshape(st.n, n)
        turn = cols["t"]
        obs = observation_keys(world, cell_tables(world), p, turn, cells)
        for j in range(n):  # the block of a lifted state: far movers at the canonical cell
            far = cols[f"k{j}"] == FAR
            cols[f"mx{j}"] = np.where(far, 0, cols[f"mx{j}"])
            cols[f"my{j}"] = np.where(far, 0, cols[f"my{j}"])
        x_vars = tuple(self.game.x_vars)
        memory = enc.pack(x_vars, {ref: cols[ref] for ref in x_vars})
        keys, actions, _ = self.decisions()
        decide = (turn == 0) & ~view.game.goal & ~view.game.bad
        pos = np.minimum(np.searchsorted(keys, memory[decide]), max(keys.size - 1, 0))
        if keys.size == 0 and np.any(decide) or np.any(keys[pos] != memory[decide]):
            raise ControllerError("a reachable lifted state's block has no action in the strategy: internal error")
        action = np.full(st.n, -1, dtype=np.int64)
        action[decide] = actions[pos]
        return controller_of_chain(world, view.game, memory, obs, turn, action)

    def evaluate(self) -> float:
        """Return the exact safety of the controller on the world POMDP (`evaluate_controller`)."""
        from symgame.explicit.controllers import evaluate_controller
        from symgame.world.cells import cell_tables

        return evaluate_controller(self.world, cell_tables(self.world), self.controller())
