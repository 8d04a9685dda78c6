"""Tests of the ADD layer (symgame.symbolic.add) against brute force on dense tables."""

from __future__ import annotations

import itertools
import math

import dd.cudd
import numpy as np
import pytest

from symgame.symbolic import _cudd
from symgame.symbolic.dd_adapter import var_index, walk_nodes
from symgame.symbolic.add import (
    ADD,
    EXACT_EPSILON,
    AddArgumentError,
    AddLeakError,
    AddManager,
    AddManagerError,
    CuddSymbolError,
    add_to_bdd,
    bdd_to_add,
    ite,
    nonzero_to_bdd,
    threshold_to_bdd,
)

SEEDS = range(8)


@pytest.fixture
def mgr():
    m = AddManager()
    yield m
    m.close(check=False)


def rand_table(rng: np.random.Generator, n: int, *, low: int = -3, high: int = 3,
               drop: bool = True) -> np.ndarray:
    """Return a random table of shape (2,)*n with small integer (or half) values.

    With `drop`, some variables are made irrelevant (the table is constant
    along their axis), so that supports vary.
    """
    table = rng.integers(low, high + 1, size=(2,) * n).astype(float)
    if rng.random() < 0.3:
        table = table / 2.0  # dyadic values keep sums exact
    if drop:
        for axis in range(n):
            if rng.random() < 0.3:
                table = np.broadcast_to(table.take([0], axis=axis), table.shape).copy()
    return table


def assignments(n: int):
    """Yield all assignments to variables 0..n-1 as (tuple, dict)."""
    for bits in itertools.product((0, 1), repeat=n):
        yield bits, {i: bool(b) for i, b in enumerate(bits)}


def reduce_axes(table: np.ndarray, axes, fn) -> np.ndarray:
    """Reduce `table` over `axes` with `fn` but keep the axes (broadcast back)."""
    if not axes:
        return table
    red = fn(table, axis=tuple(axes), keepdims=True)
    return np.broadcast_to(red, table.shape)


# -- manager configuration and constructors -------------------------------


def test_manager_is_exact_and_does_not_reorder(mgr):
    assert _cudd.LIB.Cudd_ReadEpsilon(mgr.ptr) == EXACT_EPSILON
    assert not mgr.reordering_enabled()
    # values one ulp apart stay distinct constants
    a, b = mgr.constant(1.0), mgr.constant(math.nextafter(1.0, 2.0))
    assert a != b
    assert a == mgr.one and mgr.constant(0.0) == mgr.zero


def test_negative_zero_is_the_zero_node(mgr):
    x = mgr.var(0)
    neg = mgr.zero - x  # CUDD negates leaves: 0 -> -0.0 unless folded
    assert neg.cofactor({0: False}) == mgr.zero
    assert mgr.constant(-0.0) == mgr.zero
    # [neg == 0] must be exactly not-x
    assert neg.logical_not() == x.logical_not()


def test_var_and_constant(mgr):
    x = mgr.var(3)
    assert mgr.n_vars >= 4
    assert x.support() == (3,)
    assert x.to_dense([3]).tolist() == [0.0, 1.0]
    c = mgr.constant(2.5)
    assert c.is_constant and c.value == 2.5
    with pytest.raises(AddArgumentError, match="constant"):
        _ = x.value
    with pytest.raises(AddArgumentError, match="NaN"):
        mgr.constant(float("nan"))
    with pytest.raises(AddArgumentError, match="non-negative"):
        mgr.var(-1)
    with pytest.raises(TypeError):
        ADD()


def test_ensure_vars(mgr):
    mgr.ensure_vars(7)
    assert mgr.n_vars == 7
    assert [mgr.level_of(i) for i in range(7)] == list(range(7))


