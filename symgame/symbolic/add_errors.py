"""The ADD layer's errors, exact-constant epsilon and argument checks.

Part of the typed ADD layer over CUDD (docs/add_layer.md); it implements no section of
docs/semantics.md. `symgame.symbolic.add`, `symgame.symbolic.add_ops` and
`symgame.symbolic.add_tables` share these; `symgame.symbolic.add` re-exports the errors.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Final

from symgame.symbolic._cudd import AddError

__all__ = [
    "EXACT_EPSILON",
    "AddArgumentError",
    "AddLeakError",
    "AddManagerError",
    "CuddCallError",
    "check_index",
    "check_indices",
    "cudd_error_name",
]


class AddArgumentError(AddError, ValueError):
    """An argument to an ADD operation is out of range or malformed."""


class AddManagerError(AddError):
    """The manager is closed, or ADDs of two different managers were mixed."""


class AddLeakError(AddError):
    """CUDD references were still held when the manager was closed."""


class CuddCallError(AddError):
    """A CUDD call returned NULL (out of memory, invalid argument, ...)."""


# Smallest positive double.  CUDD merges two constants a, b when a == b or
# |a - b| < epsilon, and maps |v| < epsilon to 0.  With epsilon 0 the second
# rule never fires, so -0.0 (e.g. from 0 - f, which CUDD computes by negating
# leaves) becomes a constant node distinct from the zero node, and every
# operator that tests `f == zero` by pointer (times, cmpl, ite, ...) then
# misbehaves.  With the smallest subnormal, |a - b| < eps holds iff a == b
# (IEEE subtraction is exact near 0), so comparison stays exact and -0.0
# folds into 0.0.
EXACT_EPSILON: Final = math.ulp(0.0)

# Cudd_ErrorType, cudd.h (CUDD 3.0).
_CUDD_ERRORS: Final = (
    "CUDD_NO_ERROR",
    "CUDD_MEMORY_OUT",
    "CUDD_TOO_MANY_NODES",
    "CUDD_MAX_MEM_EXCEEDED",
    "CUDD_TIMEOUT_EXPIRED",
    "CUDD_TERMINATION",
    "CUDD_INVALID_ARG",
    "CUDD_INTERNAL_ERROR",
)


def cudd_error_name(code: int) -> str:
    """Return the name of CUDD error code ``code`` (``Cudd_ReadErrorCode``), or the number."""
    return _CUDD_ERRORS[code] if 0 <= code < len(_CUDD_ERRORS) else str(code)


def check_index(i: object, what: str = "variable index") -> int:
    """Return `i` as an int after checking it is a non-negative integer."""
    if isinstance(i, bool) or not isinstance(i, numbers.Integral) or int(i) < 0:
        raise AddArgumentError(f"{what} must be a non-negative int, got {i!r}")
    return int(i)


def check_indices(indices: Iterable[int], what: str = "variable index") -> list[int]:
    """Return `indices` as a list of distinct non-negative ints."""
    result = [check_index(i, what) for i in indices]
    if len(set(result)) != len(result):
        raise AddArgumentError(f"{what}es must be distinct, got {result}")
    return result
