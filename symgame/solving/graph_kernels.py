"""Compiled graph searches of the game solver: attractor layers and strongly connected components.

docs/semantics.md section 3 (the objective ``P [ !bad U goal ]``) and the precomputation of
`symgame.solving.qualitative` (value-0 and value-1 states, attractor ranks) and of the
end-component decomposition of `symgame.solving.interval`. The numpy versions there work
layer by layer (a Python loop over layers, numpy inside); at SC1 100 x 100 their sorts,
gathers and scratch arrays per layer were a third of the game's solve
(docs/performance.md). Here each search is one compiled loop over int32 predecessor or
successor lists:

* `attractor_layers` -- the BFS layers of ``mu X. target | pre(X)`` of a game (existential
  states need one allowed choice into ``X``, universal states all their choices): exactly
  the ranks of `symgame.solving.qualitative.attractor`, since a FIFO queue visits the states
  in the order of their layers, a choice is marked when its first (lowest-layer) successor
  is taken from the queue, and a universal state joins one layer after the last of its
  choices was marked;
* `strong_components` -- the strongly connected components of a graph in CSR form
  (Tarjan's algorithm with an explicit stack), replacing scipy's ``connected_components``,
  which converts its input to a float64 CSR copy (the memory peak of the game's solve).
  Component numbers differ from scipy's, the partition is the same, and the callers only
  compare labels for equality.

numba is optional (the ``fast`` extra): `AVAILABLE` is False without it and the callers
keep the numpy versions, with the same results.
"""

from __future__ import annotations

import numpy as np

# one switch for every compiled kernel: numba is optional (the `fast` extra); without it the
# numpy searches run
from symgame.solving.chain_kernels import AVAILABLE, _jit

__all__ = ["AVAILABLE", "attractor_layers", "strong_components"]


@_jit
def attractor_layers(row_start, owner, existential, pred_indptr, pred_indices, target, can_join,
                     usable, rank):  # pragma: no cover - compiled
    """Fill ``rank`` (int64, size n) with the layer of every state in ``mu X. target | pre(X)``, -1 outside.

    ``owner[c]`` is the state of choice ``c``; ``pred_indices[pred_indptr[s]:pred_indptr[s + 1]]``
    the choices with a successor ``s``. An ``existential`` state joins when one of its
    ``usable`` choices has a successor in ``X``, a universal one when every choice has;
    only states with ``can_join`` (changed in place) join. Target states have layer 0.
    """
    n = target.size
    queue = np.empty(n, dtype=np.int64)
    hits = np.zeros(n, dtype=np.int64)
    hit = np.zeros(owner.size, dtype=np.bool_)
    tail = 0
    for s in range(n):
        rank[s] = -1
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
            c = pred_indices[j]
            if hit[c]:
                continue
            hit[c] = True
            o = owner[c]
            if existential[o]:
                if not usable[c] or not can_join[o]:
                    continue
            else:
                hits[o] += 1
                if hits[o] != row_start[o + 1] - row_start[o] or not can_join[o]:
                    continue
            rank[o] = r
            can_join[o] = False
            queue[tail] = o
            tail += 1


@_jit
def strong_components(indptr, indices, label):  # pragma: no cover - compiled
    """Fill ``label`` (size n) with a component number per node of the CSR graph; return their count.

    Tarjan's algorithm, iterative: ``frame``/``cursor`` hold the depth-first path and the
    next edge of each node on it, ``stack`` the nodes not yet assigned to a component.
    """
    n = label.size
    index = np.full(n, -1, dtype=np.int64)
    low = np.empty(n, dtype=np.int64)
    on_stack = np.zeros(n, dtype=np.bool_)
    stack = np.empty(n, dtype=np.int64)
    frame = np.empty(n, dtype=np.int64)
    cursor = np.empty(n, dtype=np.int64)
    counter = 0
    top = 0
    count = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        index[root] = counter
        low[root] = counter
        counter += 1
        stack[top] = root
        top += 1
        on_stack[root] = True
        frame[0] = root
        cursor[0] = indptr[root]
        depth = 1
        while depth > 0:
            v = frame[depth - 1]
            e = cursor[depth - 1]
            if e < indptr[v + 1]:
                cursor[depth - 1] = e + 1
                w = indices[e]
                if index[w] < 0:
                    index[w] = counter
                    low[w] = counter
                    counter += 1
                    stack[top] = w
                    top += 1
                    on_stack[w] = True
                    frame[depth] = w
                    cursor[depth] = indptr[w]
                    depth += 1
                elif on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
                continue
            depth -= 1
            if low[v] == index[v]:
                while True:
                    top -= 1
                    w = stack[top]
                    on_stack[w] = False
                    label[w] = count
                    if w == v:
                        break
                count += 1
            if depth > 0:
                u = frame[depth - 1]
                if low[v] < low[u]:
                    low[u] = low[v]
    return count
