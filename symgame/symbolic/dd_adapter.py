"""Every use of dd's private interface, in one module: a dd upgrade breaks this file only.

Part of the symbolic engine's diagram layer (docs/symbolic.md, "The dd adapter"); it
implements no section of docs/semantics.md. dd 0.6.0 (`dd.cudd`) exposes BDDs as
``Function`` objects over named variables. The symbolic engine needs a few things dd
offers only through private attributes, or through facts about its memory layout:

* a variable's CUDD index and the index-to-name map (`var_index`, `var_names_by_index`;
  ``BDD._index_of_var``, ``BDD._var_with_index``), because the ADD manager of
  `symgame.symbolic.add` names variables by index;
* a renaming done as one variable swap (`swap`; ``BDD._swap``, i.e. ``Cudd_bddSwapVariables``);
* the raw ``DdNode *`` behind a ``Function`` (`node_pointer`: dd's ``int(u)`` is that
  pointer plus 2), and reading a BDD's nodes through it with the CUDD functions bound by
  `symgame.symbolic._cudd` (`bdd_nodes`, over the one node walk `walk_nodes` that ADDs
  use too), which works because dd's extension module and
  `_cudd` share one copy of CUDD.

`tests/test_dd_adapter.py` tests each of these against dd's public interface or CUDD.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from symgame.symbolic._cudd import LIB

__all__ = [
    "CONST_INDEX",
    "BddNodes",
    "NodeWalk",
    "bdd_nodes",
    "index_levels",
    "node_pointer",
    "swap",
    "var_index",
    "var_names_by_index",
    "walk_nodes",
]

CONST_INDEX = 1 << 31
"""Index given to the constant node in node tables: below every variable."""


def var_index(bdd: Any, name: str) -> int:
    """Return the CUDD index of variable ``name`` of the dd manager ``bdd``."""
    return int(bdd._index_of_var[name])


def var_names_by_index(bdd: Any) -> Mapping[int, str]:
    """Return the map from CUDD index to variable name of the dd manager ``bdd``."""
    return bdd._var_with_index


def index_levels(bdd: Any, indices: Iterable[int]) -> dict[int, int]:
    """Return the current level of each variable index in ``indices`` (dd may reorder)."""
    names = var_names_by_index(bdd)
    return {i: int(bdd.level_of_var(names[i])) for i in indices}


def swap(bdd: Any, u: Any, pairs: dict[str, str]) -> Any:
    """Return ``u`` with each variable ``k`` of ``pairs`` exchanged with ``pairs[k]`` (one CUDD swap)."""
    return bdd._swap(u, pairs)


def node_pointer(u: Any) -> int:
    """Return the ``DdNode *`` of dd BDD ``u`` as an int, complement bit (bit 0) included.

    Valid while ``u`` is alive (``u`` holds the CUDD reference).
    """
    return int(u) - 2


@dataclass(frozen=True)
class BddNodes:
    """The regular nodes of a dd BDD, numbered in breadth-first order from the root (node 0).

    ``index[i]`` is node ``i``'s variable index (`CONST_INDEX` for the constant node,
    which is TRUE); ``then[i]`` and ``else_[i]`` are the numbers of its children, and
    ``neg[i]`` is 1 when the else-edge is complemented (CUDD keeps then-edges regular).
    ``root_neg`` is 1 when the root edge is complemented.
    """

    index: list[int]
    then: list[int]
    else_: list[int]
    neg: list[int]
    root_neg: int


def bdd_nodes(u: Any) -> BddNodes:
    """Return the node table of dd BDD ``u``, read with raw CUDD calls (one Python step per node)."""
    ptr = node_pointer(u)
    walk = walk_nodes(ptr & ~1)
    return BddNodes(walk.index, walk.then, walk.else_, walk.neg, ptr & 1)


@dataclass(frozen=True)
class NodeWalk:
    """The regular nodes reachable from a raw CUDD node, numbered breadth-first (root = 0).

    ``pointer[i]`` is node ``i``'s ``DdNode *`` (complement bit cleared), ``index[i]``
    its variable index (`CONST_INDEX` for a constant node); ``then[i]`` and ``else_[i]``
    number its children (0 for a constant), ``neg[i]`` is 1 when its else-edge is
    complemented (a BDD's; an ADD's edges never are). ``leaf[i]`` is the per-node hook's
    answer for a constant node (``Cudd_V``, its value, by default) and 0.0 for the others.
    """

    pointer: list[int]
    index: list[int]
    then: list[int]
    else_: list[int]
    neg: list[int]
    leaf: list[float]


def walk_nodes(root: int, leaf: Callable[[int], float] | None = None) -> NodeWalk:
    """Return the breadth-first walk of the nodes below the regular ``DdNode *`` ``root``.

    The one walk over CUDD nodes of the symbolic engine (a BDD's node table,
    `bdd_nodes`, an ADD's path table, `symgame.symbolic.minterms.add_table`, and an
    ADD's leaves): one Python step per node, raw CUDD reads only. ``leaf`` is called
    once on each constant node (default ``Cudd_V``). The caller keeps ``root`` referenced.
    """
    lib = LIB
    read_leaf = lib.Cudd_V if leaf is None else leaf
    ids: dict[int, int] = {root: 0}
    order = [root]
    index: list[int] = []
    then_: list[int] = []
    else_: list[int] = []
    neg: list[int] = []
    values: list[float] = []
    k = 0
    while k < len(order):
        node = order[k]
        k += 1
        if lib.Cudd_IsConstant(node):
            index.append(CONST_INDEX)
            then_.append(0)
            else_.append(0)
            neg.append(0)
            values.append(read_leaf(node))
            continue
        index.append(lib.Cudd_NodeReadIndex(node))
        values.append(0.0)
        t = lib.Cudd_T(node)  # CUDD keeps then-edges regular
        e = lib.Cudd_E(node)
        for child, out in ((t, then_), (e & ~1, else_)):
            cid = ids.get(child)
            if cid is None:
                cid = ids[child] = len(order)
                order.append(child)
            out.append(cid)
        neg.append(e & 1)
    return NodeWalk(order, index, then_, else_, neg, values)
