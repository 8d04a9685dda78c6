"""Compiled Bellman sweeps: block Gauss-Seidel over a `BellmanSystem`'s own CSR, in one loop.

The same operator as `symgame.solving.bellman` (paper section 2, objective
``P [ !bad U goal ]``, docs/semantics.md section 3)::

    V(s) = max_a (sum_s' P(s, a, s') V(s') + b(s, a))     s a Player-1 state
    V(s) = min_a (sum_s' P(s, a, s') V(s') + b(s, a))     s a Player-2 state

swept block by block in the order of the system's states (blocks: attractor layers,
`symgame.solving.bellman.layer_bounds`). The numpy kernel (`symgame.solving.bellman.Block`)
pays per block for a sparse product, a ``reduceat``, the allocation of its result and a
copy of the block's rows; here one compiled loop (numba) reads the system's matrix as it
is, without block copies, and writes each block back into the iterate.

Two orders inside a block:

* ``inplace=False`` (the default, kernel ``numba``): a Jacobi step inside each block, as
  the numpy kernel does. Each row is summed in the order of its entries, the constant
  ``b`` added last, so every value is the numpy kernel's to the last bit (docs/performance.md).
* ``inplace=True`` (kernel ``numba-inplace``): true Gauss-Seidel, every state's new value is written at once and read
  by the states after it. Lower iterates stay lower bounds and upper iterates upper bounds:
  the operator is monotone, so a state computed from values between the iterate and the
  fixpoint lands between them too.

The kernel is chosen by ``SYMGAME_KERNEL`` (`KERNEL_ENV`): ``auto`` by default, compiled
from `COMPILED_MIN_STATES` states on (with numba installed); ``numba`` or ``numba-inplace``
always compiled, ``numpy`` never. The compiled sweep reads the probabilities as one-byte
codes (`compact_codes`) and needs no block copies: less memory and, at SC1 100 x 100,
fewer CPU seconds than the numpy blocks (docs/performance.md).
numba (the optional ``fast`` extra) is imported lazily, only when a compiled sweep is
asked for; without it `compiled_sweep` returns None and the callers keep the numpy kernel.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.solving.bellman import BellmanSystem

KERNEL_ENV = "SYMGAME_KERNEL"
"""Environment variable choosing the sweep kernel: one of `KERNELS` (default ``auto``)."""

KERNELS = ("auto", "numba", "numba-inplace", "numpy")
"""``numba``: compiled, Jacobi inside a block (bit for bit the numpy kernel); ``numba-inplace``:
compiled, true Gauss-Seidel inside a block; ``numpy``: `symgame.solving.bellman.Block`;
``auto``: ``numba`` for systems of at least `COMPILED_MIN_STATES` states, else ``numpy``."""

COMPILED_MIN_STATES = 200_000
"""``auto`` compiles from this many undecided states on. Importing numba and loading the
cached kernel costs about 115 MB and 1-3 s per process (docs/performance.md), more than
the kernel saves on a small game; both kernels give the same values bit for bit.

