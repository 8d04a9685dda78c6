"""Sets of non-negative int64 keys: packed bit sets with constant-time rank, sorted arrays.

A shared numpy utility (no model knowledge): the explicit exploration maps state keys to
dense indices with it (`symgame.explicit.explore`), the world layer's cell tables keep
the visible cell pairs in a bit set (`symgame.world.cells`), and the graph fixpoints of
`symgame.solving.qualitative` remove repeated states with `sorted_unique`.
"""

from __future__ import annotations

import numpy as np

_RANK_CHUNK = 1 << 22
"""Keys ranked per numpy pass (bounds the temporaries of `BitRank.rank`)."""


class BitRank:
    """A set of keys in ``range(key_space)`` as packed bits, with the rank of every member.

    ``rank(k)`` is the number of members below ``k``: the position of ``k`` in the sorted
    members, found in constant time (one word and one prefix count) instead of a binary
    search through a large sorted array.
    """

    def __init__(self, words: np.ndarray) -> None:
        self.words = words
        total = np.cumsum(np.bitwise_count(words), dtype=np.int64)
        self.size = int(total[-1]) if total.size else 0
        before = np.empty(words.size, dtype=np.int32 if self.size < 2**31 else np.int64)
        if words.size:
            before[0] = 0
            before[1:] = total[:-1]
        self._before = before

    @staticmethod
    def words_for(key_space: int) -> np.ndarray:
        """Return an empty bitmap (uint64 words) for ``key_space`` keys."""
        return np.zeros((key_space >> 6) + 1, dtype=np.uint64)

    @staticmethod
    def set_sorted(words: np.ndarray, keys: np.ndarray) -> None:
        """Set the bits of ``keys`` (sorted, unique) in ``words``."""
        if keys.size == 0:
            return
        w = keys >> 6
        first = np.ones(w.size, dtype=bool)
        first[1:] = w[1:] != w[:-1]
        starts = np.flatnonzero(first)
        bits = np.left_shift(np.uint64(1), (keys & 63).astype(np.uint64))
        words[w[starts]] |= np.bitwise_or.reduceat(bits, starts)

    @classmethod
    def words_of_sorted(cls, keys: np.ndarray, key_space: int) -> np.ndarray:
        """Return a bitmap (uint64 words) for ``key_space`` keys with the sorted ``keys`` set."""
        words = cls.words_for(key_space)
        cls.set_sorted(words, keys)
        return words

    @classmethod
    def of_keys(cls, keys: np.ndarray, key_space: int) -> "BitRank":
        """Return the set of ``keys`` (any order, distinct)."""
        return cls(cls.words_of_sorted(np.sort(np.asarray(keys, dtype=np.int64)), key_space))

    @classmethod
    def of_bool(cls, bitmap: np.ndarray) -> "BitRank":
        """Return the set of the True positions of a boolean bitmap."""
        packed = np.packbits(bitmap, bitorder="little")
        pad = (-packed.size) % 8
        if pad:
            packed = np.concatenate([packed, np.zeros(pad, dtype=np.uint8)])
        return cls(packed.view("<u8").astype(np.uint64, copy=False))

    @staticmethod
    def test(words: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """Return whether the bits of ``keys`` (int64, in range) are set in ``words``."""
        return ((words[keys >> 6] >> (keys & 63).astype(np.uint64)) & np.uint64(1)).astype(bool)

    def contains(self, keys: np.ndarray) -> np.ndarray:
        """Return whether each of ``keys`` (in range) is a member."""
        return self.test(self.words, np.asarray(keys, dtype=np.int64))

    def rank(self, keys: np.ndarray) -> np.ndarray:
        """Return the number of members below each of ``keys`` (int64)."""
        keys = np.asarray(keys, dtype=np.int64)
        out = np.empty(keys.shape, dtype=np.int64)
        flat, res = keys.reshape(-1), out.reshape(-1)
        for lo in range(0, flat.size, _RANK_CHUNK):  # chunks bound the temporaries
            k = flat[lo:lo + _RANK_CHUNK]
            w = k >> 6
            below = np.left_shift(np.uint64(1), (k & 63).astype(np.uint64)) - np.uint64(1)
            res[lo:lo + k.size] = self._before[w] + np.bitwise_count(self.words[w] & below)
        return out


def sorted_unique(keys: np.ndarray) -> np.ndarray:
    """Return the distinct ``keys`` in ascending order.

    ``np.unique`` of numpy 2.4 takes a hash-based path here that is some 40 times slower than
    sorting (measured: 11 s against 0.25 s for 14 million int64 keys).
    """
    keys = np.sort(keys)
    if keys.size == 0:
        return keys
    first = np.empty(keys.size, dtype=bool)
    first[0] = True
    np.not_equal(keys[1:], keys[:-1], out=first[1:])
    return keys[first]
