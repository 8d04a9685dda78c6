"""Bellman operators on the undecided states, and block Gauss-Seidel sweeps over them.

The numeric core shared by value iteration of games and MDPs (`symgame.solving.numeric`)
and of Markov chains (`symgame.solving.markov`); paper section 2, objective
``P [ !bad U goal ]`` (docs/semantics.md section 3). On the states whose value the graph analysis
(`symgame.solving.qualitative`) left open, the operator is::

    V(s) = max_a (sum_s' P(s, a, s') V(s') + b(s, a))     s a Player-1 state
    V(s) = min_a (sum_s' P(s, a, s') V(s') + b(s, a))     s a Player-2 state

with ``b(s, a)`` the probability of moving into a value-1 state. Iterated from 0 every
sweep (Jacobi or block Gauss-Seidel) is a lower bound that increases monotonically to the
least fixpoint; the order in which the states of a sweep are updated only changes how fast.

Block Gauss-Seidel: the states are sorted by their attractor rank (distance to goal) and
cut into blocks, by default one per rank layer (`layer_bounds`); a block is computed from
the newest values of all blocks before it, so within one sweep values travel from goal
outwards through every layer. Inside a block the update is a Jacobi step, so the order of
the states inside a block does not matter, and each block keeps its states sorted by
their number of choices to take the max/min over contiguous slices (`Block`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from symgame.solving.qualitative import ChoiceGraph
from symgame.solving.sparse import PLAYER2, SparseGame

MAX_BLOCKS = 4096
"""Upper limit on the number of Gauss-Seidel blocks formed from rank layers."""

MIN_BLOCK_STATES = 64
"""Rank layers smaller than this share a Gauss-Seidel block with the layers after them."""

STAIR_CHOICES = 4
"""States with up to this many choices are reduced slot by slot; those with more by ``reduceat``."""


@dataclass(frozen=True, eq=False)
class BellmanSystem:
    """The Bellman operator restricted to the undecided states ``states`` (in this order).

    ``matrix`` holds the choice rows of these states (grouped per state, ``starts`` the
    first local row of each state) with columns renumbered to positions in ``states``;
    ``constant`` is each row's probability of moving into a value-1 state. ``row_sign`` is
    +1 on Player-1 rows and -1 on Player-2 rows, so both players reduce with one
    ``np.maximum.reduceat``: ``min q = -max(-q)``.
    """

    states: np.ndarray
    matrix: sp.csr_array
    constant: np.ndarray
    starts: np.ndarray
    row_sign: np.ndarray
    state_sign: np.ndarray
    has_minimiser: bool

    @classmethod
    def build(
        cls, game: SparseGame, states: np.ndarray, one: np.ndarray, graph: ChoiceGraph
    ) -> BellmanSystem:
        """Return the operator on ``states`` (index array), with value 1 fixed on ``one``."""
        n = game.n_states
        full = sp.csr_array(game.matrix)
        lo = graph.row_start[states]
        counts = graph.row_start[states + 1] - lo
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        n_rows = int(counts.sum())
        if np.all(np.diff(states) > 0):
            # rows in their original order: select the entries by a mask, no gather
            selected = np.zeros(n, dtype=bool)
            selected[states] = True
            entry_mask = np.repeat(selected[graph.owner], np.diff(full.indptr))
            data, indices = full.data[entry_mask], full.indices[entry_mask]
            lengths = np.diff(full.indptr)[selected[graph.owner]]
            del entry_mask
        else:
            rows = np.repeat(lo - starts, counts) + np.arange(n_rows, dtype=np.int64)
            lengths = full.indptr[rows + 1] - full.indptr[rows]
            entries = ranges(full.indptr[rows], lengths)
            del rows
            data, indices = full.data[entries], full.indices[entries]
            # every temporary of the transition size goes as soon as it is used: on a large
            # lifted chain they add up to several times the matrix (docs/performance.md)
            del entries
        indptr = np.concatenate([[0], np.cumsum(lengths)])
        del lengths
        index_type = np.int32 if max(n, data.size) < 2**31 - 1 else np.int64
        # b(row) = probability of moving into a value-1 state
        constant = sp.csr_array((data, indices, indptr), shape=(n_rows, n)) @ np.asarray(one, dtype=np.float64)
        column = np.full(n, -1, dtype=index_type)
        column[states] = np.arange(states.size, dtype=index_type)
        local = column[indices]
        del indices, column
        inside = local >= 0
        # (bool -> int64 cumsum is slow; a uint8 view with an int64 accumulator is not)
        running = np.empty(inside.size + 1, dtype=np.int64)
        running[0] = 0
        np.cumsum(inside.view(np.uint8), dtype=np.int64, out=running[1:])
        kept = running[indptr].astype(index_type)
        del running
        data = data[inside]
        local = local[inside]
        del inside
        matrix = sp.csr_array((data, local, kept), shape=(n_rows, states.size))
        minimiser = np.asarray(game.player)[states] == PLAYER2
        # +1 / -1 as int8: exact in every product with a float64, an eighth of the bytes
        state_sign = np.where(minimiser, -1, 1).astype(np.int8)
        return cls(
            states=states,
            matrix=matrix,
            constant=constant,
            starts=starts,
            row_sign=np.repeat(state_sign, counts),
            state_sign=state_sign,
            has_minimiser=bool(minimiser.any()),
        )

    @property
    def counts(self) -> np.ndarray:
        """Return the number of choice rows of each state."""
        return np.diff(np.append(self.starts, self.matrix.shape[0]))

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Return one Jacobi sweep: per state ``max``/``min`` over its rows of ``P x + b``."""
        # V(s) = opt_a sum_s' P(s, a, s') V(s')  with V = 1 on the almost-sure states
        q = self.matrix @ x
        q += self.constant
        if self.has_minimiser:
            q *= self.row_sign
            return np.maximum.reduceat(q, self.starts) * self.state_sign
        return np.maximum.reduceat(q, self.starts)

    def blocks(self, count: int) -> list[Block]:
        """Split the operator into ``count`` consecutive blocks of states of about equal size."""
        return self.blocks_at(np.linspace(0, self.states.size, count + 1).round().astype(np.int64))

    def blocks_at(self, bounds: np.ndarray) -> list[Block]:
        """Split the operator into the blocks of states ``bounds[k]:bounds[k + 1]`` (ascending, 0 to size).

        The blocks evaluate ``P x + b`` on the extended iterate ``x`` of `extended_zeros`.
        """
        bounds = np.asarray(bounds, dtype=np.int64)
        counts = self.counts
        result = []
        for k in range(bounds.size - 1):  # one iteration per block
            s0, s1 = int(bounds[k]), int(bounds[k + 1])
            if s1 > s0:
                result.append(self._block(s0, s1, counts[s0:s1]))
        return result

    def _block(self, s0: int, s1: int, counts: np.ndarray) -> Block:
        """Return the block of states ``s0:s1`` with ``counts`` choice rows each."""
        n = self.states.size
        m = s1 - s0
        # evaluation order of the states: many-choice ("tail") states first, then the others by
        # decreasing number of choices, so that "states with more than j choices" is a prefix
        order = np.argsort(-counts, kind="stable")
        if np.array_equal(order, np.arange(m)):
            order = None
            c = counts
        else:
            c = counts[order]
        n_tail = int(np.count_nonzero(c > STAIR_CHOICES))
        local_start = self.starts[s0:s1] - self.starts[s0]
        if order is not None:
            local_start = local_start[order]
        # slot-major row order for the stair states: their first rows, then their second rows, ...
        stair_c = c[n_tail:]
        slots = [int(np.count_nonzero(stair_c > j)) for j in range(int(stair_c.max(initial=0)))]
        tail_rows = np.repeat(local_start[:n_tail], c[:n_tail]) + ranges(np.zeros(n_tail, np.int64), c[:n_tail])
        stair_rows = [local_start[n_tail:n_tail + mj] + j for j, mj in enumerate(slots)]
        rows = np.concatenate([tail_rows, *stair_rows]).astype(np.int64) + int(self.starts[s0])
        # the rows' entries, with the value-1 constant as an extra column n (the iterate holds 1 there)
        a = self.matrix
        lengths = a.indptr[rows + 1] - a.indptr[rows]
        entries = ranges(a.indptr[rows].astype(np.int64), lengths.astype(np.int64))
        constant = self.constant[rows]
        has_constant = constant != 0
        lengths = lengths + has_constant
        indptr = np.concatenate([[0], np.cumsum(lengths)])
        index_type = a.indices.dtype
        data = np.empty(int(indptr[-1]))
        indices = np.empty(int(indptr[-1]), dtype=index_type)
        last = indptr[1:][has_constant] - 1
        body = np.ones(data.size, dtype=bool)
        body[last] = False
        # P2 rows negated: one maximum serves both players, min q = -max(-q)
        sign = self.row_sign[rows]
        data[body] = a.data[entries] * np.repeat(sign, lengths - has_constant)
        indices[body] = a.indices[entries]
        data[last] = constant[has_constant] * sign[has_constant]
        indices[last] = n
        state_sign = self.state_sign[s0:s1] if order is None else self.state_sign[s0:s1][order]
        minimiser = bool((state_sign < 0).any())
        tail_starts = np.concatenate([[0], np.cumsum(c[:n_tail])[:-1]]).astype(np.int64)
        return Block(
            first=s0,
            stop=s1,
            order=order,
            matrix=sp.csr_array((data, indices, indptr.astype(index_type)), shape=(rows.size, n + 1)),
            n_tail=n_tail,
            tail_rows=int(tail_rows.size),
            tail_starts=tail_starts,
            slots=tuple(slots),
            state_sign=state_sign if minimiser else None,
        )


