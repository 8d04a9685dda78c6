"""The bit encoding of the symbolic engine (symgame.symbolic.encoding) against brute force.

Every diagram is checked by evaluating it on all assignments of its variables (small
encodings only) or by comparison with numpy set operations on the tuples it came from.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from symbolic_orders import ORDERS
from symgame.symbolic.add import bdd_to_add
from symgame.symbolic.dd_adapter import var_index
from symgame.symbolic.encoding import Encoding, EncodingError, HistoryVars


@pytest.fixture
def enc():
    # odd sizes everywhere: 5 columns (3 bits, 3 unused codes), 3 rows (2 bits, 1 unused)
    e = Encoding(5, 3, 2)
    yield e
    e.adds.close(check=False)


def assignments(e: Encoding, refs):
    """Yield every assignment of the bits of ``refs`` as {ref: value} (values may exceed sizes)."""
    widths = [len(e.bits(r)) for r in refs]
    for values in itertools.product(*[range(1 << w) for w in widths]):
        yield dict(zip(refs, values))


def holds(e: Encoding, u, values) -> bool:
    """Evaluate BDD ``u`` at integer values (independent of the encoding's helpers)."""
    assignment = {}
    for ref, v in values.items():
        bits = e.bits(ref)
        for pos, i in enumerate(bits):
            assignment[e._names[i]] = bool((v >> (len(bits) - 1 - pos)) & 1)
    w = e.bdd.let(assignment, u)
    assert w in (e.bdd.true, e.bdd.false)
    return w == e.bdd.true


def test_every_order_declares_each_bit_once_with_next_bits_adjacent():
    for order in ORDERS:
        e = Encoding(7, 4, 2, order)
        seen = []
        for ref in e._bits:
            seen += list(e.bits(ref))
        assert sorted(seen) == list(range(e.n_bits))
        for name in e.vars:
            if e.vars[name].has_next:
                for i, j in zip(e.bits(name), e.bits(name + "'")):
                    assert j == i + 1  # current and next bit side by side
        # dd index == level == ADD index
        assert all(e.bdd.level_of_var(n) == var_index(e.bdd, n) for n in e._names)
        assert not e.adds.reordering_enabled()
        e.adds.close()


def test_values_round_trip_through_bits(enc):
    for ref in ("rx", "ry", "rh", "t", "a", "k1", "mx0'", "cy1"):
        for v in range(enc.size(ref)):
            u = enc.eq(ref, v)
            assert enc.count(u, [ref]) == 1
            m = enc.enumerate(u, [[ref]])
            assert m.decode(ref).tolist() == [v]
            assert enc.pack([ref], {ref: np.array([v])})[0] == m.key(0)[0]
        with pytest.raises(EncodingError):
            enc.eq(ref, enc.size(ref))


def test_domains_exclude_out_of_range_patterns(enc):
    for ref in ("rx", "ry", "t", "a", "k0", "rh"):
        dom = enc.in_range(ref)
        assert enc.count(dom, [ref]) == enc.size(ref)
        for values in assignments(enc, [ref]):
            assert holds(enc, dom, values) == (values[ref] < enc.size(ref))
        assert sorted(enc.enumerate(dom, [[ref]]).decode(ref)) == list(range(enc.size(ref)))
    with pytest.raises(EncodingError):
        enc.relation({"rx": np.array([5])})  # 5 columns: 0..4
    with pytest.raises(EncodingError):
        enc.relation({"a": np.array([-1])})


def test_equality_of_variables_and_identity_on_next_copies(enc):
    u = enc.eq_vars("mx0", "cx1")
    assert enc.count(u & enc.in_range("mx0"), ["mx0", "cx1"]) == 5
    for values in assignments(enc, ["mx0", "cx1"]):
        assert holds(enc, u, values) == (values["mx0"] == values["cx1"])
    same = enc.same(["rx", "k0"])
    for values in assignments(enc, ["rx", "rx'", "k0", "k0'"]):
        expect = values["rx"] == values["rx'"] and values["k0"] == values["k0'"]
        assert holds(enc, same, values) == expect


def test_relation_and_enumerate_agree_with_the_tuples():
    rng = np.random.default_rng(7)
    e = Encoding(13, 6, 2)
    refs = ["rx", "ry'", "k1", "cx0", "t", "a"]
    for trial in range(6):
        n = int(rng.integers(0, 300))
        cols = {r: rng.integers(0, e.size(r), n) for r in refs}
        u = e.relation(cols)
        expect = np.unique(np.stack([cols[r] for r in refs], axis=1), axis=0) if n else np.zeros((0, len(refs)), int)
        assert e.count(u, refs) == expect.shape[0]
        groups = [["rx", "k1"], ["ry'", "cx0", "t"], ["a"]]
        m = e.enumerate(u, groups)
        got = np.stack([m.decode(r) for r in refs], axis=1) if len(m) else np.zeros((0, len(refs)), int)
        got = np.unique(got, axis=0)
        assert got.shape[0] == len(m)  # no assignment listed twice
        np.testing.assert_array_equal(got, expect)
        # the complement lists everything else (in range or not)
        total = 1 << len(e.bits(*refs))
        assert len(e.enumerate(~u, groups)) == total - expect.shape[0]
    e.adds.close(check=False)


def test_add_relation_sums_duplicates_and_enumerates_values():
    rng = np.random.default_rng(3)
    e = Encoding(6, 5, 1)
    refs = ["rx", "my0", "a"]
    cols = {r: rng.integers(0, e.size(r), 200) for r in refs}
    vals = rng.integers(1, 9, 200) / 8.0
    f = e.add_relation(cols, vals)
    m = e.enumerate(f, [refs])
    table = {}
    for row in zip(*(cols[r] for r in refs), vals):
        table[row[:-1]] = table.get(row[:-1], 0.0) + row[-1]
    got = {tuple(int(m.decode(r)[i]) for r in refs): m.values[i] for i in range(len(m))}
    assert got.keys() == table.keys()
    for k, v in table.items():
        assert got[k] == pytest.approx(v)
    e.adds.close(check=False)


def test_enumerate_expands_dont_care_bits(enc):
    u = enc.eq("rx", 3)  # "ry" is unconstrained inside the group
    m = enc.enumerate(u, [["rx", "ry"]])
    assert sorted(m.decode("ry").tolist()) == [0, 1, 2, 3]  # all 2 bits, out-of-range code too
    assert set(m.decode("rx").tolist()) == {3}
    with pytest.raises(EncodingError):
        enc.enumerate(u, [["ry"]])  # depends on rx, which no group holds


def test_pack_and_decode_are_inverse(enc):
    rng = np.random.default_rng(1)
    group = ["rx", "t", "k1", "my0'"]
    values = {r: rng.integers(0, enc.size(r), 50) for r in group}
    keys = enc.pack(group, values)
    for r in group:
        np.testing.assert_array_equal(enc.decode(r, keys, group), values[r])


def test_lex_min_keeps_the_least_choice_per_context(enc):
    rng = np.random.default_rng(5)
    cols = {r: rng.integers(0, enc.size(r), 60) for r in ("rx", "cx0", "cy0")}
    u = enc.relation(cols)
    v = enc.lex_min(u, ["cx0", "cy0"])
    m = enc.enumerate(v, [["rx"], ["cx0", "cy0"]])
    rx, key = m.key(0), m.key(1)
    assert len(set(rx.tolist())) == len(rx)  # one choice per rx
    # least in level order: compare the bits level by level (the packed key is in level order
    # only if the group's bits are, which cx0, cy0 are not in the "axis" order)
    levels = sorted(enc.bits("cx0", "cy0"))
    full = enc.enumerate(u, [["rx"], ["cx0", "cy0"]])
    for r in set(rx.tolist()):
        cands = [(int(full.decode("cx0")[i]), int(full.decode("cy0")[i])) for i in np.flatnonzero(full.key(0) == r)]

        def level_key(c):
            values = {"cx0": c[0], "cy0": c[1]}
            bits = {}
            for ref in ("cx0", "cy0"):
                b = enc.bits(ref)
                for p, i in enumerate(b):
                    bits[i] = (values[ref] >> (len(b) - 1 - p)) & 1
            return tuple(bits[i] for i in levels)

        i = int(np.flatnonzero(rx == r)[0])
        kept = (int(m.decode("cx0")[i]), int(m.decode("cy0")[i]))
        assert kept == min(cands, key=level_key)


def test_bdd_to_add_agrees_with_the_bdd_on_every_assignment():
    rng = np.random.default_rng(11)
    e = Encoding(5, 3, 2)  # 11 bits below: every assignment is evaluated
    for trial in range(6):
        cols = {r: rng.integers(0, e.size(r), int(rng.integers(0, 40))) for r in ("rx", "k0", "mx1")}
        n = min(len(c) for c in cols.values())
        u = e.relation({r: c[:n] for r, c in cols.items()})
        if trial % 2:
            u = ~u
        if trial % 3 == 0:
            u = u | e.eq("a", 1)
        f = bdd_to_add(e.adds, u)
        refs = ("rx", "k0", "mx1", "a")
        bits = e.bits(*refs)
        dense = f.to_dense(bits).reshape(-1)  # bits[0] most significant
        truth = [1.0 if holds(e, u, values) else 0.0 for values in assignments(e, refs)]
        assert dense.tolist() == truth
        del f
    e.adds.close()  # raises if the conversion left references behind



def test_rename_refuses_targets_in_the_support(enc):
    u = enc.eq("rx", 1) & enc.eq("rx'", 2)
    with pytest.raises(EncodingError):
        enc.next_to_current(u, ["rx"])
    w = enc.next_to_current(enc.eq("rx'", 2), ["rx"])
    assert w == enc.eq("rx", 2)


def test_history_variables_are_declared_placed_and_part_of_the_state():
    plain = Encoding(4, 3, 2)
    masks = Encoding(4, 3, 2, history=HistoryVars(flags=3))
    multi = Encoding(4, 3, 2, history=HistoryVars(counter=5, last_cell=True))
    assert plain.state_vars() == plain.state_vars(kinds=True) and not plain.history_vars(0)
    assert masks.history_vars(1) == ("h1_0", "h1_1", "h1_2")
    assert multi.history_vars(0) == ("hm0", "lx0", "ly0")
    for enc in (masks, multi):
        assert set(enc.history_vars(0)) <= set(enc.state_vars(kinds=True))
        assert not set(enc.history_vars(0)) & set(enc.state_vars(kinds=False))
        # each history variable has a next copy right below it, like every state variable
        for v in enc.history_vars(0):
            assert [b + 1 for b in enc.bits(v)] == list(enc.bits(v + "'"))
    # bitmask bits sit below the kinds; a last known cell beside the mover's cell
    assert max(masks.bits("k1")) < min(masks.bits("h1_0")) < min(masks.bits("rx"))
    assert multi.bits("mx0")[0] < multi.bits("lx0")[0] < multi.bits("mx1")[0]
    assert multi.size("hm0") == 5 and multi.count(multi.in_range("hm0"), ["hm0"]) == 5


def test_the_only_order_known_by_name_is_axis():
    with pytest.raises(EncodingError, match="unknown variable order 'coords'"):
        Encoding(3, 3, 1, "coords")
