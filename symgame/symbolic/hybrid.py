"""The hybrid engine: the symbolic builder with the sparse checker.

docs/semantics.md sections 5-8: every model (abstract game, lifted chain, world MDP, naive
chain) is built symbolically by `symgame.symbolic.engine.SymbolicBuilder` (BDD relations,
reachability by image computation, sizes by minterm counting), converted to a `SparseGame`
by `symgame.symbolic.sparse_convert` (`SparseConversion`, within a size limit), and solved
by the `symgame.pipeline.SparseChecker` exactly like the explicit engine's models. The
game's Player-1 strategy goes back to a BDD over (block, action), from which the lifted
chain is built symbolically.
"""

from __future__ import annotations

from symgame.pipeline import Built, PipelineEngine, SparseChecker
from symgame.results import ModelTooLarge
from symgame.symbolic.encoding import MAX_KEY_BITS
from symgame.symbolic.engine import SymbolicBuilder
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.sparse_convert import chain_to_sparse, game_to_sparse, mdp_to_sparse


def _nodes(model: SymbolicModel) -> dict[str, int]:
    """Return the BDD and ADD node counts worth reporting for ``model``."""
    return {"bdd_nodes": int(model.relation.dag_size), "reachable_nodes": int(model.reachable.dag_size),
            "add_nodes": int(model.transitions.dag_size()), "layers": int(model.layers)}


CONVERSION_LIMIT = 100_000_000
"""Most sparse transition entries the engine converts (measured peak: about 100 bytes each)."""

_WHAT = {"game": "game", "lifted": "lifted chain", "naive": "naive chain", "mdp": "mdp"}


def _convertible(what: str, entries: int, limit: int) -> None:
    """Raise `ModelTooLarge` when a model would need more than ``limit`` sparse entries."""
    if entries > limit:
        raise ModelTooLarge(f"the {what} would need {entries:,} sparse transition entries, more than the "
                            f"hybrid engine's limit of {limit:,} (the explicit engine builds its models "
                            f"without this conversion)")


class SparseConversion:
    """Symbolic models -> sparse matrices for the sparse checker, within ``limit`` sparse entries.

    A larger game or chain raises `ModelTooLarge`; a larger MDP (an optional bound) is
    skipped with a note in ``SolveResult.checks``.
    """

    def __init__(self, limit: int = CONVERSION_LIMIT) -> None:
        self.limit = limit

    def convert(self, kind: str, built: Built) -> str | None:
        """Set ``built.sparse`` (games: also ``block_actions`` and ``view``); a message means: skip it."""
        model, c = built.model, built.counts
        if kind == "game":
            _convertible("game", c.player1_states + (c.merged_choices or 0) + (c.merged_transitions or 0), self.limit)
            view = game_to_sparse(model)
            built.details.update(stored_choices=view.game.n_choices, stored_transitions=view.game.n_transitions)
            built.block_actions = view.block_actions
        elif kind == "mdp":
            if c.transitions > self.limit:
                return (f"mdp not solved: {c.states:,} states and {c.transitions:,} "
                        f"transitions exceed the hybrid engine's conversion limit")
            view = mdp_to_sparse(model)
        else:
            _convertible(_WHAT[kind], c.transitions, self.limit)
            view = chain_to_sparse(model)
        built.sparse, built.view = view.game, view
        built.nodes = _nodes(model)
        return None


class HybridEngine(PipelineEngine):
    """Build every model symbolically (BDD/ADD), convert to sparse matrices, solve numerically.

    ``conversion_limit`` bounds the sparse size of every converted model (`SparseConversion`).
    """

    name = "hybrid"

    def __init__(self, order: str = "axis", conversion_limit: int = CONVERSION_LIMIT) -> None:
        super().__init__(SymbolicBuilder(order, MAX_KEY_BITS), SparseChecker(SparseConversion(conversion_limit)))
        self.order = order
        self.conversion_limit = conversion_limit