@dataclass(frozen=True, eq=False)
class Block:
    """The states ``first:stop`` of a `BellmanSystem`, prepared for fast repeated updates.

    ``matrix`` holds the block's rows in evaluation order (Player-2 rows negated), with the
    constant ``b`` in the extra column ``n``. The states are taken in the order ``order``
    (local indices; None: as they are): first the ``n_tail`` states with more than
    `STAIR_CHOICES` choices, their rows grouped per state and reduced by ``reduceat``; then
    the others, whose rows come slot by slot -- ``slots[j]`` is the number of them with
    more than ``j`` choices, a prefix since they are sorted by decreasing choice count.
    """

    first: int
    stop: int
    order: np.ndarray | None
    matrix: sp.csr_array
    n_tail: int
    tail_rows: int
    tail_starts: np.ndarray
    slots: tuple[int, ...]
    state_sign: np.ndarray | None
    """-1 on Player-2 states (their maximum was taken over negated rows); None without any."""

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Return the new values of this block's states (in ``order``) from the extended iterate ``x``."""
        q = self.matrix @ x
        t = self.n_tail
        if t == 0 and len(self.slots) == 1 and self.state_sign is None:
            return q  # one choice per state: nothing to reduce
        out = np.empty(self.stop - self.first)
        if t:
            np.maximum.reduceat(q[:self.tail_rows], self.tail_starts, out=out[:t])
        off = self.tail_rows
        if self.slots:
            m0 = self.slots[0]
            out[t:] = q[off:off + m0]
            off += m0
            for mj in self.slots[1:]:
                part = out[t:t + mj]
                np.maximum(part, q[off:off + mj], out=part)
                off += mj
        if self.state_sign is not None:
            out *= self.state_sign
        return out


