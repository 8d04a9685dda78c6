"""Cell-level tables derived from the visibility relation, shared by both engines.

docs/semantics.md sections 4 and 6: everything the abstract game needs to know about which
cells a mover hidden from R may occupy, precomputed once per scenario over cells (not over
states) with sparse matrix operations. "R's cell" below is R's *view row* (`World.view_of`):
its cell with ``fov 360``, its pose with a smaller field of view (docs/semantics.md 10.3).

* ``visible(p, c)`` for arbitrary arrays of (view row, cell) pairs;
* for every step of R from view row ``p`` to view row ``q`` (`World.view_steps`: forward
  steps, and with ``fov < 360`` turns too, docs/semantics.md section 10.3), the cells that
  become visible (``vis(q) \\ vis(p)``) and whether some cell stays hidden
  (``inv(p) & inv(q)`` non-empty);
* for every view row ``p`` the *boundary* of its invisible area: hidden cells with at least one
  visible neighbour, the only hidden cells from which a mover can appear in one move;
* for every view row ``p`` the list ``vis(p)`` of visible cells (CSR);
* (on request, `invisible_components`) the connected components of every invisible area and
  how they map onto each other along R's forward steps, for the component refinement of
  docs/semantics.md section 7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from symgame.bitmaps import BitRank
from symgame.world import World

_CHUNK_PAIRS = 1 << 22
"""Dense ``(rows, F)`` work arrays are processed in chunks of about this many entries."""


@dataclass(frozen=True, eq=False)
class CellTables:
    """Visibility-derived tables over free cells (indices of ``world.grid``)."""

    n_cells: int
    visible_keys: np.ndarray
    """Sorted ``p * F + c`` for every visible pair (view row p, mover cell c)."""
    n_visible: np.ndarray
    """``|vis(p)|`` per view row p."""
    edge_ptr: np.ndarray
    """CSR pointer over R's steps (`World.view_steps`; with ``fov 360`` the forward edges
    ``e = p * 4 + d``): newly visible cells of the step."""
    edge_cells: np.ndarray
    boundary_ptr: np.ndarray
    """CSR pointer over view rows: the boundary cells of the invisible area."""
    boundary_cells: np.ndarray
    visible_ptr: np.ndarray
    """CSR pointer over view rows: ``visible_cells[visible_ptr[p]:visible_ptr[p+1]]`` is ``vis(p)``."""
    visible_cells: np.ndarray
    visible_bits: np.ndarray | None = None
    """Bit ``p * F + c`` of these uint64 words is set iff ``(p, c)`` is visible (None for huge ``F``)."""

    def visible(self, p: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Return whether mover cell ``c`` is visible from view row ``p`` (elementwise)."""
        q = np.asarray(p, dtype=np.int64) * self.n_cells + np.asarray(c, dtype=np.int64)
        if self.visible_bits is not None:
            # one word per pair instead of a binary search through all visible pairs
            return BitRank.test(self.visible_bits, q)
        pos = np.searchsorted(self.visible_keys, q)
        pos = np.minimum(pos, self.visible_keys.size - 1)
        return self.visible_keys[pos] == q

    def n_invisible(self, p: np.ndarray) -> np.ndarray:
        """Return ``|inv(p)|``, the number of free cells hidden from view row ``p``."""
        return self.n_cells - self.n_visible[p]


