"""Vectorised forward exploration of a model given by a successor function.

Shared by the world MDP, the abstract game and the lifted chain (docs/semantics.md sections 5, 6
and 8): each is explored breadth-first from its initial state, one whole BFS layer per numpy
call, so there is a Python loop over layers but never over states.

States are identified by non-negative ``int64`` keys (a mixed-radix encoding chosen by the
caller). A successor function maps a frontier of keys to *entries*
``(src, action, branch, dst_key, prob)``: state ``frontier[src]`` has, for its ``action``,
a branch ``branch`` (a Player-2 choice; 0 in MDPs and chains) that leads to ``dst_key`` with
probability ``prob``. Entries of one ``(src, action, branch)`` form one distribution.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from symgame.bitmaps import BitRank, sorted_unique

_BITMAP_LIMIT = 1 << 28
"""Key spaces up to this size use a dense "seen" bitmap; larger ones a sorted key array."""


@dataclass(frozen=True, eq=False)
class Entries:
    """One transition entry per row: ``frontier[src]`` --action/branch--> ``dst`` w.p. ``prob``."""

    src: np.ndarray
    action: np.ndarray
    branch: np.ndarray
    dst: np.ndarray
    prob: np.ndarray

    @staticmethod
    def empty() -> "Entries":
        """Return an empty set of entries."""
        z = np.zeros(0, dtype=np.int64)
        return Entries(z, z, z, z, np.zeros(0))

    @staticmethod
    def self_loops(idx: np.ndarray, keys: np.ndarray, label: int) -> "Entries":
        """Return one self-loop, labelled ``label``, for each frontier index in ``idx``."""
        return Entries(idx, np.full(idx.size, label), np.zeros(idx.size, np.int64), keys[idx], np.ones(idx.size))

    @staticmethod
    def concat(parts: list["Entries"]) -> "Entries":
        """Return the entries of all ``parts`` in order."""
        parts = [p for p in parts if p.src.size]
        if not parts:
            return Entries.empty()
        return Entries(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("src", "action", "branch", "dst", "prob")))


SuccessorFn = Callable[[np.ndarray], Entries]


@dataclass(frozen=True, eq=False)
class Explored:
    """The reachable part of a model: state keys in discovery order and all their entries.

    ``src`` and ``dst`` of ``entries`` are state indices into ``keys`` (not keys).
    """

    keys: np.ndarray
    entries: Entries
    layers: int


_PACKED_LIMIT = 1 << 33
"""Key spaces up to this size use a bit-packed bitmap (1 GB at the limit)."""

class _KeySet:
    """A set of int64 keys: a bitmap (bytes, then packed bits) for key spaces that allow it, else a sorted array.

    The sorted array costs a merge per BFS layer, quadratic over a deep exploration, so
    the bitmaps go as far as memory reasonably allows.
    """

    def __init__(self, key_space: int) -> None:
        self._bitmap = np.zeros(key_space, dtype=bool) if key_space <= _BITMAP_LIMIT else None
        self._words = (BitRank.words_for(key_space)
                       if self._bitmap is None and key_space <= _PACKED_LIMIT else None)
        self._sorted = np.zeros(0, dtype=np.int64)

    def add_new(self, keys: np.ndarray) -> np.ndarray:
        """Add ``keys`` and return, sorted and unique, those that were not present before."""
        if self._bitmap is not None:
            # filter by the bitmap first: most successors were seen before, so only the
            # few new ones need sorting
            new = sorted_unique(keys[~self._bitmap[keys]])
            self._bitmap[new] = True
            return new
        if self._words is not None:
            new = sorted_unique(keys[~BitRank.test(self._words, keys)])
            BitRank.set_sorted(self._words, new)
            return new
        keys = sorted_unique(keys)
        if self._sorted.size == 0:
            self._sorted = keys
            return keys
        pos = np.searchsorted(self._sorted, keys)
        present = (pos < self._sorted.size) & (self._sorted[np.minimum(pos, self._sorted.size - 1)] == keys)
        new = keys[~present]
        self._sorted = np.sort(np.concatenate([self._sorted, new]))  # disjoint: no unique needed
        return new

    def indexer(self, keys: np.ndarray) -> "Callable[[np.ndarray], np.ndarray]":
        """Return a function mapping member keys to their index in ``keys`` (all members, in some order).

        The bitmaps pass to the returned function: the set itself is used up.
        """
        if self._bitmap is None and self._words is None:
            order = np.argsort(keys, kind="stable")
            sorted_keys = keys[order]
            return lambda query: order[np.searchsorted(sorted_keys, query)]
        bits = BitRank(self._words) if self._words is not None else BitRank.of_bool(self._bitmap)
        self._bitmap = self._words = None  # the rank structure owns the bits now
        index_type = np.int32 if keys.size < 2**31 else np.int64
        position = np.empty(keys.size, dtype=index_type)
        step = 1 << 21  # ranked in chunks: no int64 temporary of the size of ``keys``
        for lo in range(0, keys.size, step):
            chunk = keys[lo:lo + step]
            position[bits.rank(chunk)] = np.arange(lo, lo + chunk.size, dtype=index_type)
        return lambda query: position[bits.rank(query)]


class TooManyStates(RuntimeError):
    """Exploration found more states than the caller allowed."""


def _layers(initial: np.ndarray, successors: SuccessorFn, seen: _KeySet, max_states: int | None):
    """Yield ``(frontier, entries)`` per BFS layer (entries' ``src`` local to the frontier, ``dst`` keys)."""
    frontier = seen.add_new(initial)
    # keep the caller's order for the initial states
    frontier = initial[np.isin(initial, frontier)]
    found = frontier.size
    while frontier.size:
        e = successors(frontier)
        yield frontier, e
        frontier = seen.add_new(e.dst)
        found += frontier.size
        if max_states is not None and found > max_states:
            raise TooManyStates(f"more than {max_states:,} states")


def explore(initial: np.ndarray, successors: SuccessorFn, key_space: int, max_states: int | None = None) -> Explored:
    """Return every state reachable from ``initial`` keys, with the entries of each.

    ``key_space`` bounds the keys (all keys are in ``range(key_space)``). The first states of
    the result are ``initial`` in the given order. With ``max_states``, exploration stops
    with `TooManyStates` as soon as more states than that have been found.

    Memory (docs/performance.md): per BFS layer only narrow copies of the entries are kept
    (``src`` as int32, ``action`` and ``branch`` in the smallest integer type that holds
    them, the probability as a `ProbabilityTable` code); the destination keys are
    translated to int32 state indices layer by layer once all states are known, and each
    field is concatenated on its own, freeing its chunks, so no full-size int64 copy of
    the entries is ever made. ``src``, ``action``, ``branch`` and ``dst`` come back in
    these narrow types, ``prob`` as float64 (decoded bit for bit).
    """
    initial = np.asarray(initial, dtype=np.int64)
    seen = _KeySet(key_space)
    table: ProbabilityTable | None = ProbabilityTable()
    key_chunks: list[np.ndarray] = []
    fields: dict[str, list[np.ndarray | None]] = {f: [] for f in ("src", "action", "branch", "dst", "prob")}
    offset = 0
    for frontier, e in _layers(initial, successors, seen, max_states):
        key_chunks.append(frontier)
        src_type = np.int32 if offset + frontier.size < 2**31 else np.int64
        fields["src"].append(np.add(e.src, offset, dtype=np.int64).astype(src_type))
        fields["action"].append(narrow(e.action))
        fields["branch"].append(narrow(e.branch))
        fields["dst"].append(e.dst)
        codes = table.encode(e.prob) if table is not None else None
        if codes is None and table is not None:  # too many distinct values: decode what was coded
            fields["prob"] = [table.values[c] for c in fields["prob"]]
            table = None
        fields["prob"].append(e.prob if codes is None else codes)
        offset += frontier.size
        del e, codes
    keys = np.concatenate(key_chunks) if key_chunks else np.zeros(0, dtype=np.int64)
    layers = len(key_chunks)
    del key_chunks
    # translate destination keys to state indices (the rank of the key among all seen
    # keys), layer by layer: each int64 key chunk goes as soon as its int32 indices exist
    index = seen.indexer(keys)
    dst = fields["dst"]
    for k in range(len(dst)):  # one iteration per BFS layer
        dst[k] = index(dst[k])
    del index, seen
    out: dict[str, np.ndarray] = {}
    for name, chunks in fields.items():
        if not chunks:
            out[name] = np.zeros(0, dtype=np.float64 if name == "prob" else np.int64)
            continue
        if name == "prob" and table is not None:
            codes = np.concatenate(chunks)
            chunks.clear()
            out[name] = table.values[codes]
            del codes
            continue
        out[name] = np.concatenate(chunks)
        chunks.clear()
    entries = Entries(out["src"], out["action"], out["branch"], out["dst"], out["prob"])
    return Explored(keys=keys, entries=entries, layers=layers)


def narrow(a: np.ndarray) -> np.ndarray:
    """Return the integer array ``a`` in the smallest signed type that holds its values (``a`` itself if int64 is needed)."""
    if a.size == 0:
        return a.astype(np.int8)
    lo, hi = int(a.min()), int(a.max())
    for t in (np.int8, np.int16, np.int32):
        info = np.iinfo(t)
        if info.min <= lo and hi <= info.max:
            return a.astype(t)
    return a


@dataclass(frozen=True, eq=False)
class ExploredChain:
    """The reachable part of a Markov chain, as CSR arrays over states in discovery order.

    State ``s`` moves to ``indices[indptr[s]:indptr[s+1]]``; ``action[s]`` is the label of
    its one choice. The probabilities are ``prob`` itself when ``table`` is None, else
    ``table[prob]``: ``prob`` is then the `ProbabilityTable` code (``uint16``) of each
    entry and ``table`` the distinct values, each stored once. `data` decodes them.
    """

    keys: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    prob: np.ndarray
    action: np.ndarray
    layers: int
    table: np.ndarray | None = None

    @property
    def data(self) -> np.ndarray:
        """Return the probability of every entry as float64 (decoded bit for bit; a new array when coded)."""
        return self.prob if self.table is None else self.table[self.prob]


class ProbabilityTable:
    """The distinct probabilities of a model, each stored once; entries keep a small code.

    A chain of the world has few distinct probabilities (1 for R's moves, ``1/k`` for a
    mover with k free neighbours, their products for several movers), so an entry needs
    a ``uint16`` code instead of a ``float64``. `encode` returns None when a model has more
    than 65,535 distinct values; the caller then keeps the probabilities themselves. The
    values are the exact doubles given: decoding returns them bit for bit.
    """

    MAX_CODES = 2**16 - 1

    def __init__(self) -> None:
        self.values = np.zeros(0)
        """The distinct values in order of first appearance (``values[code]``)."""
        self._sorted = np.zeros(0)
        self._order = np.zeros(0, dtype=np.uint16)

    def encode(self, prob: np.ndarray) -> np.ndarray | None:
        """Return the code of every value of ``prob`` (adding new values), or None past `MAX_CODES`."""
        codes = self._lookup(prob)
        missing = self.values[codes] != prob if self.values.size else np.ones(prob.size, dtype=bool)
        if np.any(missing):
            new = np.unique(prob[missing])
            if self.values.size + new.size > self.MAX_CODES:
                return None
            self.values = np.concatenate([self.values, new])
            self._order = np.argsort(self.values, kind="stable").astype(np.uint16)
            self._sorted = self.values[self._order]
            codes = self._lookup(prob)
        return codes

    def _lookup(self, prob: np.ndarray) -> np.ndarray:
        if self.values.size == 0:
            return np.zeros(prob.size, dtype=np.uint16)
        pos = np.searchsorted(self._sorted, prob)
        np.minimum(pos, self._sorted.size - 1, out=pos)
        return self._order[pos]


_BLOCK_BYTES = 64 << 20
"""Size of a `_Blocks` block once the array is large: above glibc's largest mmap threshold
(32 MB), so that every large block is its own mapping and goes back to the OS when freed."""


class _Blocks:
    """An append-only array stored in blocks (growing from 64 kB up to `_BLOCK_BYTES`).

    What a BFS layer adds is copied in; `drain` hands the values back block by block and
    lets each block go as soon as the caller moves on, so that its memory is returned
    while the caller fills the final arrays (per-layer chunks on the heap stay resident
    after they are freed, docs/performance.md).
    """

    def __init__(self, dtype) -> None:
        self.dtype = np.dtype(dtype)
        self.size = 0
        self._blocks: list[np.ndarray] = []
        self._fill = 0
        self._largest = max(1, _BLOCK_BYTES // self.dtype.itemsize)

    def append(self, values: np.ndarray) -> None:
        """Append ``values`` (cast to the block type)."""
        at = 0
        while at < values.size:
            if not self._blocks or self._fill == self._blocks[-1].size:
                grown = 2 * self._blocks[-1].size if self._blocks else (1 << 16) // self.dtype.itemsize
                self._blocks.append(np.empty(min(self._largest, max(grown, 1)), dtype=self.dtype))
                self._fill = 0
            block = self._blocks[-1]
            k = min(block.size - self._fill, values.size - at)
            block[self._fill:self._fill + k] = values[at:at + k]
            self._fill += k
            at += k
        self.size += values.size

    def drain(self) -> Iterator[np.ndarray]:
        """Yield the values block by block, in order, emptying the array (each block is freed once passed)."""
        blocks, fill = self._blocks[::-1], self._fill
        self._blocks, self._fill, self.size = [], 0, 0
        while blocks:
            block = blocks.pop()
            yield block if blocks else block[:fill]
            del block

    def concat(self, dtype=None) -> np.ndarray:
        """Return all values as one array (of ``dtype``, default the blocks' type), emptying this one
        (no second full copy is ever held)."""
        out = np.empty(self.size, dtype=self.dtype if dtype is None else dtype)
        at = 0
        for block in self.drain():
            out[at:at + block.size] = block
            at += block.size
        return out


def explore_chain(initial: np.ndarray, successors: SuccessorFn, key_space: int,
                  max_states: int | None = None) -> ExploredChain:
    """Return `explore` of a model with one choice per state, in compact form.

    Like `explore`, but keeps per BFS layer only each entry's destination and the code of
    its probability (`ProbabilityTable`, ordered by source) and one action per state: an
    eighth of the memory of `Entries` per entry, and no sort of all entries at the end.
    The layers are appended to `_Blocks` (keys as ``uint32`` when ``key_space`` allows);
    once all states are known, the destination keys are translated to int32 indices block
    by block into the final array, each block of keys freed as soon as it is translated.
    The probabilities stay codes (the result's ``table``) unless the model has more
    distinct values than `ProbabilityTable` codes.
    Raises ``ValueError`` if a state has entries of two actions or a branch other than 0.
    """
    initial = np.asarray(initial, dtype=np.int64)
    seen = _KeySet(key_space)
    table: ProbabilityTable | None = ProbabilityTable()
    # keys below 2^32 are kept in 4 bytes until the end (the destinations are the largest arrays here)
    key_type = np.uint32 if key_space <= 2**32 else np.int64
    keys_b, dst_b = _Blocks(key_type), _Blocks(key_type)
    prob_b, count_b, action_b = _Blocks(np.uint16), _Blocks(np.int32), _Blocks(np.int8)
    layers = 0
    for frontier, e in _layers(initial, successors, seen, max_states):
        order = np.argsort(e.src, kind="stable")
        src = e.src[order]
        action = e.action[order]
        counts = np.bincount(src, minlength=frontier.size)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        if np.any(counts == 0) or np.any(action != np.repeat(action[first], counts)) or np.any(e.branch != 0):
            raise ValueError("explore_chain needs exactly one choice (one action, branch 0) per state")
        layers += 1
        keys_b.append(frontier)
        dst_b.append(e.dst[order])
        prob = e.prob[order]
        codes = table.encode(prob) if table is not None else None
        if codes is None and table is not None:  # too many distinct values: decode what was coded
            floats = _Blocks(np.float64)
            for block in prob_b.drain():
                floats.append(table.values[block])
            prob_b, table = floats, None
        prob_b.append(prob if codes is None else codes)
        count_b.append(counts)  # a state has few entries: int32, half the bytes of int64
        action_b.append(action[first])  # labels fit int8
        del e, order, src, action, prob, codes
    keys = keys_b.concat(np.int64)
    n_entries = dst_b.size
    index_type = np.int32 if max(keys.size, n_entries) < 2**31 - 1 else np.int64
    indptr = np.empty(keys.size + 1, dtype=index_type)
    indptr[0] = 0
    at = 0
    for block in count_b.drain():
        np.cumsum(block, dtype=index_type, out=indptr[at + 1:at + 1 + block.size])
        indptr[at + 1:at + 1 + block.size] += indptr[at]
        at += block.size
    index = seen.indexer(keys)
    del seen
    indices = np.empty(n_entries, dtype=index_type)
    at = 0
    step = 1 << 21  # translated in chunks: the rank's int64 temporaries stay small
    for block in dst_b.drain():  # each block of keys is freed once translated
        for lo in range(0, block.size, step):
            chunk = block[lo:lo + step]
            indices[at:at + chunk.size] = index(chunk)
            at += chunk.size
    del index
    return ExploredChain(keys=keys, indptr=indptr, indices=indices, prob=prob_b.concat(), action=action_b.concat(),
                         layers=layers, table=None if table is None else table.values)


class KeyIndex:
    """The positions of a fixed array of distinct keys, prepared once for many look-ups.

    With ``key_space`` (all keys and queries in ``range(key_space)``) up to the packed
    bitmap limit, a look-up is a `BitRank` rank; otherwise a binary search in the sorted keys.
    """

    def __init__(self, keys: np.ndarray, key_space: int | None = None) -> None:
        keys = np.asarray(keys, dtype=np.int64)
        self._order = np.argsort(keys, kind="stable")
        use_bits = key_space is not None and key_space <= _PACKED_LIMIT and keys.size > 0
        self._bits = BitRank.of_keys(keys, key_space) if use_bits else None
        self._sorted = keys[self._order] if self._bits is None else None

    def lookup(self, query: np.ndarray) -> np.ndarray:
        """Return the index in ``keys`` of every key in ``query`` (-1 where absent)."""
        query = np.asarray(query, dtype=np.int64)
        if self._bits is not None:
            found = self._bits.contains(query)
            pos = self._bits.rank(query)
            np.minimum(pos, self._order.size - 1, out=pos)
            return np.where(found, self._order[pos], -1)
        if self._sorted.size == 0:
            return np.full(query.shape, -1, dtype=np.int64)
        pos = np.searchsorted(self._sorted, query)
        np.minimum(pos, self._sorted.size - 1, out=pos)
        return np.where(self._sorted[pos] == query, self._order[pos], -1)


def index_of_keys(keys: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Return the index in ``keys`` of every key in ``query`` (-1 where absent).

    Sorts ``keys`` on every call: for repeated look-ups in the same keys use `KeyIndex`.
    """
    return KeyIndex(keys).lookup(query)


def group_rows(*columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(order, group_id)``: a lexicographic sort of the rows and a dense id per distinct row.

    ``columns[0]`` is the most significant column. ``group_id`` is aligned with ``order``.
    """
    if columns[0].size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    key = combined_key(columns)
    if key is None:
        order = np.lexsort(columns[::-1])
        change = np.zeros(order.size, dtype=bool)
        change[0] = True
        for col in columns:
            c = col[order]
            change[1:] |= c[1:] != c[:-1]
    else:
        # one stable sort of one int64 key: the same order as the lexsort, several times faster
        order = np.argsort(key, kind="stable")
        key = key[order]
        change = np.empty(order.size, dtype=bool)
        change[0] = True
        np.not_equal(key[1:], key[:-1], out=change[1:])
    # (a bool cumsum is slow; a uint8 view with an int64 accumulator is not)
    return order, np.cumsum(change.view(np.uint8), dtype=np.int64) - 1


def lexsort_rows(*columns: np.ndarray) -> np.ndarray:
    """Return the stable lexicographic order of the rows (``columns[0]`` most significant), like ``np.lexsort``."""
    if columns[0].size == 0:
        return np.zeros(0, dtype=np.int64)
    key = combined_key(columns)
    return np.lexsort(columns[::-1]) if key is None else np.argsort(key, kind="stable")


def combined_key(columns: tuple[np.ndarray, ...]) -> np.ndarray | None:
    """Return one int64 key per row ordered like the rows (mixed radix over the columns' ranges).

    None if the product of the ranges does not fit into an int64 key.
    """
    lows = [int(c.min()) for c in columns]
    spans = [int(c.max()) - lo + 1 for c, lo in zip(columns, lows)]
    total = 1
    for span in spans:
        total *= span
    if total >= 2**62:
        return None
    key = np.zeros(columns[0].shape, dtype=np.int64)
    for col, lo, span in zip(columns, lows, spans):
        key *= span
        key += col
        if lo:
            key -= lo
    return key


class MixedRadix:
    """Pack integer columns into one int64 key and back: ``key = ((c0 * r1 + c1) * r2 + c2) ...``."""

    def __init__(self, radices: tuple[int, ...]) -> None:
        self.radices = tuple(int(r) for r in radices)
        size = 1
        for r in self.radices:
            size *= r
        if size >= 2**62:
            raise OverflowError(f"state space of {size} keys does not fit in int64 keys")
        self.size = size

    def encode(self, *columns: np.ndarray) -> np.ndarray:
        """Return the keys of the rows given column by column (most significant first)."""
        key = np.zeros(np.broadcast(*columns).shape, dtype=np.int64)
        for col, r in zip(columns, self.radices):
            key = key * r + np.asarray(col, dtype=np.int64)
        return key

    def decode(self, keys: np.ndarray) -> list[np.ndarray]:
        """Return the columns of ``keys`` (most significant first)."""
        if not self.radices:
            return []
        rest = np.asarray(keys, dtype=np.int64)
        if len(self.radices) == 1:
            return [rest.copy()]  # a column must not alias ``keys``
        cols: list[np.ndarray] = []
        for r in reversed(self.radices[1:]):
            # one division per column: the remainder by multiply and subtract is cheaper than %
            quotient = rest // r
            cols.append(rest - quotient * r)
            rest = quotient
        cols.append(rest)
        return cols[::-1]
