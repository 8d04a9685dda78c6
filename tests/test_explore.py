"""The vectorised BFS of the explicit engine: its key sets and its exploration."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import symgame.explicit.explore as ex


@pytest.mark.parametrize("space", [1000, (1 << 28) + 8, (1 << 33) + 8])
def test_key_sets_report_exactly_the_new_keys(space, monkeypatch):
    # the three representations: byte bitmap, packed bitmap, sorted array
    ks = ex._KeySet(space)
    rng = np.random.default_rng(7)
    seen: set[int] = set()
    for _ in range(30):
        keys = rng.integers(0, 4000, 200) * (space // 4000)
        new = ks.add_new(keys)
        assert new.tolist() == sorted(set(keys.tolist()) - seen)
        seen |= set(keys.tolist())


def test_explore_a_ring_in_bfs_order_and_stops_at_the_state_limit():
    n = 50

    def successors(keys):
        z = np.zeros(keys.size, np.int64)
        return ex.Entries(np.arange(keys.size), z, z, (keys + 1) % n, np.ones(keys.size))

    e = ex.explore(np.array([3]), successors, n)
    assert e.keys.tolist() == [(3 + i) % n for i in range(n)]
    assert e.layers == n
    assert np.array_equal(e.entries.dst, (np.arange(n) + 1) % n)
    with pytest.raises(ex.TooManyStates):
        ex.explore(np.array([3]), successors, n, max_states=10)


@pytest.mark.parametrize("space", [1, 63, 64, 65, 5000, (1 << 28) + 8])
def test_bit_rank_counts_the_smaller_members(space):
    rng = np.random.default_rng(space)
    members = np.unique(rng.integers(0, space, size=min(space, 300)))
    bits = ex.BitRank.of_keys(rng.permutation(members), space)
    query = np.unique(np.concatenate([members, rng.integers(0, space, size=300)]))
    assert np.array_equal(bits.contains(query), np.isin(query, members))
    assert np.array_equal(bits.rank(query), np.searchsorted(members, query))
    assert bits.size == members.size
    if space <= 5000:
        dense = np.zeros(space, dtype=bool)
        dense[members] = True
        assert np.array_equal(ex.BitRank.of_bool(dense).rank(query), bits.rank(query))


@pytest.mark.parametrize("space", [None, 10_000, (1 << 34)])
def test_key_index_finds_positions_and_misses(space):
    rng = np.random.default_rng(3)
    top = 10_000 if space is None or space <= 10_000 else space
    keys = rng.permutation(np.unique(rng.integers(0, top, size=500)))
    query = rng.integers(0, top, size=1000)
    expected = np.array([int(np.flatnonzero(keys == q)[0]) if q in set(keys.tolist()) else -1 for q in query])
    assert np.array_equal(ex.KeyIndex(keys, space).lookup(query), expected)
    assert np.array_equal(ex.index_of_keys(keys, query), expected)


@pytest.mark.parametrize("space", [200, (1 << 28) + 8, (1 << 34)])
def test_explore_chain_matches_explore(space):
    # a random chain over a sparse key set: each state has one action and up to 3 successors
    rng = np.random.default_rng(11)
    universe = np.unique(rng.integers(0, space, size=150))
    succ = rng.integers(0, universe.size, size=(universe.size, 3))

    def successors(keys):
        pos = np.searchsorted(universe, keys)
        width = 1 + pos % 3  # 1..3 successors, listed out of source order
        src = np.concatenate([np.flatnonzero(width > j) for j in range(3)])
        slot = np.concatenate([np.full(int((width > j).sum()), j) for j in range(3)])
        prob = 1.0 / width[src]
        action = (pos % 2)[src]
        return ex.Entries(src, action, np.zeros(src.size, np.int64), universe[succ[pos[src], slot]], prob)

    init = universe[[4]]
    full = ex.explore(init, successors, space)
    chain = ex.explore_chain(init, successors, space)
    assert np.array_equal(chain.keys, full.keys) and chain.layers == full.layers
    e = full.entries
    n = full.keys.size
    import scipy.sparse as sp
    expected = sp.csr_array((e.prob, (e.src, e.dst)), shape=(n, n)).toarray()
    got = sp.csr_array((chain.data, chain.indices, chain.indptr), shape=(n, n)).toarray()
    assert np.array_equal(got, expected)
    assert np.array_equal(chain.action, e.action[np.unique(e.src, return_index=True)[1]])


def test_explore_chain_rejects_two_actions():
    def successors(keys):
        z = np.zeros(keys.size, np.int64)
        return ex.Entries(np.r_[z, z], np.r_[z, z + 1], np.r_[z, z], np.r_[keys, keys], np.full(2 * keys.size, 0.5))

    with pytest.raises(ValueError, match="one choice"):
        ex.explore_chain(np.array([0]), successors, 4)


@pytest.mark.parametrize("seed", range(5))
def test_group_rows_is_a_stable_lexicographic_sort(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3000))
    high = 2**40 if seed == 4 else 7  # seed 4: ranges too large for one combined key
    cols = tuple(rng.integers(-3, high, size=n) for _ in range(3))
    order, gid = ex.group_rows(*cols)
    rows = sorted(range(n), key=lambda i: (cols[0][i], cols[1][i], cols[2][i], i))
    assert order.tolist() == rows
    assert ex.lexsort_rows(*cols).tolist() == rows
    distinct = [tuple(int(c[i]) for c in cols) for i in rows]
    expected = np.cumsum([True] + [a != b for a, b in zip(distinct, distinct[1:])]) - 1
    assert gid.tolist() == expected.tolist()


def test_probability_table_codes_decode_bit_for_bit():
    rng = np.random.default_rng(5)
    table = ex.ProbabilityTable()
    layers = [rng.choice(np.array([1.0, 1 / 3, 0.25, 1 / 7, 0.1 + 0.2]), size=50) for _ in range(3)]
    layers.append(np.array([1 / 3, 2 / 3, 1e-300, 0.5]))
    codes = [table.encode(p) for p in layers]
    for p, c in zip(layers, codes):
        assert c.dtype == np.uint16 and table.values[c].tobytes() == p.tobytes()
    assert np.unique(table.values).size == table.values.size  # each value stored once
    # codes given earlier stay valid when later layers add values
    assert table.values[codes[0]].tobytes() == layers[0].tobytes()


@pytest.mark.parametrize("max_codes", [1, 2, 65535])
def test_explore_chain_keeps_probabilities_past_the_code_limit(monkeypatch, max_codes):
    # a chain whose layers bring new probabilities: with too few codes it falls back to floats
    def successors(keys):
        k = keys % 97
        src = np.r_[np.arange(keys.size), np.arange(keys.size)]
        p = 1.0 / (2 + k)
        return ex.Entries(src, np.zeros(src.size, np.int64), np.zeros(src.size, np.int64),
                          np.r_[(keys + 1) % 300, (keys * 7 + 3) % 300], np.r_[p, 1 - p])

    monkeypatch.setattr(ex.ProbabilityTable, "MAX_CODES", max_codes)
    chain = ex.explore_chain(np.array([0]), successors, 300)
    n = chain.keys.size
    expected = np.concatenate([np.r_[1.0 / (2 + k), 1 - 1.0 / (2 + k)] for k in chain.keys % 97])
    order = np.argsort(np.repeat(np.arange(n), 2), kind="stable")  # entries of each source, in order
    assert chain.data.tobytes() == expected[order].tobytes()


@pytest.mark.parametrize("max_codes", [1, 65535])
@pytest.mark.parametrize("space", [300, (1 << 28) + 8])
def test_explore_keeps_narrow_entries_and_exact_probabilities(monkeypatch, max_codes, space):
    # explore stores int32 sources and destinations, small labels and coded probabilities,
    # and gives back every entry of every layer unchanged (probabilities bit for bit)
    def successors(keys):
        k = keys % 97
        src = np.r_[np.arange(keys.size), np.arange(keys.size)]
        p = 1.0 / (2 + k)
        return ex.Entries(src, np.r_[k % 3, k % 3], np.r_[np.zeros(keys.size, np.int64), np.ones(keys.size, np.int64)],
                          np.r_[(keys + 1) % 300, (keys * 7 + 3) % 300], np.r_[p, 1 - p])

    monkeypatch.setattr(ex.ProbabilityTable, "MAX_CODES", max_codes)
    got = ex.explore(np.array([0]), successors, space)
    e = got.entries
    assert e.src.dtype == e.dst.dtype == np.int32 and e.action.dtype == e.branch.dtype == np.int8
    position = {int(key): i for i, key in enumerate(got.keys)}
    expected = []
    for i, key in enumerate(got.keys.tolist()):
        k = key % 97
        expected += [(i, k % 3, 0, position[(key + 1) % 300], 1.0 / (2 + k)),
                     (i, k % 3, 1, position[(key * 7 + 3) % 300], 1 - 1.0 / (2 + k))]
    rows = list(zip(e.src.tolist(), e.action.tolist(), e.branch.tolist(), e.dst.tolist(), e.prob.tolist()))
    assert sorted(rows) == sorted(expected)


@pytest.mark.parametrize("block_bytes", [8, 24, 1 << 26])
def test_blocks_give_back_what_was_appended(monkeypatch, block_bytes):
    monkeypatch.setattr(ex, "_BLOCK_BYTES", block_bytes)
    rng = np.random.default_rng(2)
    parts = [rng.integers(0, 2**32, size=int(k), dtype=np.int64) for k in rng.integers(0, 50, size=30)]
    blocks = ex._Blocks(np.uint32)
    for p in parts:
        blocks.append(p)
    assert blocks.size == sum(p.size for p in parts)
    assert np.array_equal(blocks.concat(np.int64), np.concatenate(parts))
    assert blocks.size == 0 and blocks.concat().size == 0


@pytest.mark.parametrize("block_bytes", [16, 1 << 26])
def test_explore_chain_does_not_depend_on_its_blocks(monkeypatch, block_bytes):
    # the same chain (keys, rows, codes) whatever the block size, with uint32 or int64 keys
    def successors(keys):
        k = keys % 97
        src = np.r_[np.arange(keys.size), np.arange(keys.size)]
        p = 1.0 / (2 + k)
        return ex.Entries(src, np.zeros(src.size, np.int64), np.zeros(src.size, np.int64),
                          np.r_[(keys + 1) % 300, (keys * 7 + 3) % 300], np.r_[p, 1 - p])

    reference = ex.explore_chain(np.array([0]), successors, 300)
    monkeypatch.setattr(ex, "_BLOCK_BYTES", block_bytes)
    for space in (300, 1 << 34):
        got = ex.explore_chain(np.array([0]), successors, space)
        assert got.table is not None and got.prob.dtype == np.uint16
        for name in ("keys", "indptr", "indices", "prob", "action"):
            assert np.array_equal(getattr(got, name), getattr(reference, name)), name
        assert got.keys.dtype == np.int64 and got.data.tobytes() == reference.data.tobytes()


def test_chain_with_repeated_successors_merges_them_as_floats():
    # two entries of one row into the same state: merged by sum_duplicates as before (no codes)
    from symgame.explicit.mdp import chain_to_sparse_game
    from symgame.solving.markov import CodedChain

    def successors(keys):
        src = np.r_[np.arange(keys.size), np.arange(keys.size), np.arange(keys.size)]
        dst = np.r_[(keys + 1) % 5, (keys + 1) % 5, (keys + 2) % 5]
        return ex.Entries(src, np.zeros(src.size, np.int64), np.zeros(src.size, np.int64), dst,
                          np.r_[np.full(keys.size, 0.1), np.full(keys.size, 0.2), np.full(keys.size, 0.7)])

    chain = ex.explore_chain(np.array([0]), successors, 5)
    n = chain.keys.size
    # (copies: the chain's CSR sorts and merges the explored arrays in place)
    expected = sp.csr_array((chain.data, chain.indices.copy(), chain.indptr.copy()), shape=(n, n))
    expected.sum_duplicates()
    game = chain_to_sparse_game(chain, np.zeros(n, bool), np.zeros(n, bool))
    assert not isinstance(game, CodedChain) and game.n_transitions == 2 * n
    assert game.matrix.data.tobytes() == expected.data.tobytes()
    # without repeats the chain stays coded, its rows sorted by column
    single = ex.explore_chain(np.array([0]), lambda k: ex.Entries(
        np.r_[np.arange(k.size), np.arange(k.size)], np.zeros(2 * k.size, np.int64), np.zeros(2 * k.size, np.int64),
        np.r_[(k + 3) % 5, (k + 1) % 5], np.r_[np.full(k.size, 0.25), np.full(k.size, 0.75)]), 5)
    coded = chain_to_sparse_game(single, np.zeros(5, bool), np.zeros(5, bool))
    assert isinstance(coded, CodedChain) and coded.coded.has_sorted_indices
    assert np.all(np.diff(coded.coded.indices.reshape(5, 2), axis=1) > 0)
