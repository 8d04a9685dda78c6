"""Compiled kernels of the Markov-chain solver: graph search and in-place block Gauss-Seidel.

docs/semantics.md section 8 (the lifted chain's ``P [ !collision U goal ]``) and section 3
(the objective); the iteration is the interval iteration of `symgame.solving.interval` for
a chain, run by `symgame.solving.markov.certify_chain`. The kernels read the chain's own
CSR arrays (no copy restricted to the undecided states, no per-block copies with a
constant column) and keep one value vector per iterate over all states:

* `count_predecessors`, `fill_predecessors` -- the predecessor lists of the entries with positive probability
  (the only graph the qualitative analysis needs);
* `backward_layers` -- the BFS layers of ``mu X. target | pre(X)`` (the ranks of
  `symgame.solving.qualitative.attractor` for a chain);
* `sweep` -- one block Gauss-Seidel sweep over the undecided states in attractor order.
  Inside a block the update is a Jacobi step (new values go to a scratch buffer and are
  written back when the block is done), across blocks it is Gauss-Seidel: exactly the
  iteration of `symgame.solving.bellman.Block`, with every row summed in the same order
  (its entries into undecided states in storage order, then the probability of moving
  into a value-1 state, itself summed in storage order), so every iterate is the same
  double as the numpy kernel's.

The kernels are compiled by numba on first use (``cache=True`` keeps the machine code in
``__pycache__``); `AVAILABLE` is False when numba cannot be imported, and the callers then
use the numpy kernel of `symgame.solving.bellman`.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this only guards broken installs
    numba = None

AVAILABLE = numba is not None
"""Whether the compiled kernels can be used."""

ZERO, ONE, UNDECIDED = 0, 1, 2
"""The kind of a state (`sweep`): value 0, value 1, or still to be computed."""

__all__ = ["AVAILABLE", "ONE", "UNDECIDED", "ZERO", "backward_layers", "count_predecessors", "fill_predecessors",
           "jacobi_residual", "max_gap", "sort_by_rank", "sweep", "widen"]


def _jit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


def _inline(fn):
    # inlined into its callers: a call with array arguments costs reference counting per row
    return numba.njit(inline="always")(fn) if AVAILABLE else fn


@_jit
def count_predecessors(indptr, indices, data, n):  # pragma: no cover - compiled
    """Return ``(pred_indptr, empty_row)``: the start of every state's predecessor list among the
    entries of positive probability, and the first row without such an entry (-1: none)."""
    counts = np.zeros(n + 1, dtype=np.int64)
    empty_row = -1
    for i in range(n):
        has = False
        for j in range(indptr[i], indptr[i + 1]):
            if data[j] > 0.0:
                counts[indices[j] + 1] += 1
                has = True
        if not has and empty_row < 0:
            empty_row = i
    for i in range(n):
        counts[i + 1] += counts[i]
    return counts, empty_row


@_jit
def fill_predecessors(indptr, indices, data, pred_indptr, pred):  # pragma: no cover - compiled
    """Fill ``pred`` (size ``pred_indptr[-1]``) with every state's predecessors, in ascending order."""
    n = pred_indptr.size - 1
    fill = pred_indptr[:-1].copy()
    for i in range(n):
        for j in range(indptr[i], indptr[i + 1]):
            if data[j] > 0.0:
                c = indices[j]
                pred[fill[c]] = i
                fill[c] += 1


@_jit
def backward_layers(pred_indptr, pred_indices, target, blocked, queue, rank):  # pragma: no cover - compiled
    """Return the BFS layer of every state in ``mu X. target | pre(X)`` (-1 outside, int32).

    A state joins in layer ``k`` when one of its successors entered in layer ``k - 1``;
    ``blocked`` states never join (a blocked target keeps layer 0). In a chain this is
    `symgame.solving.qualitative.attractor` (its shortest distance to ``target``).
    ``queue`` (size n) is scratch; ``rank`` (size n) receives the layers.
    """
    n = target.size
    rank[:] = -1
    tail = 0
    for s in range(n):
        if target[s]:
            rank[s] = 0
            queue[tail] = s
            tail += 1
    head = 0
    while head < tail:
        s = queue[head]
        head += 1
        r = rank[s] + 1
        for j in range(pred_indptr[s], pred_indptr[s + 1]):
            q = pred_indices[j]
            if rank[q] < 0 and not blocked[q]:
                rank[q] = r
                queue[tail] = q
                tail += 1