def cell_tables(world: World) -> CellTables:
    """Return the cell-level tables of ``world`` (rows: view rows, `World.view_of`)."""
    F = world.grid.n_free
    V = world.n_views
    vis = sp.csr_array(world.visible, dtype=bool)
    vis.sum_duplicates()
    rows = np.repeat(np.arange(V, dtype=np.int64), np.diff(vis.indptr))
    visible_keys = np.sort(rows * F + vis.indices.astype(np.int64))
    n_visible = np.diff(vis.indptr).astype(np.int64)

    # R's steps e (forward steps e = p*4 + d with fov 360) from view row src to dst; rows of
    # absent (disabled) edges stay empty.
    src, dst = world.view_steps()
    E = src.size
    ok = dst >= 0
    sel_q = sp.csr_array((np.ones(int(ok.sum())), (np.flatnonzero(ok), dst[ok])), shape=(E, V))
    sel_p = sp.csr_array((np.ones(int(ok.sum())), (np.flatnonzero(ok), src[ok])), shape=(E, V))
    vis_f = vis.astype(np.float64)
    vq = (sel_q @ vis_f).astype(bool)  # vis(q) per edge
    vp = (sel_p @ vis_f).astype(bool)  # vis(p) per edge
    both = vq.multiply(vp).astype(bool)
    new = (vq.astype(np.int8) - both.astype(np.int8)).astype(bool)  # vis(q) \ vis(p)
    new = sp.csr_array(new)
    new.eliminate_zeros()
    new.sort_indices()

    # Boundary of the invisible area: hidden cells b with a visible 4-neighbour.
    adj_rows = np.repeat(np.arange(F, dtype=np.int64), world.mover.moves.shape[1])
    adj_cols = world.mover.moves.reshape(-1)  # a hidden VC reaches the view by one of its moves
    has = adj_cols >= 0
    adjacency = sp.csr_array((np.ones(int(has.sum())), (adj_rows[has], adj_cols[has])), shape=(F, F))
    near = sp.csr_array((vis_f @ adjacency).astype(bool))  # some neighbour of b is visible from p
    bnd = sp.csr_array((near.astype(np.int8) - near.multiply(vis).astype(np.int8)).astype(bool))
    bnd.eliminate_zeros()
    bnd.sort_indices()
    return CellTables(
        n_cells=F,
        visible_keys=visible_keys,
        n_visible=n_visible,
        edge_ptr=new.indptr.astype(np.int64),
        edge_cells=new.indices.astype(np.int64),
        boundary_ptr=bnd.indptr.astype(np.int64),
        boundary_cells=bnd.indices.astype(np.int64),
        visible_ptr=np.searchsorted(visible_keys, np.arange(V + 1, dtype=np.int64) * F).astype(np.int64),
        visible_cells=visible_keys % F if F else visible_keys,
        visible_bits=BitRank.words_of_sorted(visible_keys, V * F) if V * F <= _BITS_LIMIT else None,
    )


_BITS_LIMIT = 1 << 33
"""Largest ``V * F`` for which `CellTables.visible_bits` is kept (1 GB of bits)."""


