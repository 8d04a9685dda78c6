"""Sparse key tables of what a step reveals, shared by the PRISM-games exports.

docs/semantics.md sections 4 and 6 (a far mover appears by one move next to a visible cell)
and docs/export.md: both `symgame.export.game` (heading robots, 360 degrees) and
`symgame.export.game_steps` (every other robot) write the adversary's reveal choices from
pairs ``row * F + cell`` kept as sorted int64 keys.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def sparse_keys(m: sp.csr_array, n: int) -> np.ndarray:
    """Return the sorted keys ``row * n + col`` of the stored non-zeros of ``m``."""
    coo = m.tocoo()
    keep = coo.data != 0
    return np.sort(coo.row[keep].astype(np.int64) * n + coo.col[keep])


def contains(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Return elementwise whether ``keys`` occur in ``sorted_keys`` (a binary search)."""
    if sorted_keys.size == 0:
        return np.zeros(np.shape(keys), dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.size - 1)
    return sorted_keys[pos] == keys


def rim_keys(visible: sp.csr_array, mover_moves: np.ndarray, visible_keys: np.ndarray) -> np.ndarray:
    """Return the sorted keys ``v * F + c``: ``c`` is hidden from view row ``v`` and has a free
    neighbour visible from it, so a far mover on ``c`` may appear in one move.

    ``visible`` is the (views x F) visibility matrix, ``mover_moves`` the (F, k) table of a
    mover's move targets (-1: none), ``visible_keys`` = ``sparse_keys(visible, F)``.
    """
    F = visible.shape[1]
    src, d = np.nonzero(mover_moves >= 0)
    adjacency = sp.csr_array((np.ones(src.size), (mover_moves[src, d], src)), shape=(F, F))  # [n, c]: n next to c
    keys = sparse_keys(visible @ adjacency, F)  # row v: cells next to a cell visible from v
    return keys[~contains(visible_keys, keys)]


def far_outcomes(enabled: np.ndarray, n_hidden: np.ndarray, n_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(hides, outcomes)`` per (row, step) of a far mover at R's step.

    ``hides``: some hidden cell stays hidden after the step (``n_hidden > n_new``); the mover
    appears on one of the ``n_new`` newly visible cells or stays hidden, so
    ``outcomes = n_new + hides`` where the step is enabled, 0 elsewhere.
    """
    hides = enabled & (n_hidden[:, None] > n_new)
    return hides, np.where(enabled, n_new + hides, 0)