@pytest.mark.parametrize("seed", SEEDS)
def test_from_dense_matches_eval_and_arithmetic(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    table = rand_table(rng, n)
    order = [int(i) for i in rng.permutation(n) + 2]  # axes -> shuffled indices
    f = mgr.from_dense(table, order)
    # independent construction: sum over minterms of value * product of literals
    g = mgr.zero
    for bits in itertools.product((0, 1), repeat=n):
        term = mgr.constant(table[bits])
        for axis, b in enumerate(bits):
            x = mgr.var(order[axis])
            term = term * (x if b else 1 - x)
        g = g + term
    assert f == g
    for bits in itertools.product((0, 1), repeat=n):
        assignment = {order[axis]: bool(b) for axis, b in enumerate(bits)}
        assert f.eval(assignment) == table[bits]
    np.testing.assert_array_equal(f.to_dense(order), table)
    # reading back over a different axis order transposes
    np.testing.assert_array_equal(
        f.to_dense(sorted(order)), np.transpose(table, [order.index(i) for i in sorted(order)])
    )


def test_dense_shape_and_support_errors(mgr):
    with pytest.raises(AddArgumentError, match="shape"):
        mgr.from_dense(np.zeros((2, 2)), [0])
    with pytest.raises(AddArgumentError, match="distinct"):
        mgr.from_dense(np.zeros((2, 2)), [0, 0])
    f = mgr.var(0) + mgr.var(1)
    with pytest.raises(AddArgumentError, match="outside"):
        f.to_dense([0])
    with pytest.raises(AddArgumentError, match=r"support variables \[1\]"):
        f.eval({0: True})


# -- pointwise operations --------------------------------------------------

BINARY = {
    "plus": (lambda f, g: f + g, np.add),
    "times": (lambda f, g: f * g, np.multiply),
    "minus": (lambda f, g: f - g, np.subtract),
    "maximum": (lambda f, g: f.maximum(g), np.maximum),
    "minimum": (lambda f, g: f.minimum(g), np.minimum),
    "greater": (lambda f, g: f.greater(g), lambda a, b: (a > b) * 1.0),
    "less": (lambda f, g: f.less(g), lambda a, b: (a < b) * 1.0),
    "greater_equal": (lambda f, g: f.greater_equal(g), lambda a, b: (a >= b) * 1.0),
    "less_equal": (lambda f, g: f.less_equal(g), lambda a, b: (a <= b) * 1.0),
    "equal": (lambda f, g: f.equal(g), lambda a, b: (a == b) * 1.0),
    "not_equal": (lambda f, g: f.not_equal(g), lambda a, b: (a != b) * 1.0),
    "keep_at_least": (lambda f, g: f.keep_at_least(g), lambda a, b: np.where(a >= b, a, 0.0)),
}


@pytest.mark.parametrize("name", sorted(BINARY))
@pytest.mark.parametrize("seed", SEEDS)
def test_binary_operations(mgr, name, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    a, b = rand_table(rng, n), rand_table(rng, n)
    if name not in ("plus", "times", "minus") and seed % 2:
        # infinities matter for comparisons and min/max
        a[rng.random(a.shape) < 0.2] = math.inf
        b[rng.random(b.shape) < 0.2] = -math.inf
    add_op, np_op = BINARY[name]
    variables = list(range(n))
    f, g = mgr.from_dense(a, variables), mgr.from_dense(b, variables)
    np.testing.assert_array_equal(add_op(f, g).to_dense(variables), np_op(a, b))
    # a float operand is a constant ADD
    c = float(rng.integers(-3, 4))
    np.testing.assert_array_equal(add_op(f, c).to_dense(variables), np_op(a, c))


@pytest.mark.parametrize("seed", SEEDS)
def test_divide_and_reflected_operators(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 4
    a = rand_table(rng, n)
    b = rng.choice([-4.0, -2.0, -1.0, 1.0, 2.0, 4.0], size=(2,) * n)
    v = list(range(n))
    f, g = mgr.from_dense(a, v), mgr.from_dense(b, v)
    np.testing.assert_array_equal((f / g).to_dense(v), a / b)
    np.testing.assert_array_equal((8.0 / g).to_dense(v), 8.0 / b)
    np.testing.assert_array_equal((5.0 - f).to_dense(v), 5.0 - a)
    np.testing.assert_array_equal((2.0 * f + 1.0).to_dense(v), 2.0 * a + 1.0)
    np.testing.assert_array_equal((-f).to_dense(v), -a)
    np.testing.assert_array_equal(f.abs().to_dense(v), np.abs(a))


@pytest.mark.parametrize("seed", SEEDS)
def test_unary_indicators(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 5
    a = rand_table(rng, n)
    v = list(range(n))
    f = mgr.from_dense(a, v)
    t = float(rng.integers(-2, 3))
    lo, hi = sorted(rng.integers(-3, 4, size=2).tolist())
    cases = {
        "threshold": (f.threshold(t), a >= t),
        "strict_threshold": (f.strict_threshold(t), a > t),
        "interval": (f.interval(lo, hi), (lo <= a) & (a <= hi)),
        "equal_const": (f.equal_const(t), a == t),
        "nonzero": (f.nonzero(), a != 0),
        "logical_not": (f.logical_not(), a == 0),
    }
    for name, (got, want) in cases.items():
        np.testing.assert_array_equal(got.to_dense(v), want * 1.0, err_msg=name)


@pytest.mark.parametrize("seed", SEEDS)
def test_logic_and_ite(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 5
    v = list(range(n))
    p = rng.integers(0, 2, size=(2,) * n).astype(float)
    q = rng.integers(0, 2, size=(2,) * n).astype(float)
    a, b = rand_table(rng, n), rand_table(rng, n)
    fp, fq = mgr.from_dense(p, v), mgr.from_dense(q, v)
    fa, fb = mgr.from_dense(a, v), mgr.from_dense(b, v)
    np.testing.assert_array_equal(fp.logical_and(fq).to_dense(v), p * q)
    np.testing.assert_array_equal(fp.logical_or(fq).to_dense(v), np.maximum(p, q))
    np.testing.assert_array_equal(fp.ite(fa, fb).to_dense(v), np.where(p == 1, a, b))
    np.testing.assert_array_equal(ite(fp, fa, 7.0).to_dense(v), np.where(p == 1, a, 7.0))


# -- abstraction -----------------------------------------------------------

ABSTRACTIONS = {
    "exist": (lambda f, s: f.exist(s), np.sum),
    "univ_abstract": (lambda f, s: f.univ_abstract(s), np.prod),
    "max_abstract": (lambda f, s: f.max_abstract(s), np.max),
    "min_abstract": (lambda f, s: f.min_abstract(s), np.min),
}


@pytest.mark.parametrize("name", sorted(ABSTRACTIONS))
@pytest.mark.parametrize("seed", SEEDS)
def test_abstractions(mgr, name, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    a = rand_table(rng, n, low=-2, high=2)
    v = list(range(n))
    subset = [i for i in v if rng.random() < 0.5]
    add_op, np_op = ABSTRACTIONS[name]
    f = mgr.from_dense(a, v)
    got = add_op(f, subset)
    assert set(got.support()).isdisjoint(subset)
    np.testing.assert_array_equal(got.to_dense(v), reduce_axes(a, subset, np_op))


@pytest.mark.parametrize("subset", [[0, 1], [0, 1, 2, 3, 4], [3, 4], [0, 2, 4], [1]])
@pytest.mark.parametrize("seed", SEEDS)
def test_max_min_abstract_on_top_bottom_and_mixed_variables(mgr, subset, seed):
    # a top prefix ([0, 1], all) takes the top-down path, the others the cofactor path
    rng = np.random.default_rng(seed)
    v = list(range(5))
    a = rand_table(rng, 5, low=-3, high=3, drop=False)
    a[(0,) * 5] = np.inf  # infinities as the solver's masks use them
    f = mgr.from_dense(a, v)
    for add_op, np_op in ((f.max_abstract, np.max), (f.min_abstract, np.min)):
        got = add_op(subset)
        assert set(got.support()).isdisjoint(subset)
        np.testing.assert_array_equal(got.to_dense(v), reduce_axes(a, subset, np_op))


@pytest.mark.parametrize("seed", SEEDS)
def test_exist_over_a_prepared_cube(mgr, seed):
    rng = np.random.default_rng(seed)
    v = list(range(5))
    a = rand_table(rng, 5)
    f = mgr.from_dense(a, v)
    subset = [i for i in v if rng.random() < 0.5]
    cube = mgr.cube(subset)
    assert f.exist(cube) == f.exist(subset)
    np.testing.assert_array_equal(f.exist(cube).to_dense(v), reduce_axes(a, subset, np.sum))


@pytest.mark.parametrize("seed", SEEDS)
def test_or_abstract(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 5
    v = list(range(n))
    p = (rng.random((2,) * n) < 0.2).astype(float)
    subset = [i for i in v if rng.random() < 0.5]
    got = mgr.from_dense(p, v).or_abstract(subset)
    np.testing.assert_array_equal(got.to_dense(v), reduce_axes(p, subset, np.max))


@pytest.mark.parametrize("seed", SEEDS)
def test_max_min_value_and_leaves(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 5
    a = rand_table(rng, n)
    f = mgr.from_dense(a, list(range(n)))
    assert f.max_value() == a.max()
    assert f.min_value() == a.min()
    assert f.leaf_values() == sorted(set(a.ravel().tolist()))
    assert f.count_leaves() == len(set(a.ravel().tolist()))


# -- substitution ----------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_cofactor(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    a = rand_table(rng, n)
    v = list(range(n))
    fixed = {i: bool(rng.integers(0, 2)) for i in v if rng.random() < 0.5}
    got = mgr.from_dense(a, v).cofactor(fixed)
    index = tuple(int(fixed[i]) if i in fixed else slice(None) for i in v)
    want = a[index]
    free = [i for i in v if i not in fixed]
    assert set(got.support()) <= set(free)
    np.testing.assert_array_equal(got.to_dense(free), want)


@pytest.mark.parametrize("seed", SEEDS)
def test_permute(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    a = rand_table(rng, n)
    v = list(range(n))
    perm = [int(p) for p in rng.permutation(n)]
    got = mgr.from_dense(a, v).permute(perm)
    # g(y) = f(x) with y[perm[i]] = x[i]: reading g over (perm[0], ..) gives a
    np.testing.assert_array_equal(got.to_dense(perm), a)
    # mapping form with the same meaning
    assert mgr.from_dense(a, v).permute(dict(enumerate(perm))) == got


@pytest.mark.parametrize("seed", SEEDS)
def test_swap(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 6
    a = rand_table(rng, n)
    v = list(range(n))
    shuffled = [int(p) for p in rng.permutation(n)]
    k = int(rng.integers(1, 4))
    xs, ys = shuffled[:k], shuffled[k:2 * k]
    got = mgr.from_dense(a, v).swap(xs, ys)
    relabel = list(v)
    for x, y in zip(xs, ys):
        relabel[x], relabel[y] = y, x
    np.testing.assert_array_equal(got.to_dense(relabel), a)


def test_permute_and_swap_errors(mgr):
    f = mgr.var(0)
    with pytest.raises(AddArgumentError, match="bijection"):
        f.permute({0: 1})
    with pytest.raises(AddArgumentError, match="disjoint"):
        f.swap([0, 1], [1, 2])


@pytest.mark.parametrize("seed", SEEDS)
def test_compose(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 4
    v = list(range(n))
    a = rand_table(rng, n)
    sub_table = rng.integers(0, 2, size=(2,) * n).astype(float)
    target = int(rng.integers(0, n))
    f = mgr.from_dense(a, v)
    got = f.compose({target: mgr.from_dense(sub_table, v)})
    for bits, assignment in assignments(n):
        inner = list(bits)
        inner[target] = int(sub_table[bits])
        assert got.eval(assignment) == a[tuple(inner)]


# -- counting and comparison -----------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_count_minterm_and_support(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    a = rand_table(rng, n)
    f = mgr.from_dense(a, list(range(n)))
    extra = int(rng.integers(0, 3))
    assert f.count_minterm(n + extra) == np.count_nonzero(a) * 2 ** extra
    depends = tuple(
        i for i in range(n)
        if not np.array_equal(a.take([0], axis=i), a.take([1], axis=i))
    )
    assert f.support() == depends
    assert f.dag_size() == len(walk_nodes(f.node).pointer)


@pytest.mark.parametrize("seed", SEEDS)
def test_equal_sup_norm(mgr, seed):
    rng = np.random.default_rng(seed)
    n = 5
    v = list(range(n))
    a = rand_table(rng, n)
    b = a + rng.choice([0.0, 0.0, 0.25, -0.5, 1.0], size=a.shape)
    f, g = mgr.from_dense(a, v), mgr.from_dense(b, v)
    for tol in (0.0, 0.25, 0.3, 0.5, 0.75, 1.0, 1.5):
        want = bool(np.all((a == b) | (np.abs(a - b) < tol)))
        assert f.equal_sup_norm(g, tol) is want, tol
    assert f.equal_sup_norm(f, 0.0)


def test_mixing_managers_is_an_error(mgr):
    other = AddManager()
    try:
        with pytest.raises(AddManagerError, match="different"):
            _ = mgr.var(0) + other.var(0)
    finally:
        other.close(check=False)


def test_no_truth_value(mgr):
    with pytest.raises(TypeError, match="truth value"):
        bool(mgr.var(0))


# -- BDD conversion ----------------------------------------------------------


def make_bdd(n: int) -> tuple[dd.cudd.BDD, list[str]]:
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=False)
    names = [f"x{i}" for i in range(n)]
    bdd.declare(*names)
    assert [var_index(bdd, name) for name in names] == list(range(n))
    return bdd, names


def random_bdd(bdd: dd.cudd.BDD, names: list[str], rng: np.random.Generator,
               depth: int = 4) -> dd.cudd.Function:
    """Return a random formula over `names` built with BDD operators."""
    if depth == 0 or rng.random() < 0.2:
        leaf = bdd.var(names[int(rng.integers(len(names)))])
        return ~leaf if rng.random() < 0.5 else leaf
    left = random_bdd(bdd, names, rng, depth - 1)
    right = random_bdd(bdd, names, rng, depth - 1)
    op = int(rng.integers(4))
    result = (left & right, left | right, bdd.apply('xor', left, right), ~(left & right))[op]
    return result


def bdd_truth_table(bdd: dd.cudd.BDD, names: list[str], u: dd.cudd.Function) -> np.ndarray:
    table = np.zeros((2,) * len(names))
    for bits in itertools.product((0, 1), repeat=len(names)):
        value = bdd.let({name: bool(b) for name, b in zip(names, bits)}, u)
        table[bits] = 1.0 if value == bdd.true else 0.0
    return table


@pytest.mark.parametrize("seed", SEEDS)
def test_bdd_to_add_to_bdd_round_trip(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    bdd, names = make_bdd(n)
    u = random_bdd(bdd, names, rng)
    f = bdd_to_add(mgr, u)
    np.testing.assert_array_equal(f.to_dense(list(range(n))), bdd_truth_table(bdd, names, u))
    assert add_to_bdd(f, bdd) == u
    assert add_to_bdd(f, bdd, names) == u
    assert add_to_bdd(f, bdd, dict(enumerate(names))) == u


def test_bdd_constants(mgr):
    bdd, _ = make_bdd(2)
    assert bdd_to_add(mgr, bdd.true) == mgr.one
    assert bdd_to_add(mgr, bdd.false) == mgr.zero
    assert add_to_bdd(mgr.one, bdd) == bdd.true
    assert add_to_bdd(mgr.zero, bdd) == bdd.false


@pytest.mark.parametrize("seed", SEEDS)
def test_threshold_and_nonzero_to_bdd(mgr, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    bdd, names = make_bdd(n)
    a = rand_table(rng, n)
    f = mgr.from_dense(a, list(range(n)))
    t = float(rng.integers(-2, 3))

    def minterms_bdd(mask: np.ndarray) -> dd.cudd.Function:
        u = bdd.false
        for bits in zip(*np.nonzero(mask)):
            u = u | bdd.cube({names[i]: bool(b) for i, b in enumerate(bits)})
        return u

    assert threshold_to_bdd(f, t, bdd) == minterms_bdd(a >= t)
    assert threshold_to_bdd(f, t, bdd, strict=True) == minterms_bdd(a > t)
    assert nonzero_to_bdd(f, bdd) == minterms_bdd(a != 0)


def test_add_to_bdd_rejects_non_boolean_and_unnamed(mgr):
    bdd, names = make_bdd(2)
    with pytest.raises(AddArgumentError, match="leaf value 2"):
        add_to_bdd(mgr.var(0) * 2.0, bdd)
    with pytest.raises(AddArgumentError, match="ADD variable 5"):
        add_to_bdd(mgr.var(5), bdd)


def test_bdd_conversion_is_linear_in_dag_size(mgr):
    # parity of 40 variables: 2^39 true minterms, 40 BDD nodes, and an ADD
    # with 2 nodes per level but the top one, plus the two leaves
    n = 40
    bdd, names = make_bdd(n)
    u = bdd.false
    for name in names:
        u = bdd.apply('xor', u, bdd.var(name))
    f = bdd_to_add(mgr, u)
    assert f.dag_size() == 2 * n - 1 + 2
    assert f.count_minterm(n) == 2.0 ** (n - 1)
    assert add_to_bdd(f, bdd) == u


# -- references ----------------------------------------------------------------


def test_no_leak_after_many_operations():
    m = AddManager(4)
    rng = np.random.default_rng(0)
    acc = m.zero
    for _ in range(200):
        f = m.from_dense(rand_table(rng, 4), [0, 1, 2, 3])
        acc = acc.maximum(f.max_abstract([1])) + f.exist([0, 2]) - f.threshold(0.0)
        _ = acc.permute([3, 2, 1, 0]).swap([0], [1]).cofactor({2: True})
    bdd, _names = make_bdd(4)
    back = bdd_to_add(m, threshold_to_bdd(acc, 0.0, bdd))
    assert m.live_adds == 4  # f, acc, _ and back
    del f, acc, back, _
    assert m.live_adds == 0
    assert m.check_zero_ref() == 0
    m.close()
    assert m.closed


def test_kept_add_is_reported_as_leak():
    m = AddManager()
    kept = m.var(0) + 1.0
    with pytest.raises(AddLeakError, match="1 ADD object"):
        m.close()
    assert m.closed
    # the survivor is unusable but harmless
    with pytest.raises(AddManagerError, match="closed"):
        _ = kept + 1.0
    del kept


def test_raw_reference_is_reported_as_leak():
    m = AddManager()
    f = m.var(1) * 3.0
    _cudd.LIB.Cudd_Ref(f.node)  # a reference no ADD object owns
    del f
    assert m.live_adds == 0
    assert m.check_zero_ref() > 0
    with pytest.raises(AddLeakError, match="Cudd_CheckZeroRef"):
        m.close()


def test_context_manager_checks_leaks():
    with AddManager() as m:
        f = m.var(0)
        del f
    assert m.closed
    with pytest.raises(AddLeakError):
        with AddManager() as m2:
            g = m2.var(0)  # noqa: F841 -- deliberately alive at exit


def test_manager_dropped_without_close_is_quiet(monkeypatch):
    import gc
    import sys
    import weakref

    errors: list[object] = []
    monkeypatch.setattr(sys, "unraisablehook", errors.append)
    m = AddManager()
    f = m.var(0)
    ref = weakref.ref(m)
    del f, m  # plain refcounting: __del__ quits CUDD
    assert ref() is None
    # a garbage cycle holding the manager and its ADDs: finalizers run in any order
    m = AddManager()
    cycle: list[object] = [m, m.var(0), m.var(1) * 2.0]
    cycle.append(cycle)
    ref = weakref.ref(m)
    del m, cycle
    gc.collect()
    assert ref() is None
    assert errors == []


# -- symbol check ----------------------------------------------------------------


def test_missing_symbol_is_named(monkeypatch):
    monkeypatch.setitem(_cudd.SIGNATURES, "Cudd_bogusSymbol", (None, []))
    with pytest.raises(CuddSymbolError, match="Cudd_bogusSymbol"):
        _cudd.load()


def test_missing_operator_is_named():
    with pytest.raises(CuddSymbolError, match=r"Cudd_addNope.*Cudd_addAlsoNope"):
        _cudd.load(operators=("Cudd_addPlus", "Cudd_addNope", "Cudd_addAlsoNope"))


def test_missing_library_is_a_clear_error():
    with pytest.raises(CuddSymbolError, match="cannot load CUDD"):
        _cudd.load(path="/nonexistent/libcudd.so")


def test_copy_is_identity_and_pickle_is_refused(mgr):
    import copy
    import pickle

    f = mgr.var(0) + 2.0
    assert copy.copy(f) is f and copy.deepcopy(f) is f
    with pytest.raises(TypeError, match="pickle"):
        pickle.dumps(f)


def test_null_result_names_the_cudd_error(mgr):
    from symgame.symbolic.add import CuddCallError

    f, zero = mgr.var(0), mgr.zero
    # cofactor by the empty set is an invalid argument in CUDD: NULL result
    node = _cudd.LIB.Cudd_Cofactor(mgr.ptr, f.node, zero.node)
    with pytest.raises(CuddCallError, match="Cudd_Cofactor.*CUDD_INVALID_ARG"):
        mgr._wrap(node, "Cudd_Cofactor")
    assert (f + 1.0).to_dense([0]).tolist() == [1.0, 2.0]  # manager still usable