def expand_csr(ptr: np.ndarray, values: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(row_pos, value)`` listing ``values[ptr[r]:ptr[r+1]]`` for every ``r`` in ``rows``.

    ``row_pos`` is the position in ``rows`` each value belongs to (vectorised CSR gather).
    """
    rows = np.asarray(rows, dtype=np.int64)
    starts = ptr[rows]
    counts = ptr[rows + 1] - starts
    row_pos = np.repeat(np.arange(rows.size, dtype=np.int64), counts)
    total = int(counts.sum())
    if total == 0:
        return row_pos, np.zeros(0, dtype=values.dtype)
    # position within each row's slice
    first = np.cumsum(counts) - counts
    within = np.arange(total, dtype=np.int64) - np.repeat(first, counts)
    return row_pos, values[np.repeat(starts, counts) + within]


@dataclass(frozen=True, eq=False)
class ComponentTables:
    """Connected components of every invisible area (docs/semantics.md section 7, component history).

    For R in view row ``p`` (`World.view_of`: R's cell with ``fov 360``) the free cells hidden
    from ``p`` split into 4-connected components, numbered ``0 .. n_components[p] - 1`` in the
    order of their first cell (row-major cell numbering). Edges are R's steps as in
    `CellTables` (`World.view_steps`; the forward edges ``e = p * 4 + d`` with ``fov 360``).
    """

    labels: np.ndarray
    """``(V, F)``: ``labels[p, c]`` is the component of ``c`` in ``inv(p)``, -1 when ``c`` is visible."""
    n_components: np.ndarray
    """Components per view row."""
    sizes: np.ndarray
    """``(V, K)`` cells per component (``K = n_components.max()``), 0 past ``n_components[p]``."""
    transfer: np.ndarray
    """``(E, K)`` int64 bitmasks: for the step ``e`` from ``p`` to ``q`` and component ``a`` of
    ``p``, the components of ``q`` holding a cell of ``a`` that is hidden from ``q`` too."""

    @property
    def max_components(self) -> int:
        """Return the largest number of components of one invisible area."""
        return int(self.n_components.max(initial=0))


def invisible_components(world: World, tables: CellTables, max_components: int = 62) -> ComponentTables:
    """Return the component labelling of every invisible area and its transfer along R's steps.

    One connected-components call per chunk of R cells over the graph of (R cell, hidden
    cell) pairs, so there is a loop over chunks but not over cells. Raises ``ValueError``
    when an invisible area has more than ``max_components`` components (the transfer
    bitmasks are int64).
    """
    F = tables.n_cells
    V = world.n_views
    vis = sp.csr_array(world.visible, dtype=bool)
    dtype = np.int16 if F < 2**15 else np.int32
    labels = np.full((V, F), -1, dtype=dtype)
    n_comp = np.zeros(V, dtype=np.int64)
    rows_per_chunk = max(1, _CHUNK_PAIRS // max(F, 1))
    # undirected graph of the cells a mover can step between (either way; stays are no edges):
    # every move of every mover model is along one of these edges (docs/semantics.md 10.1)
    adj = sp.triu(world.mover.adjacency(), k=1).tocoo()
    pairs = [(adj.row.astype(np.int64), adj.col.astype(np.int64))]
    for start in range(0, V, rows_per_chunk):
        ps = np.arange(start, min(V, start + rows_per_chunk))
        k = ps.size
        inv = ~vis[ps].toarray()
        src_parts, dst_parts = [], []
        for a, b in pairs:
            r, j = np.nonzero(inv[:, a] & inv[:, b])
            src_parts.append(r * F + a[j])
            dst_parts.append(r * F + b[j])
        src = np.concatenate(src_parts)
        dst = np.concatenate(dst_parts)
        graph = sp.coo_array((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(k * F, k * F)).tocsr()
        _, lab = csgraph.connected_components(graph, directed=False)
        r, c = np.nonzero(inv)  # row-major: by R cell, then by hidden cell
        glob = lab[r * F + c]
        uniq, first = np.unique(glob, return_index=True)
        # rank the components of each R cell by their first (smallest) cell
        order = np.argsort(first)
        comp_row = r[first[order]]
        rank = np.arange(order.size) - np.searchsorted(comp_row, comp_row)
        local = np.empty(int(lab.max(initial=-1)) + 1, dtype=np.int64)
        local[uniq[order]] = rank
        labels[ps[r], c] = local[glob]
        n_comp[ps] = np.bincount(comp_row, minlength=k)
    K = int(n_comp.max(initial=0))
    if K > max_components:
        worst = int(np.argmax(n_comp))
        worst_cell = worst // 4 if world.heading_view else worst
        raise ValueError(f"the invisible area of R cell {tuple(int(v) for v in world.grid.free_cells[worst_cell])} has "
                         f"{K} connected components; the component refinement handles at most {max_components}")
    pr, pc = np.nonzero(labels >= 0)
    sizes = np.bincount(pr * max(K, 1) + labels[pr, pc].astype(np.int64), minlength=V * max(K, 1)).reshape(V, max(K, 1))[:, :K]
    step_src, step_dst = world.view_steps()
    transfer = np.zeros((step_src.size, K), dtype=np.int64)
    edges = np.flatnonzero(step_dst >= 0)
    powers = np.left_shift(np.int64(1), np.arange(K, dtype=np.int64))
    for start in range(0, edges.size, rows_per_chunk):
        e = edges[start:start + rows_per_chunk]
        a = labels[step_src[e]]
        b = labels[step_dst[e]]
        r, c = np.nonzero((a >= 0) & (b >= 0))
        present = np.zeros((e.size, K * K), dtype=bool)
        present[r, a[r, c].astype(np.int64) * K + b[r, c]] = True
        transfer[e] = present.reshape(e.size, K, K).astype(np.int64) @ powers
    return ComponentTables(labels=labels, n_components=n_comp, sizes=sizes, transfer=transfer)
