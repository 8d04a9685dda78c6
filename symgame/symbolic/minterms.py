"""Numpy arrays to decision diagrams and back, one level at a time (docs/symbolic.md).

The array algorithms under `symgame.symbolic.encoding.Encoding`'s conversions; they
implement no section of docs/semantics.md, only the data movement between the world's
tables and the diagrams:

* `unique_rows` and `build_bottom_up`: the BDD (ADD) of a set of tuples given as a 0/1
  bit matrix, bottom-up one level at a time (numpy per level, one CUDD call per created
  node, never a Python step per tuple);
* `add_table`, `bdd_table` and `enumerate_top_down`: every non-zero path of a diagram,
  top-down one level at a time over a node table (numpy per level), as packed integer
  keys, which `Minterms.decode` turns back into integers.

The tables assume that variable index order is level order (the encoding's managers never
reorder).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from symgame.symbolic.add import ADD
from symgame.symbolic.dd_adapter import CONST_INDEX, bdd_nodes, walk_nodes
from symgame.symbolic.variables import EncodingError



class Decoder(Protocol):
    """What `Minterms` needs of its encoding (`symgame.symbolic.encoding.Encoding` is one):
    typed structurally so that this lower layer does not import the encoding above it."""

    def decode(self, ref: str, keys: np.ndarray, group: Sequence[str]) -> np.ndarray:
        """Return the values of variable ``ref`` in the packed ``keys`` of ``group``."""
        ...

__all__ = [
    "Minterms",
    "NodeTable",
    "add_table",
    "bdd_table",
    "build_bottom_up",
    "enumerate_top_down",
    "unique_rows",
]


@dataclass(eq=False)
class Minterms:
    """Assignments listed by `Encoding.enumerate`: one int64 key per group and row."""

    enc: Decoder
    groups: list[tuple[str, ...]]
    keys: list[np.ndarray]
    values: np.ndarray
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.values.size)

    def key(self, group_index: int) -> np.ndarray:
        """Return the keys of group ``group_index``."""
        return self.keys[group_index]

    def decode(self, ref: str) -> np.ndarray:
        """Return the integer values of variable ``ref`` per row."""
        if ref not in self._cache:
            for g, k in zip(self.groups, self.keys):
                if ref in g:
                    self._cache[ref] = self.enc.decode(ref, k, g)
                    break
            else:
                raise EncodingError(f"variable {ref!r} is in none of the groups {self.groups}")
        return self._cache[ref]


# -- arrays -> diagrams --------------------------------------------------------


def unique_rows(matrix: np.ndarray, return_inverse: bool = False):
    """Return the distinct rows of a 0/1 matrix, sorted lexicographically (column 0 first)."""
    n, k = matrix.shape
    if k == 0:
        uniq = matrix[:1]
        return (uniq, np.zeros(n, dtype=np.int64)) if return_inverse else uniq
    packed = np.packbits(matrix, axis=1)  # column 0 is the most significant bit of byte 0
    width = packed.shape[1]
    pad = (-width) % 8
    if pad:
        packed = np.concatenate([packed, np.zeros((n, pad), np.uint8)], axis=1)
    words = packed.view(">u8")  # big-endian words: numeric order == lexicographic order
    order = np.lexsort(words.T[::-1])
    w_sorted = words[order]
    change = np.ones(n, dtype=bool)
    if n > 1:
        change[1:] = np.any(w_sorted[1:] != w_sorted[:-1], axis=1)
    uniq = matrix[order[change]]
    if not return_inverse:
        return uniq
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.cumsum(change) - 1
    return uniq, inverse


def build_bottom_up(bits: list[int], matrix: np.ndarray, leaf_ids: np.ndarray,
                     leaves: list[Any], make_node) -> Any:
    """Return the diagram of distinct sorted rows ``matrix`` (columns = ``bits``, top first).

    Row ``r`` leads to leaf ``leaves[leaf_ids[r]]``; ``leaves[0]`` is the false/zero leaf.
    Groups of rows sharing a prefix are contiguous; going up one level, the two groups that
    differ only in that level's bit become one node ``make_node(bit, lo, hi)``, created once
    per distinct ``(lo, hi)`` (node ids stay canonical, so equal ids mean equal functions).
    """
    n, k = matrix.shape
    nodes: list[Any] = list(leaves)
    if k == 0:
        return nodes[int(leaf_ids[0])]
    if n > 1:
        diff = matrix[1:] != matrix[:-1]
        first_diff = np.concatenate([[-1], np.argmax(diff, axis=1)])  # row 0 starts every group
    else:
        first_diff = np.array([-1])
    # groups of prefix length L start where first_diff < L
    starts = np.arange(n)  # length k: every row is its own group
    ids = np.asarray(leaf_ids, dtype=np.int64)
    for level in range(k - 1, -1, -1):
        parent_starts = np.flatnonzero(first_diff < level)
        parent = np.searchsorted(parent_starts, starts, side="right") - 1
        bit = matrix[starts, level].astype(bool)
        lo = np.zeros(parent_starts.size, dtype=np.int64)
        hi = np.zeros(parent_starts.size, dtype=np.int64)
        lo[parent[~bit]] = ids[~bit]
        hi[parent[bit]] = ids[bit]
        new_ids = lo.copy()
        split = lo != hi
        if split.any():
            width = len(nodes)
            codes, inverse = np.unique(lo[split] * width + hi[split], return_inverse=True)
            base = len(nodes)
            b = bits[level]
            for code in codes.tolist():
                lo_id, hi_id = divmod(code, width)
                nodes.append(make_node(b, nodes[lo_id], nodes[hi_id]))
            new_ids[split] = base + inverse.reshape(-1)
        starts, ids = parent_starts, new_ids
    return nodes[int(ids[0])]


# -- diagrams -> arrays --------------------------------------------------------


@dataclass(frozen=True, eq=False)
class NodeTable:
    """A decision diagram as arrays over *signed states* ``2 * node + parity``.

    For an ADD the parity is always 0. For a BDD (complemented else-edges, CUDD style) the
    state ``2 * node + 1`` is the complement of the node's function. ``then``/``else_`` are
    the successor states, ``zero`` marks states denoting the constant 0/false, ``value``
    the constant of leaf states.
    """

    index: np.ndarray
    then: np.ndarray
    else_: np.ndarray
    zero: np.ndarray
    value: np.ndarray
    root: int


def add_table(f: ADD) -> NodeTable:
    """Return the table of ADD ``f`` (`symgame.symbolic.dd_adapter.walk_nodes`: one Python step per node)."""
    walk = walk_nodes(f.node)
    idx = np.repeat(np.array(walk.index, dtype=np.int64), 2)
    t = 2 * np.repeat(np.array(walk.then, dtype=np.int64), 2)
    e = 2 * np.repeat(np.array(walk.else_, dtype=np.int64), 2)
    val = np.repeat(np.array(walk.leaf, dtype=np.float64), 2)
    zero = (idx == CONST_INDEX) & (val == 0.0)
    return NodeTable(idx, t, e, zero, val, 0)


def bdd_table(u: Any) -> NodeTable:
    """Return the table of dd BDD ``u`` over signed states (see `NodeTable`)."""
    nodes = bdd_nodes(u)
    index, then_, else_, neg, root_neg = nodes.index, nodes.then, nodes.else_, nodes.neg, nodes.root_neg
    n = len(index)
    idx = np.repeat(np.array(index, dtype=np.int64), 2)
    parity = np.tile(np.array([0, 1], dtype=np.int64), n)
    t = 2 * np.repeat(np.array(then_, dtype=np.int64), 2) + parity
    e = 2 * np.repeat(np.array(else_, dtype=np.int64), 2) + (parity ^ np.repeat(np.array(neg, dtype=np.int64), 2))
    const = idx == CONST_INDEX
    zero = const & (parity == 1)  # the only constant node is TRUE; its complement is FALSE
    val = np.where(const & (parity == 0), 1.0, 0.0)
    return NodeTable(idx, t, e, zero, val, int(root_neg))


def enumerate_top_down(table: NodeTable, levels: list[int], owner: dict[int, tuple[int, int]],
                        n_groups: int, fixed: Mapping[int, bool] | None = None) -> tuple[list[np.ndarray], np.ndarray]:
    """Return the keys per group and the values of every non-zero path of a diagram.

    Paths are expanded level by level over ``levels`` (sorted variable indices): a path
    whose state tests this level's variable splits into its non-zero children; a path whose
    state lies lower (the variable is a don't-care) is duplicated. A variable in ``fixed``
    (index -> value) is not split: only the paths with that value are followed, so the
    result is that of the diagram times the cube of ``fixed`` (one chunk of the minterms,
    listed from the same node table as the others).
    """
    index, then_, else_, is_zero = table.index, table.then, table.else_, table.zero
    node = np.zeros(0 if is_zero[table.root] else 1, dtype=np.int64) + table.root
    keys = [np.zeros(node.size, dtype=np.int64) for _ in range(n_groups)]
    fixed = fixed or {}
    for var in levels:
        g, shift = owner[var]
        here = index[node] == var
        if var in fixed:
            if here.any():
                child = np.where(here, then_[node] if fixed[var] else else_[node], node)
                keep = ~is_zero[child]
                node, keys = child[keep], [k[keep] for k in keys]
            if fixed[var]:
                keys[g] |= np.int64(1) << shift
            continue
        if here.all():
            hi, lo = then_[node], else_[node]
            lo_keep = ~is_zero[lo]
            hi_keep = ~is_zero[hi]
            new_node = np.concatenate([lo[lo_keep], hi[hi_keep]])
            new_keys = [np.concatenate([k[lo_keep], k[hi_keep]]) for k in keys]
            n_lo = int(lo_keep.sum())
        else:
            skip = ~here
            hi, lo = then_[node[here]], else_[node[here]]
            lo_keep = ~is_zero[lo]
            hi_keep = ~is_zero[hi]
            skip_nodes = node[skip]
            new_node = np.concatenate([lo[lo_keep], skip_nodes, hi[hi_keep], skip_nodes])
            new_keys = [np.concatenate([k[here][lo_keep], k[skip], k[here][hi_keep], k[skip]]) for k in keys]
            n_lo = int(lo_keep.sum()) + skip_nodes.size
        new_keys[g][n_lo:] |= np.int64(1) << shift
        node, keys = new_node, new_keys
    return keys, table.value[node]