``auto`` is the default since the compact codes (2026-12-18, docs/performance.md); numba
stays an optional dependency (the ``fast`` extra): without it the numpy blocks sweep."""

_compiled: Any = None


def kernel_name(n_states: int | None = None) -> str:
    """Return the kernel for a system of ``n_states`` states (None: a large one): ``numba``,
    ``numba-inplace`` or ``numpy``, from `KERNEL_ENV` (``numpy`` if numba does not import)."""
    wanted = os.environ.get(KERNEL_ENV, "auto").strip().lower() or "auto"
    if wanted not in KERNELS:
        raise ValueError(f"{KERNEL_ENV} must be one of {', '.join(KERNELS)}, got {wanted!r}")
    if wanted == "auto":
        wanted = "numba" if n_states is None or n_states >= COMPILED_MIN_STATES else "numpy"
    if wanted == "numpy" or _kernel() is None:
        return "numpy"
    return wanted


def _kernel() -> Any:
    """Return the compiled sweep function, compiling it on first use (None without numba)."""
    global _compiled
    if _compiled is None:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a core dependency
            _compiled = False
            return None
        _compiled = numba.njit(cache=True, nogil=True)(_sweep)
    return _compiled or None


def _sweep(row_length: np.ndarray, row_count: np.ndarray, minimiser: np.ndarray, indices: np.ndarray,
           codes: np.ndarray, table: np.ndarray, constant_codes: np.ndarray, constant_table: np.ndarray,
           bounds: np.ndarray, x: np.ndarray, buffer: np.ndarray, measure: bool, inplace: bool) -> float:
    """One sweep over the blocks ``bounds`` (from 0 to all states); return the largest change (0 unless ``measure``).

    State ``s`` has ``row_count[s]`` rows, row ``r`` has ``row_length[r]`` entries; rows and
    entries are read in storage order, one pass. Entry ``e`` is ``table[codes[e]] *
    x[indices[e]]`` and the constant of row ``r`` is ``constant_table[constant_codes[r]]``:
    the same doubles as the system's ``data`` and ``constant`` (`compact_codes`). Each row is
    summed in entry order plus its constant: the order of `scipy.sparse` products, so the
    values are those of the numpy kernel (a constant 0 added to a sum of non-negative terms
    changes no bit).
    """
    largest = 0.0
    e = 0
    r = 0
    for k in range(bounds.size - 1):
        s0 = bounds[k]
        s1 = bounds[k + 1]
        for s in range(s0, s1):
            q = 0.0
            for _ in range(row_length[r]):
                q += table[codes[e]] * x[indices[e]]
                e += 1
            best = q + constant_table[constant_codes[r]]
            r += 1
            # one loop per player: no test of the player inside the loop over rows
            if minimiser[s]:
                for _ in range(1, row_count[s]):
                    q = 0.0
                    for _ in range(row_length[r]):
                        q += table[codes[e]] * x[indices[e]]
                        e += 1
                    q += constant_table[constant_codes[r]]
                    r += 1
                    if q < best:
                        best = q
            else:
                for _ in range(1, row_count[s]):
                    q = 0.0
                    for _ in range(row_length[r]):
                        q += table[codes[e]] * x[indices[e]]
                        e += 1
                    q += constant_table[constant_codes[r]]
                    r += 1
                    if q > best:
                        best = q
            if inplace:
                if measure:
                    largest = max(largest, abs(best - x[s]))
                x[s] = best
            else:
                buffer[s - s0] = best
        if not inplace:
            for s in range(s0, s1):
                v = buffer[s - s0]
                if measure:
                    largest = max(largest, abs(v - x[s]))
                x[s] = v
    return largest


def compact_codes(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(codes, table)`` with ``table[codes]`` equal to the float64 ``values`` bit for bit.

    Probabilities of a game take few distinct values (6 entries and 7 constants at SC1 100 x
    100), so a one-byte code per entry reads an eighth of the bytes of a float64. The table is
    guessed from a sample and checked on the bit patterns (so that -0.0 and 0.0 stay apart);
    the values the sample missed are added to it.
    """
    bits = np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)
    if bits.size == 0:
        return np.zeros(0, np.uint8), np.zeros(0)
    table = np.unique(bits[:: max(1, bits.size // 4096)])
    codes = np.searchsorted(table, bits)
    missed = table[np.minimum(codes, table.size - 1)] != bits
    if missed.any():
        # values the sample did not see: add them (few, or all values at worst) and code again
        table = np.union1d(table, bits[missed])
        codes = np.searchsorted(table, bits)
    dtype = np.uint8 if table.size <= 2**8 else np.uint16 if table.size <= 2**16 else np.uint32
    return codes.astype(dtype), table.view(np.float64)


def _smallest_unsigned(a: np.ndarray) -> np.ndarray:
    """Return the non-negative integers ``a`` in the narrowest unsigned type that holds them."""
    top = int(a.max(initial=0))
    return a.astype(np.uint8 if top < 2**8 else np.uint16 if top < 2**16 else np.uint32)


@dataclass(eq=False)
class CompiledSweep:
    """A `BellmanSystem` with its Gauss-Seidel blocks ``bounds``, swept by the compiled kernel.

    Reads the system's column indices as they are (an unsigned view, no copy) and keeps the
    rest compact: per entry a one-byte code of its probability (`compact_codes`), per row
    its length and a code of its constant, per state its number of rows, and one buffer of
    a value per state of the largest block for the Jacobi step inside a block. At SC1
    100 x 100 that is about 170 MB read per sweep instead of about 400 MB
    (docs/performance.md).
    """

    system: BellmanSystem
    bounds: np.ndarray
    inplace: bool
    buffer: np.ndarray
    minimiser: np.ndarray
    row_count: np.ndarray
    row_length: np.ndarray
    indices: np.ndarray
    codes: np.ndarray
    table: np.ndarray
    constant_codes: np.ndarray
    constant_table: np.ndarray

    def sweep(self, x: np.ndarray, measure: bool) -> float:
        """Sweep the extended iterate ``x`` (`extended_zeros`) once in place; return the largest change."""
        return float(_kernel()(self.row_length, self.row_count, self.minimiser, self.indices, self.codes, self.table,
                               self.constant_codes, self.constant_table, self.bounds, x, self.buffer, measure,
                               self.inplace))


def compiled_sweep(system: BellmanSystem, bounds: np.ndarray, inplace: bool | None = None) -> CompiledSweep | None:
    """Return the compiled sweep of ``system`` over the blocks ``bounds``, or None to use the numpy kernel."""
    name = kernel_name(system.states.size)
    if name == "numpy":
        return None
    inplace = name == "numba-inplace" if inplace is None else inplace
    m = system.matrix
    bounds = np.asarray(bounds, dtype=np.int64)
    if bounds[0] != 0 or bounds[-1] != system.states.size or np.any(np.diff(bounds) < 0):
        raise ValueError("the blocks of a compiled sweep must cover the states from 0 in order")
    codes, table = compact_codes(m.data)
    constant_codes, constant_table = compact_codes(system.constant)
    return CompiledSweep(system=system, bounds=bounds, inplace=inplace,
                         buffer=np.empty(0 if inplace else int(np.diff(bounds).max(initial=0))),
                         minimiser=np.asarray(system.state_sign < 0),
                         row_count=_smallest_unsigned(system.counts), row_length=_smallest_unsigned(np.diff(m.indptr)),
                         # an unsigned view (no copy): numba then skips its test for negative indices
                         indices=_unsigned(m.indices), codes=codes, table=table,
                         constant_codes=constant_codes, constant_table=constant_table)


def _unsigned(a: np.ndarray) -> np.ndarray:
    """Return the non-negative integer array ``a`` viewed as the unsigned type of its width."""
    return a.view(np.uint32 if a.dtype.itemsize == 4 else np.uint64)