@_jit
def sort_by_rank(rank, undecided, order):  # pragma: no cover - compiled
    """Fill ``order`` with the undecided states ordered by rank, ties by state number (a stable counting sort)."""
    top = 0
    for s in range(rank.size):
        if undecided[s] and rank[s] > top:
            top = rank[s]
    starts = np.zeros(top + 2, dtype=np.int64)
    for s in range(rank.size):
        if undecided[s]:
            starts[rank[s] + 1] += 1
    for k in range(top + 1):
        starts[k + 1] += starts[k]
    for s in range(rank.size):
        if undecided[s]:
            order[starts[rank[s]]] = s
            starts[rank[s]] += 1


@_inline
def _row(indptr, indices, data, kind, x, s):  # pragma: no cover - compiled
    """Return ``P x + b`` of state ``s``: the undecided entries in order, then ``b`` (value-1 entries in order)."""
    acc = 0.0
    one = 0.0
    for j in range(indptr[s], indptr[s + 1]):
        c = indices[j]
        k = kind[c]
        if k == 2:
            acc += data[j] * x[c]
        elif k == 1:
            one += data[j]
    return acc + one


@_jit
def sweep(indptr, indices, data, kind, order, bounds, x, buf, best, first_block):  # pragma: no cover - compiled
    """Run one block Gauss-Seidel sweep over ``order`` from block ``first_block``, in place in ``x``.

    Block ``k`` holds the states ``order[bounds[k]:bounds[k + 1]]``; its new values go to
    ``buf`` and are written back when the block is done. With ``best`` of size ``x.size``,
    ``best = min(best, new)`` too. With ``best`` empty and ``first_block >= 0`` the sweep
    watches for a state whose value would rise (an upper iterate that is not monotone): it
    stops before writing that block and returns its index, so that the caller can start
    keeping ``best`` and resume there. Returns -1 when the sweep is complete.
    """
    watch_rise = best.size == 0 and first_block >= 0
    start = max(first_block, 0)
    for b in range(start, bounds.size - 1):
        lo = bounds[b]
        m = bounds[b + 1] - lo
        # (indices counted from 0 inside the block: measured 3x faster than range(lo, hi))
        for k in range(m):
            buf[k] = _row(indptr, indices, data, kind, x, order[lo + k])
        if watch_rise:
            for k in range(m):
                if buf[k] > x[order[lo + k]]:
                    return b
        if best.size:
            for k in range(m):
                s = order[lo + k]
                v = buf[k]
                x[s] = v
                if v < best[s]:
                    best[s] = v
        else:
            for k in range(m):
                x[order[lo + k]] = buf[k]
    return -1


@_jit
def jacobi_residual(indptr, indices, data, kind, order, x):  # pragma: no cover - compiled
    """Return ``max |(P x + b) - x|`` over the undecided states ``order`` (one Jacobi evaluation)."""
    worst = 0.0
    for k in range(order.size):
        s = order[k]
        d = abs(_row(indptr, indices, data, kind, x, s) - x[s])
        if d > worst:
            worst = d
    return worst


@_jit
def max_gap(upper, lower, order):  # pragma: no cover - compiled
    """Return ``max(upper - lower)`` over the states ``order`` (0.0 for none)."""
    worst = 0.0
    for k in range(order.size):
        s = order[k]
        d = upper[s] - lower[s]
        if d > worst:
            worst = d
    return worst


@_jit
def widen(x, order, delta, low, high):  # pragma: no cover - compiled
    """Set ``x = min(max(x + delta, low), high)`` on the states ``order`` (in place)."""
    for k in range(order.size):
        s = order[k]
        v = x[s] + delta
        if v < low:
            v = low
        if v > high:
            v = high
        x[s] = v
