"""Walks over an ADD's nodes and leaves, and dense value tables in and out.

Part of the typed ADD layer over CUDD (docs/add_layer.md); it implements no section of
docs/semantics.md. These are the ADD layer's only Python loops over nodes, each
O(DAG size) (or O(2^k) numpy work for a dense table over k variables), never
O(minterms): `AddTables.leaf_values` reads the leaves through the one node walk of
`symgame.symbolic.dd_adapter` (`walk_nodes`), `AddTables.to_dense` and
`ManagerTables.from_dense` convert value tables level by level.
`symgame.symbolic.add.ADD` and `AddManager` inherit them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from symgame.symbolic.add_errors import AddArgumentError, check_indices
from symgame.symbolic.dd_adapter import CONST_INDEX, walk_nodes

__all__ = ["AddTables", "ManagerTables"]


class ManagerTables:
    """`symgame.symbolic.add.AddManager`'s construction of an ADD from a dense table (a mixin)."""

    def from_dense(self, values: npt.ArrayLike, var_indices: Sequence[int]) -> Any:
        """Return the ADD whose value table over `var_indices` is `values`.

        `values` has shape (2,) * k; axis j is variable `var_indices[j]`, and
        index 0 on it means that variable is false.  Built bottom-up one level
        at a time with numpy: O(2^k) array work plus one CUDD call per node.
        """
        indices = check_indices(var_indices)
        arr = np.asarray(values, dtype=float)
        k = len(indices)
        if arr.shape != (2,) * k:
            raise AddArgumentError(
                f"values must have shape {(2,) * k} for {k} variables, got {arr.shape}"
            )
        if np.isnan(arr).any():
            raise AddArgumentError("ADD values must not be NaN")
        if k == 0:
            return self.constant(float(arr))
        self.ensure_vars(max(indices) + 1)
        order = sorted(range(k), key=lambda j: self.level_of(indices[j]))
        flat = np.transpose(arr, order).reshape(-1)  # last axis = bottom level
        leaf_values, ids = np.unique(flat, return_inverse=True)
        # `owned` holds every intermediate node as an ADD, so that CUDD's
        # garbage collector (which may run inside any call) cannot free it.
        owned: list[Any] = [self.constant(float(v)) for v in leaf_values]
        ids = ids.astype(np.int64)
        for axis in reversed(order):
            lo, hi = ids[0::2], ids[1::2]
            split = lo != hi
            new_ids = lo.copy()
            if split.any():
                width = len(owned)  # every id is < width: pack (lo, hi) in one int
                codes, inverse = np.unique(lo[split] * width + hi[split], return_inverse=True)
                x = self.var(indices[axis])
                base = len(owned)
                for code in codes.tolist():
                    lo_id, hi_id = divmod(code, width)
                    owned.append(x.ite(owned[hi_id], owned[lo_id]))
                new_ids[split] = base + inverse.reshape(-1)
            ids = new_ids
        return owned[int(ids[0])]


class AddTables:
    """`symgame.symbolic.add.ADD`'s leaf walks and dense value table (a mixin).

    ``_mgr`` is the ADD's manager and ``_node`` its referenced CUDD node.
    """

    __slots__ = ()
    _mgr: Any
    _node: int

    def leaf_values(self) -> list[float]:
        """Return the sorted distinct values of f (one walk over its nodes, O(DAG size))."""
        self._mgr.ptr  # raises if closed
        walk = walk_nodes(self._node)
        return sorted(v for i, v in zip(walk.index, walk.leaf) if i == CONST_INDEX)

    def max_value(self) -> float:
        """Return max over all assignments of f."""
        return self.max_abstract(self.support()).value

    def min_value(self) -> float:
        """Return min over all assignments of f."""
        return self.min_abstract(self.support()).value

    def to_dense(self, var_indices: Sequence[int]) -> np.ndarray:
        """Return the value table of f over `var_indices`, shape (2,) * k.

        Axis j is variable var_indices[j] (index 0 = false); the support of f
        must lie within var_indices.  O(2^k) numpy work, top-down by level.
        """
        mgr = self._mgr
        lib = mgr._lib
        indices = check_indices(var_indices)
        outside = [i for i in self.support() if i not in set(indices)]
        if outside:
            raise AddArgumentError(
                f"f depends on variables {outside} outside var_indices {indices}"
            )
        k = len(indices)
        order = sorted(range(k), key=lambda j: mgr.level_of(indices[j]))
        current = np.array([self._node], dtype=np.uint64)
        for axis in order:
            var = indices[axis]
            nodes, inverse = np.unique(current, return_inverse=True)
            lo = np.empty_like(nodes)
            hi = np.empty_like(nodes)
            for pos, node in enumerate(nodes.tolist()):
                if not lib.Cudd_IsConstant(node) and lib.Cudd_NodeReadIndex(node) == var:
                    lo[pos], hi[pos] = lib.Cudd_E(node), lib.Cudd_T(node)
                else:
                    lo[pos] = hi[pos] = node
            inverse = inverse.reshape(-1)
            current = np.stack([lo[inverse], hi[inverse]], axis=1).reshape(-1)
        nodes, inverse = np.unique(current, return_inverse=True)
        values = np.array([lib.Cudd_V(n) for n in nodes.tolist()], dtype=float)
        table = values[inverse.reshape(-1)].reshape((2,) * k)
        # axes of `table` are in level order; put them back in var_indices order
        return np.transpose(table, np.argsort(order)) if k else table.reshape(())
