"""Compiled kernels of the Markov-chain solver: graph search and in-place block Gauss-Seidel.

docs/semantics.md section 8 (the lifted chain's ``P [ !collision U goal ]``) and section 3
(the objective); the iteration is the interval iteration of `symgame.solving.interval` for
a chain, run by `symgame.solving.markov.certify_chain`. Instead of the numpy kernel's
choice graph, operator copy and per-block copies with a constant column, they keep one
copy of the undecided rows, renumbered in attractor order, and one value vector per
iterate, updated in place:

* `count_predecessors`, `fill_predecessors` -- the predecessor lists of the entries with
  positive probability (the only graph the qualitative analysis needs), freed after it;
* `backward_layers` -- the BFS layers of ``mu X. target | pre(X)`` (the ranks of
  `symgame.solving.qualitative.attractor` for a chain); `sort_by_rank` orders the
  undecided states by them;
* `count_local`, `fill_local` -- the undecided rows in that order with local column
  numbers and the constant ``b`` per row. Stored in the order they are swept, the rows are
  read sequentially: sweeping the chain's own rows through the order permutation was
  measured 10 times slower on SC1 100 x 100 (a cache miss per row);
* `sweep` -- one block Gauss-Seidel sweep over the undecided states in attractor order.
  Inside a block the update is a Jacobi step (new values go to a scratch buffer and are
  written back when the block is done), across blocks it is Gauss-Seidel: exactly the
  iteration of `symgame.solving.bellman.Block`, with every row summed in the same order
  (its entries into undecided states in storage order, then the probability of moving
  into a value-1 state, itself summed in storage order), so every iterate is the same
  double as the numpy kernel's.

Every kernel that reads probabilities takes ``(data, table)``: float64 ``data`` with
``table`` None, or the ``uint16`` codes of a `symgame.solving.markov.CodedChain` with its
table of distinct values (`_prob`; numba compiles each case apart). A code decodes to the
exact double, so both give the same iterates; the copy of the undecided rows keeps codes.

The kernels are compiled by numba on first use (``cache=True`` keeps the machine code in
``__pycache__``); `AVAILABLE` is False when numba cannot be imported, and the callers then
use the numpy kernel of `symgame.solving.bellman` (the same doubles, more memory).
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # numba is optional (the `fast` extra): the numpy blocks then solve chains
    numba = None

AVAILABLE = numba is not None
"""Whether the compiled kernels can be used."""

ZERO, ONE, UNDECIDED = 0, 1, 2
"""The kind of a state (`sweep`): value 0, value 1, or still to be computed."""

__all__ = ["AVAILABLE", "ONE", "UNDECIDED", "ZERO", "backward_layers", "count_local", "count_predecessors",
           "fill_local", "fill_predecessors", "jacobi_residual", "sort_by_rank", "sweep"]


def _prob(data, table, j):
    """Return the probability of entry ``j``: ``data[j]``, or ``table[data[j]]`` when ``data`` holds codes.

    ``table`` is None for float64 ``data``; numba compiles each kernel once per case
    (`_prob_overload`), so the test costs nothing per entry.
    """
    return data[j] if table is None else table[data[j]]


if AVAILABLE:
    from numba.extending import overload

    @overload(_prob, inline="always")
    def _prob_overload(data, table, j):  # pragma: no cover - compiled
        if isinstance(table, numba.types.NoneType):
            return lambda data, table, j: data[j]
        return lambda data, table, j: table[data[j]]


def _jit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


def _inline(fn):
    # inlined into its callers: a call with array arguments costs reference counting per row
    return numba.njit(inline="always")(fn) if AVAILABLE else fn


@_jit
def count_predecessors(indptr, indices, data, table, counts):  # pragma: no cover - compiled
    """Fill ``counts`` (size n + 1, zeros) with the start of every state's predecessor list among
    the entries of positive probability; return the first row without such an entry (-1: none).
    ``table``: the values of coded ``data`` (`_prob`), None for float64 ``data``."""
    n = counts.size - 1
    empty_row = -1
    for i in range(n):
        has = False
        for j in range(indptr[i], indptr[i + 1]):
            if _prob(data, table, j) > 0.0:
                counts[indices[j] + 1] += 1
                has = True
        if not has and empty_row < 0:
            empty_row = i
    for i in range(n):
        counts[i + 1] += counts[i]
    return empty_row


@_jit
def fill_predecessors(indptr, indices, data, table, pred_indptr, pred):  # pragma: no cover - compiled
    """Fill ``pred`` (size ``pred_indptr[-1]``) with every state's predecessors, in ascending order."""
    n = pred_indptr.size - 1
    fill = pred_indptr[:-1].copy()
    for i in range(n):
        for j in range(indptr[i], indptr[i + 1]):
            if _prob(data, table, j) > 0.0:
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


@_jit
def count_local(indptr, indices, kind, order, local_indptr):  # pragma: no cover - compiled
    """Fill ``local_indptr`` (size len(order) + 1, zeros) with the row starts of the undecided
    states ``order`` restricted to their entries into undecided states."""
    for k in range(order.size):
        s = order[k]
        c = 0
        for j in range(indptr[s], indptr[s + 1]):
            if kind[indices[j]] == 2:
                c += 1
        local_indptr[k + 1] = local_indptr[k] + c


@_jit
def fill_local(indptr, indices, data, table, kind, order, local_of, local_indptr, local_indices, local_data,
               constant):  # pragma: no cover - compiled
    """Fill the rows of ``order`` in local numbering (``local_of``: position of a state in ``order``),
    keeping the entries into undecided states in storage order; ``constant`` gets each row's
    probability of moving into a value-1 state, summed in storage order (`BellmanSystem.build`).
    ``local_data`` gets ``data`` itself: codes stay codes of ``table`` (`_prob`)."""
    for k in range(order.size):
        s = order[k]
        at = local_indptr[k]
        one = 0.0
        for j in range(indptr[s], indptr[s + 1]):
            c = indices[j]
            kc = kind[c]
            if kc == 2:
                local_indices[at] = local_of[c]
                local_data[at] = data[j]
                at += 1
            elif kc == 1:
                one += _prob(data, table, j)
        constant[k] = one


@_inline
def _row(indptr, indices, data, table, constant, x, r):  # pragma: no cover - compiled
    """Return ``P x + b`` of local row ``r``: its entries in order, then ``b``."""
    acc = 0.0
    for j in range(indptr[r], indptr[r + 1]):
        acc += _prob(data, table, j) * x[indices[j]]
    return acc + constant[r]


@_jit
def sweep(indptr, indices, data, table, constant, bounds, x, buf, best, first_block):  # pragma: no cover - compiled
    """Run one block Gauss-Seidel sweep of the local rows from block ``first_block``, in place in ``x``.

    Block ``k`` holds the local states ``bounds[k]:bounds[k + 1]``; its new values go to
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
            buf[k] = _row(indptr, indices, data, table, constant, x, lo + k)
        if watch_rise:
            for k in range(m):
                if buf[k] > x[lo + k]:
                    return b
        if best.size:
            for k in range(m):
                v = buf[k]
                x[lo + k] = v
                if v < best[lo + k]:
                    best[lo + k] = v
        else:
            for k in range(m):
                x[lo + k] = buf[k]
    return -1


@_jit
def jacobi_residual(indptr, indices, data, table, constant, x):  # pragma: no cover - compiled
    """Return ``max |(P x + b) - x|`` over the local rows (one Jacobi evaluation)."""
    worst = 0.0
    for r in range(x.size):
        d = abs(_row(indptr, indices, data, table, constant, x, r) - x[r])
        if d > worst:
            worst = d
    return worst
