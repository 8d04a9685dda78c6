"""symgame.symbolic.dd_adapter: each use of dd's private interface, checked on its own.

A dd upgrade that moves one of these breaks a test here first, by name. Each test checks
the adapter against dd's public interface or against CUDD itself.
"""

from __future__ import annotations

import itertools

import dd.cudd
import numpy as np
import pytest

from symgame.symbolic._cudd import LIB
from symgame.symbolic.add import AddManager, add_to_bdd, bdd_to_add
from symgame.symbolic.dd_adapter import (
    CONST_INDEX,
    bdd_nodes,
    index_levels,
    node_pointer,
    swap,
    var_index,
    var_names_by_index,
    walk_nodes,
)


def manager(n: int, reordering: bool = False) -> tuple[dd.cudd.BDD, list[str]]:
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=reordering)
    names = [f"v{i}" for i in range(n)]
    bdd.declare(*names)
    return bdd, names


def test_var_index_is_cudds_index_of_the_variable_node():
    bdd, names = manager(5)
    for name in names:
        node = node_pointer(bdd.var(name))
        assert var_index(bdd, name) == LIB.Cudd_NodeReadIndex(node & ~1)
    assert [var_index(bdd, n) for n in names] == list(range(5))  # declaration order


def test_var_names_by_index_inverts_var_index():
    bdd, names = manager(4)
    by_index = var_names_by_index(bdd)
    assert {i: by_index[i] for i in range(4)} == {var_index(bdd, n): n for n in names}


def test_index_levels_follow_a_reordering():
    bdd, names = manager(4)
    assert index_levels(bdd, range(4)) == {0: 0, 1: 1, 2: 2, 3: 3}
    bdd.reorder({"v0": 3, "v1": 2, "v2": 1, "v3": 0})
    assert index_levels(bdd, range(4)) == {i: bdd.level_of_var(f"v{i}") for i in range(4)}
    assert index_levels(bdd, [0, 3]) == {0: 3, 3: 0}


def test_swap_exchanges_variables_as_a_substitution_does():
    bdd, names = manager(4)
    v = [bdd.var(n) for n in names]
    u = (v[0] & ~v[1]) | v[3]
    got = swap(bdd, u, {"v0": "v2", "v1": "v3"})
    # a swap is the simultaneous substitution v0 <-> v2, v1 <-> v3
    expected = bdd.let({"v0": v[2], "v2": v[0], "v1": v[3], "v3": v[1]}, u)
    assert got == expected == ((v[2] & ~v[3]) | v[1])


def test_node_pointer_is_the_cudd_node_with_its_complement_bit():
    bdd, names = manager(2)
    x = bdd.var("v0")
    p = node_pointer(x)
    assert p & 1 == 0 and not LIB.Cudd_IsConstant(p)
    assert node_pointer(~x) == p ^ 1  # complement: the same node, bit 0 set
    assert LIB.Cudd_IsConstant(node_pointer(bdd.true))
    assert node_pointer(bdd.false) == node_pointer(bdd.true) ^ 1
    assert LIB.Cudd_IsConstant(LIB.Cudd_T(p))  # v0's then-child is TRUE


def test_bdd_nodes_lists_every_node_once():
    bdd, names = manager(6)
    rng = np.random.default_rng(3)
    for _ in range(10):
        u = bdd.false
        for _ in range(6):
            cube = {n: bool(rng.integers(2)) for n in names if rng.random() < 0.6}
            u = u | bdd.cube(cube)
        if rng.random() < 0.5:
            u = ~u
        nodes = bdd_nodes(u)
        assert len(nodes.index) == u.dag_size
        root_var = u.var
        assert nodes.index[0] == (CONST_INDEX if root_var is None else var_index(bdd, root_var))
        assert nodes.root_neg == int(u.negated)
        assert all(n == CONST_INDEX or 0 <= n < 6 for n in nodes.index)
        # every child lies below its parent
        for i, idx in enumerate(nodes.index):
            if idx != CONST_INDEX:
                for child in (nodes.then[i], nodes.else_[i]):
                    assert nodes.index[child] == CONST_INDEX or nodes.index[child] > idx


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bdd_to_add_after_dd_reordered_the_bdd(seed):
    # levels differ from indices: the conversion must still visit parents before children
    bdd, names = manager(5)
    rng = np.random.default_rng(seed)
    u = bdd.false
    for _ in range(5):
        u = u | bdd.cube({n: bool(rng.integers(2)) for n in names if rng.random() < 0.7})
    order = list(rng.permutation(5))
    bdd.reorder({n: int(order[i]) for i, n in enumerate(names)})
    mgr = AddManager(5)
    f = bdd_to_add(mgr, u)
    table = f.to_dense(list(range(5)))
    for bits in itertools.product((0, 1), repeat=5):
        value = bdd.let({n: bool(b) for n, b in zip(names, bits)}, u)
        assert table[bits] == (1.0 if value == bdd.true else 0.0)
    assert add_to_bdd(f, bdd) == u
    del f
    mgr.close()


def _walk_value(walk, bits):
    """Return the leaf the walk's table reaches under variable assignment ``bits`` (ADD: no complement)."""
    i = 0
    while walk.index[i] != CONST_INDEX:
        i = walk.then[i] if bits[walk.index[i]] else walk.else_[i]
    return walk.leaf[i]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_walk_nodes_reads_every_add_node_once_with_its_leaves(seed):
    rng = np.random.default_rng(seed)
    table = rng.integers(0, 3, size=(2,) * 5).astype(float) / 2
    mgr = AddManager(5)
    f = mgr.from_dense(table, list(range(5)))
    seen: list[int] = []

    def hook(node: int) -> float:
        seen.append(node)
        return LIB.Cudd_V(node) * 10

    walk = walk_nodes(f.node, hook)
    assert len(walk.pointer) == len(set(walk.pointer)) == f.dag_size()
    assert walk.pointer[0] == f.node
    # the hook runs once per constant node, and its answers are the walk's leaves
    constants = [p for p, i in zip(walk.pointer, walk.index) if i == CONST_INDEX]
    assert sorted(seen) == sorted(constants) and len(constants) == f.count_leaves()
    assert sorted(v / 10 for v, i in zip(walk.leaf, walk.index) if i == CONST_INDEX) == f.leaf_values()
    assert not any(walk.neg)  # ADD edges carry no complement bit
    for i, p in enumerate(walk.pointer):
        if walk.index[i] != CONST_INDEX:
            assert walk.pointer[walk.then[i]] == LIB.Cudd_T(p) and walk.pointer[walk.else_[i]] == LIB.Cudd_E(p)
    for bits in itertools.product((0, 1), repeat=5):
        assert _walk_value(walk, bits) == table[bits] * 10
    del f
    mgr.close()


def test_bdd_nodes_is_the_walk_of_the_regular_root():
    bdd, names = manager(4)
    u = ~((bdd.var("v0") & bdd.var("v2")) | bdd.var("v3"))
    walk = walk_nodes(node_pointer(u) & ~1)
    nodes = bdd_nodes(u)
    assert (nodes.index, nodes.then, nodes.else_, nodes.neg) == (walk.index, walk.then, walk.else_, walk.neg)
    assert nodes.root_neg == 1 and any(walk.neg)
