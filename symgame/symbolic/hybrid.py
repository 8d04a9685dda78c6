"""The hybrid engine: the symbolic builder with the sparse checker.

docs/semantics.md sections 5-8: every model (abstract game, lifted chain, world MDP, naive
chain) is built symbolically by `symgame.symbolic.engine.SymbolicBuilder` (BDD relations,
reachability by image computation, sizes by minterm counting), converted to a `SparseGame`
by `symgame.symbolic.sparse_convert` in bounded chunks (`SparseConversion`, within a memory
estimate from the exact symbolic counts checked against ``--max-memory``), and solved
by the `symgame.pipeline.SparseChecker` exactly like the explicit engine's models. The
game's Player-1 strategy goes back to a BDD over (block, action), from which the lifted
chain is built symbolically.
"""

from __future__ import annotations

from symgame.pipeline import Built, PipelineEngine, SparseChecker
from symgame.results import ModelTooLarge
from symgame.sizes import (BYTES_PER_CHUNK_ENTRY, BYTES_PER_SPARSE_ENTRY, BYTES_PER_SPARSE_ROW,
                           BYTES_PER_SPARSE_STATE, default_max_memory, format_bytes, resident_memory)
from symgame.symbolic.construct import SymbolicCounts
from symgame.symbolic.encoding import MAX_KEY_BITS
from symgame.symbolic.engine import SymbolicBuilder
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.sparse_convert import CHUNK_ENTRIES, chain_to_sparse, game_to_sparse, mdp_to_sparse


def _nodes(model: SymbolicModel) -> dict[str, int]:
    """Return the BDD and ADD node counts worth reporting for ``model``."""
    return {"bdd_nodes": int(model.relation.dag_size), "reachable_nodes": int(model.reachable.dag_size),
            "add_nodes": int(model.transitions.dag_size()), "layers": int(model.layers)}


_WHAT = {"game": "game", "lifted": "lifted chain", "naive": "naive chain", "mdp": "world MDP"}
_HINTS = {"game": "a smaller grid or a coarser refinement",
          "lifted": "--no-lift, a smaller grid or a coarser refinement",
          "naive": "--no-naive or a smaller grid", "mdp": "--no-mdp"}


def sparse_entries(kind: str, counts: SymbolicCounts) -> tuple[int, int, int]:
    """Return the (states, rows, entries) of the sparse form of a model, from its exact minterm counts.

    Games: the blocks plus at most one own Player-2 state per (block, action), the merged
    choices as rows (plus one relay row per pair) and their transitions (plus the relays).
    Chains and MDPs: states, (state, action) rows and transitions as counted.
    """
    if kind == "game":
        choices = counts.merged_choices if counts.merged_choices is not None else counts.choices
        transitions = counts.merged_transitions if counts.merged_transitions is not None else counts.transitions
        pairs = counts.player2_states
        # + one row and entry per block: absorbing blocks' self-loops, single-choice rows
        return (counts.player1_states + pairs, (choices or 0) + pairs + counts.player1_states,
                transitions + pairs + counts.player1_states)
    rows = counts.choices if counts.choices is not None else counts.states
    return counts.states, rows, counts.transitions


def conversion_bytes(kind: str, counts: SymbolicCounts, chunk_entries: int = CHUNK_ENTRIES) -> int:
    """Return the estimated peak bytes of converting and solving a model on top of what is resident.

    The final CSR arrays (`BYTES_PER_SPARSE_ENTRY` per entry, `BYTES_PER_SPARSE_ROW` per row),
    the solver's vectors and the state keys (`BYTES_PER_SPARSE_STATE` per state) and one
    chunk's working arrays (`BYTES_PER_CHUNK_ENTRY` per listed entry).
    """
    states, rows, entries = sparse_entries(kind, counts)
    chunk = min(entries, chunk_entries)
    return (BYTES_PER_SPARSE_ENTRY * entries + BYTES_PER_SPARSE_ROW * rows + BYTES_PER_SPARSE_STATE * states
            + BYTES_PER_CHUNK_ENTRY * chunk)


class SparseConversion:
    """Symbolic models -> sparse matrices for the sparse checker, within ``max_memory`` bytes.

    Before a model is converted, the memory its sparse form and its solution need is
    estimated from the exact counts of its symbolic construction (`conversion_bytes`) and
    added to the process's resident memory; above ``max_memory`` a game or chain raises
    `ModelTooLarge` (exit status 2) with the estimate and what to change, and an MDP (an
    optional bound) is skipped with a note in ``SolveResult.checks``. The conversion itself
    streams the model in chunks of at most ``chunk_entries`` entries.
    """

    def __init__(self, max_memory: int | None = None, chunk_entries: int = CHUNK_ENTRIES) -> None:
        self.max_memory = default_max_memory() if max_memory is None else max_memory
        self.chunk_entries = chunk_entries

    def _over(self, kind: str, counts: SymbolicCounts) -> str | None:
        """Return why converting the model would exceed ``max_memory``, or None if it fits."""
        need = conversion_bytes(kind, counts, self.chunk_entries)
        resident = resident_memory()
        if resident + need <= self.max_memory:
            return None
        states, _, entries = sparse_entries(kind, counts)
        return (f"the {_WHAT[kind]} has {states:,} states and {entries:,} sparse transition entries "
                f"(exact counts of its symbolic construction); converting and solving it needs "
                f"~{format_bytes(need)} on top of {format_bytes(resident)} in use, more than the limit of "
                f"{format_bytes(self.max_memory)} (--max-memory)")

    def convert(self, kind: str, built: Built) -> str | None:
        """Set ``built.sparse`` (games: also ``block_actions`` and ``view``); a message means: skip it."""
        model, c = built.model, built.counts
        over = self._over(kind, c)
        if over is not None:
            if kind == "mdp":
                return f"mdp not solved: {over}"
            raise ModelTooLarge(f"{over}; use {_HINTS[kind]}, or raise --max-memory")
        if kind == "game":
            view = game_to_sparse(model, chunk_entries=self.chunk_entries)
            built.details.update(stored_choices=view.game.n_choices, stored_transitions=view.game.n_transitions)
            built.block_actions = view.block_actions
        elif kind == "mdp":
            view = mdp_to_sparse(model, self.chunk_entries)
        else:
            view = chain_to_sparse(model, self.chunk_entries)
        built.sparse, built.view = view.game, view
        built.nodes = _nodes(model)
        return None


class HybridEngine(PipelineEngine):
    """Build every model symbolically (BDD/ADD), convert to sparse matrices, solve numerically.

    ``max_memory`` (bytes; default: 80 % of the memory available when the engine is made)
    bounds every conversion (`SparseConversion`); ``chunk_entries`` the entries listed at once.
    """

    name = "hybrid"

    def __init__(self, order: str = "axis", max_memory: int | None = None,
                 chunk_entries: int = CHUNK_ENTRIES) -> None:
        conversion = SparseConversion(max_memory, chunk_entries)
        super().__init__(SymbolicBuilder(order, MAX_KEY_BITS), SparseChecker(conversion))
        self.order = order
        self.max_memory = conversion.max_memory
        self.chunk_entries = chunk_entries