def extended_zeros(n: int) -> np.ndarray:
    """Return the start iterate of `Block.apply`: ``n`` zeros and the constant 1 of column ``n``."""
    x = np.zeros(n + 1)
    x[n] = 1.0
    return x


def change(new: np.ndarray, old: np.ndarray, relative: bool) -> float:
    """Return the largest change from ``old`` to ``new`` (absolute or relative to ``new``)."""
    if new.size == 0:
        return 0.0
    diff = np.abs(new - old)
    if relative:
        # a value still at 0 has not moved; dividing by it would be 0/0
        diff = np.divide(diff, np.abs(new), out=np.zeros_like(diff), where=new != 0)
    return float(diff.max())


def iterate_blocks(
    system: BellmanSystem, bounds: np.ndarray, tolerance: float, max_iterations: int, relative: bool
) -> tuple[np.ndarray, int, float]:
    """Return ``(x, sweeps, estimate)`` of block Gauss-Seidel from 0 with blocks at ``bounds``.

    Stops by `Extrapolation` (``estimate`` is its last estimate of the remaining change).
    """
    parts = system.blocks_at(bounds)
    n = system.states.size
    x = extended_zeros(n)
    stop = Extrapolation(tolerance)
    for sweep in range(1, max_iterations + 1):
        largest = 0.0
        for part in parts:
            new = part.apply(x)
            if part.order is None:
                old = x[part.first:part.stop]
                largest = max(largest, change(new, old, relative))
                old[...] = new
            else:
                where = part.first + part.order
                largest = max(largest, change(new, x[where], relative))
                x[where] = new
        if stop.done(largest):
            return x[:n], sweep, stop.estimate
    return x[:n], max_iterations, stop.estimate


