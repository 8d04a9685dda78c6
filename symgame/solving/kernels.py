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

The kernel is chosen by ``SYMGAME_KERNEL`` (`KERNEL_ENV`): ``numpy`` by default (the
compiled sweep did not pay at 100 x 100, docs/performance.md), ``numba`` or
``numba-inplace`` always compiled, ``auto`` compiled from `COMPILED_MIN_STATES` states on.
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
"""Environment variable choosing the sweep kernel: one of `KERNELS` (default ``numpy``)."""

KERNELS = ("auto", "numba", "numba-inplace", "numpy")
"""``numba``: compiled, Jacobi inside a block (bit for bit the numpy kernel); ``numba-inplace``:
compiled, true Gauss-Seidel inside a block; ``numpy``: `symgame.solving.bellman.Block`;
``auto``: ``numba`` for systems of at least `COMPILED_MIN_STATES` states, else ``numpy``."""

COMPILED_MIN_STATES = 200_000
"""``auto`` compiles from this many undecided states on. Importing numba and loading the
cached kernel costs about 115 MB and 1-3 s per process (docs/performance.md), more than
the kernel saves on a small game; both kernels give the same values bit for bit.

The default is ``numpy``: measured side by side at SC1 100 x 100 the compiled sweep is
not faster (both are bound by memory bandwidth there; docs/performance.md), so numba is
an optional dependency (the ``fast`` extra) rather than a core one."""

_compiled: Any = None


def kernel_name(n_states: int | None = None) -> str:
    """Return the kernel for a system of ``n_states`` states (None: a large one): ``numba``,
    ``numba-inplace`` or ``numpy``, from `KERNEL_ENV` (``numpy`` if numba does not import)."""
    wanted = os.environ.get(KERNEL_ENV, "numpy").strip().lower() or "numpy"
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


def _sweep(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, constant: np.ndarray,
           starts: np.ndarray, minimiser: np.ndarray, bounds: np.ndarray, x: np.ndarray,
           buffer: np.ndarray, measure: bool, inplace: bool) -> float:
    """One sweep over the blocks ``bounds`` of the system's states; return the largest change (0 unless ``measure``).

    ``starts`` has one entry more than there are states (the end of the last one's rows).
    Each row is ``sum_e data[e] x[indices[e]]`` in entry order plus its constant: the
    order of `scipy.sparse` products, so the values are those of the numpy kernel (a
    constant 0 added to a sum of non-negative terms changes no bit).
    """
    largest = 0.0
    for k in range(bounds.size - 1):
        s0 = bounds[k]
        s1 = bounds[k + 1]
        for s in range(s0, s1):
            r0 = starts[s]
            r1 = starts[s + 1]
            q = 0.0
            for e in range(indptr[r0], indptr[r0 + 1]):
                q += data[e] * x[indices[e]]
            best = q + constant[r0]
            # one loop per player: no test of the player inside the loop over rows
            if minimiser[s]:
                for r in range(r0 + 1, r1):
                    q = 0.0
                    for e in range(indptr[r], indptr[r + 1]):
                        q += data[e] * x[indices[e]]
                    q += constant[r]
                    if q < best:
                        best = q
            else:
                for r in range(r0 + 1, r1):
                    q = 0.0
                    for e in range(indptr[r], indptr[r + 1]):
                        q += data[e] * x[indices[e]]
                    q += constant[r]
                    if q > best:
                        best = q
            if inplace:
                if measure:
                    largest = max(largest, abs(best - x[s]))
                x[s] = best
            else:
                buffer[s] = best
        if not inplace:
            for s in range(s0, s1):
                if measure:
                    largest = max(largest, abs(buffer[s] - x[s]))
                x[s] = buffer[s]
    return largest


@dataclass(eq=False)
class CompiledSweep:
    """A `BellmanSystem` with its Gauss-Seidel blocks ``bounds``, swept by the compiled kernel.

    Holds references to the system's arrays (no copy of the matrix) and one buffer of a
    value per state for the Jacobi step inside a block.
    """

    system: BellmanSystem
    bounds: np.ndarray
    inplace: bool
    buffer: np.ndarray
    minimiser: np.ndarray
    starts: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray

    def sweep(self, x: np.ndarray, measure: bool) -> float:
        """Sweep the extended iterate ``x`` (`extended_zeros`) once in place; return the largest change."""
        return float(_kernel()(self.indptr, self.indices, self.system.matrix.data, self.system.constant, self.starts,
                               self.minimiser, self.bounds, x, self.buffer, measure, self.inplace))


def compiled_sweep(system: BellmanSystem, bounds: np.ndarray, inplace: bool | None = None) -> CompiledSweep | None:
    """Return the compiled sweep of ``system`` over the blocks ``bounds``, or None to use the numpy kernel."""
    name = kernel_name(system.states.size)
    if name == "numpy":
        return None
    inplace = name == "numba-inplace" if inplace is None else inplace
    m = system.matrix
    return CompiledSweep(system=system, bounds=np.asarray(bounds, dtype=np.int64), inplace=inplace,
                         buffer=np.empty(0 if inplace else system.states.size),
                         minimiser=np.asarray(system.state_sign < 0),
                         starts=np.append(system.starts, m.shape[0]).astype(np.int64),
                         # unsigned views (no copy): numba then skips its test for negative indices
                         indptr=_unsigned(m.indptr), indices=_unsigned(m.indices))


def _unsigned(a: np.ndarray) -> np.ndarray:
    """Return the non-negative integer array ``a`` viewed as the unsigned type of its width."""
    return a.view(np.uint32 if a.dtype.itemsize == 4 else np.uint64)