def sort_within_blocks(states: np.ndarray, bounds: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Return ``states`` reordered inside each block ``bounds[k]:bounds[k+1]`` by decreasing ``counts``.

    Updates inside a block are a Jacobi step, so this changes no value; it lets every
    `Block` use its states as they are (no gather and scatter of the iterate).
    """
    block_of = np.repeat(np.arange(bounds.size - 1), np.diff(bounds))
    return states[np.lexsort((-counts, block_of))]


class Extrapolation:
    """Stop when the geometrically extrapolated remaining change is below ``tolerance``.

    Iterates from below approach the fixpoint roughly geometrically: if one sweep changes
    the values by ``d_k`` and the ratio of successive changes is ``q < 1``, the changes still
    to come add up to about ``d_k * q / (1 - q)``. The plain rule ``d_k < tolerance``
    stops far too early when ``q`` is close to 1 (slowly mixing movers). The estimate uses
    the largest ratio of the last few sweeps. It is a heuristic, not a sound bound.
    """

    def __init__(self, tolerance: float, window: int = 5) -> None:
        self.tolerance = tolerance
        self.window = window
        self.changes: list[float] = []
        self.estimate = np.inf

    def done(self, change: float) -> bool:
        """Record the change of one sweep; return whether to stop."""
        self.changes.append(change)
        if change == 0.0:
            self.estimate = 0.0
            return True
        recent = self.changes[-(self.window + 1):]
        if len(recent) < 2:
            self.estimate = np.inf
            return False
        ratios = [b / a for a, b in zip(recent, recent[1:]) if a > 0]
        q = max(ratios) if ratios else 1.0
        self.estimate = change if q >= 1.0 else max(change, change * q / (1.0 - q))
        if q >= 1.0:
            return False
        return self.estimate < self.tolerance


def layer_bounds(ranks: np.ndarray) -> np.ndarray:
    """Return Gauss-Seidel block boundaries along ``ranks`` (ascending): one block per rank layer.

    A state of rank ``k`` has a successor of rank ``k - 1`` (its way towards goal), so with
    one block per layer each state is updated from the new values of the layer that leads
    it to goal in the same sweep. A cut inside a layer gains nothing (states of one layer
    rarely depend on each other), while a block straddling two layers makes the second
    wait a sweep for the first: values then travel outwards only a few layers per sweep
    (measured on SC1 50 x 50: 421 sweeps with 512 equal blocks, 219 with one per layer).
    Layers smaller than `MIN_BLOCK_STATES` are merged with the following ones (the cost
    of a block is mostly fixed overhead), and at most `MAX_BLOCKS` blocks are formed.
    """
    n = ranks.size
    cuts = np.flatnonzero(ranks[1:] != ranks[:-1]) + 1
    min_size = MIN_BLOCK_STATES
    while True:
        kept = _merge_small(cuts, n, min_size)
        if len(kept) - 1 <= MAX_BLOCKS:
            return np.array(kept, dtype=np.int64)
        min_size *= 2


def _merge_small(cuts: np.ndarray, n: int, min_size: int) -> list[int]:
    """Return block boundaries from layer boundaries ``cuts``: a block ends at the first cut after ``min_size`` states."""
    kept = [0]
    for b in cuts.tolist():  # one iteration per rank layer, not per state
        if b - kept[-1] >= min_size:
            kept.append(b)
    if n - kept[-1] < min_size and len(kept) > 1:
        kept.pop()  # a small last block joins the one before
    kept.append(n)
    return kept


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Return the concatenation of ``arange(start, start + length)`` over all pairs."""
    total = int(lengths.sum())
    shift = np.repeat(starts - (np.cumsum(lengths) - lengths), lengths)
    return np.arange(total, dtype=np.int64) + shift
