"""Typed MTBDD (ADD) layer over CUDD, with conversion to and from dd.cudd BDDs.

The symbolic engine solves the abstract game of paper section 5 by value
iteration on multi-terminal BDDs (algebraic decision diagrams, ADDs): values
`V(s)` and transition probabilities `P(s, a, c, s')` are ADDs over the bits of
the state encoding, and one step is
`V(s) = max_a min_c sum_s' P(s, a, c, s') * V(s')`, i.e. `*`, then `exist`
(sum abstraction over s'), then `min_abstract` and `max_abstract`.

Everything heavy runs inside CUDD (via `symgame.symbolic._cudd`): apply,
abstraction, cofactors, permutation.  Python loops over nodes only occur in
conversions (`bdd_to_add`, `add_to_bdd`, `to_dense`, `from_dense`,
`leaf_values`) and cost O(DAG size), never O(minterms).

Reference discipline: each `ADD` object owns exactly one CUDD reference to its
node (taken right after the CUDD call that returned the node, released in
`__del__`), and keeps its `AddManager` alive.  `AddManager.close()` checks
that no reference is left (`Cudd_CheckZeroRef`) and quits CUDD.  See
docs/add_layer.md.
"""

from __future__ import annotations

import gc
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from ctypes import POINTER, byref, c_int
from typing import TYPE_CHECKING, Any, Final, Union

import numpy as np
import numpy.typing as npt

from symgame.symbolic._cudd import (
    CUDD_CACHE_SLOTS,
    CUDD_UNIQUE_SLOTS,
    LIB,
    OPS,
    AddError,
    CuddSymbolError,
    int_array,
    libc_free,
    node_array,
)
from symgame.symbolic.dd_adapter import CONST_INDEX, bdd_nodes, index_levels
from symgame.symbolic.dd_adapter import var_names_by_index as dd_names_by_index

if TYPE_CHECKING:
    import dd.cudd

__all__ = [
    "ADD",
    "AddArgumentError",
    "AddError",
    "AddLeakError",
    "AddManager",
    "AddManagerError",
    "CuddCallError",
    "CuddSymbolError",
    "EXACT_EPSILON",
    "add_to_bdd",
    "bdd_to_add",
    "ite",
    "nonzero_to_bdd",
    "threshold_to_bdd",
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

_PLUS: Final = OPS["Cudd_addPlus"]
_TIMES: Final = OPS["Cudd_addTimes"]
_MINUS: Final = OPS["Cudd_addMinus"]
_DIVIDE: Final = OPS["Cudd_addDivide"]
_MAXIMUM: Final = OPS["Cudd_addMaximum"]
_MINIMUM: Final = OPS["Cudd_addMinimum"]
_OR: Final = OPS["Cudd_addOr"]
_NOR: Final = OPS["Cudd_addNor"]
_GREATER: Final = OPS["Cudd_addOneZeroMaximum"]  # [f > g]
_KEEP_GEQ: Final = OPS["Cudd_addThreshold"]  # f if f >= g else 0

Operand = Union["ADD", float]


def _check_index(i: object, what: str = "variable index") -> int:
    """Return `i` as an int after checking it is a non-negative integer."""
    if isinstance(i, bool) or not isinstance(i, numbers.Integral) or int(i) < 0:
        raise AddArgumentError(f"{what} must be a non-negative int, got {i!r}")
    return int(i)


def _check_indices(indices: Iterable[int], what: str = "variable index") -> list[int]:
    """Return `indices` as a list of distinct non-negative ints."""
    result = [_check_index(i, what) for i in indices]
    if len(set(result)) != len(result):
        raise AddArgumentError(f"{what}es must be distinct, got {result}")
    return result


class AddManager:
    """Own one CUDD manager for ADDs: exact constants, no dynamic reordering.

    Variables are identified by their CUDD index; index i sits at level i
    (reordering is off and variables are only appended).  Use as a context
    manager, or call `close()`, to check for leaked references.
    """

    def __init__(
        self,
        n_vars: int = 0,
        *,
        cache_slots: int = CUDD_CACHE_SLOTS,
        max_memory: int = 0,
    ) -> None:
        """Create a manager with `n_vars` variables (more appear on demand)."""
        n_vars = _check_index(n_vars, "n_vars")
        self._lib = LIB
        self._deref = LIB.Cudd_RecursiveDeref  # kept for __del__ at shutdown
        self._live = 0  # ADD objects alive (each owns one reference)
        dd_ptr = LIB.Cudd_Init(n_vars, 0, CUDD_UNIQUE_SLOTS, cache_slots, max_memory)
        if not dd_ptr:
            self._dd: int | None = None
            raise CuddCallError("Cudd_Init returned NULL (out of memory?)")
        self._dd = dd_ptr
        LIB.Cudd_SetEpsilon(dd_ptr, EXACT_EPSILON)
        LIB.Cudd_AutodynDisable(dd_ptr)

    # -- life cycle --------------------------------------------------------

    @property
    def ptr(self) -> int:
        """Return the raw `DdManager *`, raising if the manager is closed."""
        dd_ptr = self._dd
        if dd_ptr is None:
            raise AddManagerError("the AddManager is closed")
        return dd_ptr

    @property
    def closed(self) -> bool:
        """Return whether `close()` has run."""
        return self._dd is None

    @property
    def live_adds(self) -> int:
        """Return how many ADD objects of this manager are alive."""
        return self._live

    def check_zero_ref(self) -> int:
        """Return Cudd_CheckZeroRef: the number of nodes still referenced."""
        return int(self._lib.Cudd_CheckZeroRef(self.ptr))

    def close(self, check: bool = True) -> None:
        """Quit CUDD; with `check`, raise AddLeakError if references remained.

        CUDD is quit even when leaks are found; ADDs still alive then become
        unusable (their operations raise AddManagerError).
        """
        dd_ptr = self._dd
        if dd_ptr is None:
            return
        if self._live:
            gc.collect()  # ADDs that are only cyclic garbage release now
        live = self._live
        zero_ref = int(self._lib.Cudd_CheckZeroRef(dd_ptr))
        self._quit()
        if check and (live or zero_ref):
            raise AddLeakError(
                f"AddManager closed with {live} ADD object(s) still alive and "
                f"{zero_ref} CUDD node(s) still referenced "
                "(Cudd_CheckZeroRef); both should be 0"
            )

    def _quit(self) -> None:
        dd_ptr, self._dd = self._dd, None
        if dd_ptr is not None:
            self._lib.Cudd_Quit(dd_ptr)

    def __enter__(self) -> AddManager:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        # Do not mask an exception in flight with a leak report: its
        # traceback keeps ADDs alive.
        self.close(check=exc_type is None)

    def __del__(self) -> None:
        # ADDs keep their manager alive, so live ADDs remain here only when
        # manager and ADDs die together in a garbage cycle; their finalizers
        # then see the manager closed and skip the deref.
        if getattr(self, "_dd", None) is not None:
            self._quit()

    # -- node plumbing -----------------------------------------------------

    def _wrap(self, node: int | None, op: str) -> ADD:
        """Take the one reference of a fresh CUDD result and return its ADD."""
        if not node:
            self._raise_null(op)
        self._lib.Cudd_Ref(node)
        obj = object.__new__(ADD)
        obj._mgr = self
        obj._node = node
        self._live += 1
        return obj

    def _raise_null(self, op: str) -> None:
        code = int(self._lib.Cudd_ReadErrorCode(self.ptr))
        self._lib.Cudd_ClearErrorCode(self.ptr)
        name = _CUDD_ERRORS[code] if 0 <= code < len(_CUDD_ERRORS) else str(code)
        raise CuddCallError(f"{op} returned NULL, CUDD error code {name}")

    def _coerce(self, x: Operand) -> ADD:
        """Return `x` as an ADD of this manager (numbers become constants)."""
        if isinstance(x, ADD):
            if x._mgr is not self:
                raise AddManagerError("cannot combine ADDs of different AddManagers")
            return x
        if isinstance(x, numbers.Real):
            return self.constant(float(x))
        raise TypeError(f"expected an ADD or a real number, got {type(x).__name__}")

    def _apply(self, op: int, f: ADD, g: Operand, name: str) -> ADD:
        g = self._coerce(g)
        return self._wrap(self._lib.Cudd_addApply(self.ptr, op, f._node, g._node), name)

    def _apply_r(self, op: int, f: Operand, g: ADD, name: str) -> ADD:
        f = self._coerce(f)
        return self._wrap(self._lib.Cudd_addApply(self.ptr, op, f._node, g._node), name)

    # -- variables ---------------------------------------------------------

    @property
    def n_vars(self) -> int:
        """Return the number of variables CUDD currently has."""
        return int(self._lib.Cudd_ReadSize(self.ptr))

    def ensure_vars(self, n: int) -> None:
        """Make sure variables 0 .. n-1 exist."""
        n = _check_index(n, "number of variables")
        if n > self.n_vars:
            # BDD projection functions are owned by the manager: no Ref.
            if not self._lib.Cudd_bddIthVar(self.ptr, n - 1):
                self._raise_null("Cudd_bddIthVar")

    def level_of(self, i: int) -> int:
        """Return the level (position in the order) of variable `i`."""
        i = _check_index(i)
        self.ensure_vars(i + 1)
        return int(self._lib.Cudd_ReadPerm(self.ptr, i))

    def reordering_enabled(self) -> bool:
        """Return whether CUDD's dynamic reordering is on (it never should be)."""
        method = c_int(0)
        return bool(self._lib.Cudd_ReorderingStatus(self.ptr, byref(method)))

    # -- constructors ------------------------------------------------------

    def constant(self, v: float) -> ADD:
        """Return the constant ADD with value `v` (NaN is refused)."""
        v = float(v)
        if math.isnan(v):
            raise AddArgumentError("ADD constants must not be NaN")
        return self._wrap(self._lib.Cudd_addConst(self.ptr, v + 0.0), "Cudd_addConst")

    @property
    def zero(self) -> ADD:
        """Return the constant 0 (a new ADD object each time)."""
        return self._wrap(self._lib.Cudd_ReadZero(self.ptr), "Cudd_ReadZero")

    @property
    def one(self) -> ADD:
        """Return the constant 1 (a new ADD object each time)."""
        return self._wrap(self._lib.Cudd_ReadOne(self.ptr), "Cudd_ReadOne")

    def var(self, i: int) -> ADD:
        """Return the 0/1 ADD of variable `i` (1 where x_i is true)."""
        i = _check_index(i)
        return self._wrap(self._lib.Cudd_addIthVar(self.ptr, i), "Cudd_addIthVar")

    def cube(self, assignment: Mapping[int, bool] | Iterable[int]) -> ADD:
        """Return the 0/1 ADD of a conjunction of literals.

        `assignment` maps variable index to its phase; a plain iterable of
        indices means all positive.
        """
        if isinstance(assignment, Mapping):
            items = [(_check_index(i), bool(b)) for i, b in assignment.items()]
        else:
            items = [(i, True) for i in _check_indices(assignment)]
        if not items:
            return self.one
        self.ensure_vars(max(i for i, _ in items) + 1)
        # Top level first: Cudd_addComputeCube builds from the last entry up,
        # so each step puts a variable above the partial cube, O(1) each.
        items.sort(key=lambda item: self._lib.Cudd_ReadPerm(self.ptr, item[0]))
        variables = [self.var(i) for i, _ in items]  # referenced while in use
        result = self._lib.Cudd_addComputeCube(
            self.ptr,
            node_array([v._node for v in variables]),
            int_array([int(b) for _, b in items]),
            len(items),
        )
        return self._wrap(result, "Cudd_addComputeCube")

    def ite(self, cond: ADD, then: Operand, else_: Operand) -> ADD:
        """Return `then` where the 0/1 ADD `cond` is 1, `else_` where it is 0."""
        cond = self._coerce(cond)
        then, else_ = self._coerce(then), self._coerce(else_)
        node = self._lib.Cudd_addIte(self.ptr, cond._node, then._node, else_._node)
        return self._wrap(node, "Cudd_addIte")

    def from_dense(self, values: npt.ArrayLike, var_indices: Sequence[int]) -> ADD:
        """Return the ADD whose value table over `var_indices` is `values`.

        `values` has shape (2,) * k; axis j is variable `var_indices[j]`, and
        index 0 on it means that variable is false.  Built bottom-up one level
        at a time with numpy: O(2^k) array work plus one CUDD call per node.
        """
        indices = _check_indices(var_indices)
        arr = np.asarray(values, dtype=float)
        k = len(indices)
        if arr.shape != (2,) * k:
            raise AddArgumentError(
                f"values must have shape {(2,) * k} for {k} variables, got {arr.shape}"
            )
        if np.isnan(arr).any():
            raise AddArgumentError("ADD values must not be NaN")
        if k == 0:
            return self.constant(float(arr))
        self.ensure_vars(max(indices) + 1)
        order = sorted(range(k), key=lambda j: self.level_of(indices[j]))
        flat = np.transpose(arr, order).reshape(-1)  # last axis = bottom level
        leaf_values, ids = np.unique(flat, return_inverse=True)
        # `owned` holds every intermediate node as an ADD, so that CUDD's
        # garbage collector (which may run inside any call) cannot free it.
        owned: list[ADD] = [self.constant(float(v)) for v in leaf_values]
        ids = ids.astype(np.int64)
        for axis in reversed(order):
            lo, hi = ids[0::2], ids[1::2]
            split = lo != hi
            new_ids = lo.copy()
            if split.any():
                width = len(owned)  # every id is < width: pack (lo, hi) in one int
                codes, inverse = np.unique(lo[split] * width + hi[split], return_inverse=True)
                x = self.var(indices[axis])
                base = len(owned)
                for code in codes.tolist():
                    lo_id, hi_id = divmod(code, width)
                    owned.append(x.ite(owned[hi_id], owned[lo_id]))
                new_ids[split] = base + inverse.reshape(-1)
            ids = new_ids
        return owned[int(ids[0])]


class ADD:
    """One CUDD ADD node, holding exactly one CUDD reference.

    Create ADDs through `AddManager` methods, never directly.  `==` and
    `hash` compare the represented functions (CUDD nodes are canonical);
    pointwise comparisons are `equal`, `greater`, ... and return 0/1 ADDs.
    """

    __slots__ = ("_mgr", "_node", "__weakref__")
    _mgr: AddManager
    _node: int

    def __new__(cls, *args: Any, **kwargs: Any) -> ADD:
        raise TypeError("create ADDs through AddManager methods")

    def __del__(self) -> None:
        mgr = self._mgr
        dd_ptr = mgr._dd
        if dd_ptr is None:  # manager already quit: nothing to release
            return
        mgr._deref(dd_ptr, self._node)
        mgr._live -= 1

    # -- identity ----------------------------------------------------------

    @property
    def manager(self) -> AddManager:
        """Return the manager this ADD belongs to."""
        return self._mgr

    @property
    def node(self) -> int:
        """Return the raw `DdNode *` (valid while this object lives)."""
        self._mgr.ptr  # raises if closed
        return self._node

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ADD):
            return NotImplemented
        return other._mgr is self._mgr and other._node == self._node

    def __hash__(self) -> int:
        return hash(self._node)

    def __copy__(self) -> ADD:
        return self  # immutable; a field-wise copy would share the reference

    def __deepcopy__(self, memo: dict[int, Any]) -> ADD:
        return self

    def __reduce__(self) -> Any:
        raise TypeError("ADDs live in one CUDD manager and cannot be pickled")

    def __bool__(self) -> bool:
        raise TypeError(
            "an ADD has no truth value; compare with ==, or use is_constant/value"
        )

    def __repr__(self) -> str:
        if self._mgr.closed:
            return "<ADD of a closed manager>"
        if self.is_constant:
            return f"<ADD constant {self.value!r}>"
        return f"<ADD dag_size={self.dag_size()} support={list(self.support())}>"

    # -- arithmetic (pointwise) --------------------------------------------

    def __add__(self, other: Operand) -> ADD:
        return self._mgr._apply(_PLUS, self, other, "Cudd_addPlus")

    __radd__ = __add__

    def __mul__(self, other: Operand) -> ADD:
        return self._mgr._apply(_TIMES, self, other, "Cudd_addTimes")

    __rmul__ = __mul__

    def __sub__(self, other: Operand) -> ADD:
        return self._mgr._apply(_MINUS, self, other, "Cudd_addMinus")

    def __rsub__(self, other: Operand) -> ADD:
        return self._mgr._apply_r(_MINUS, other, self, "Cudd_addMinus")

    def __truediv__(self, other: Operand) -> ADD:
        return self._mgr._apply(_DIVIDE, self, other, "Cudd_addDivide")

    def __rtruediv__(self, other: Operand) -> ADD:
        return self._mgr._apply_r(_DIVIDE, other, self, "Cudd_addDivide")

    def __neg__(self) -> ADD:
        mgr = self._mgr
        return mgr._wrap(mgr._lib.Cudd_addNegate(mgr.ptr, self._node), "Cudd_addNegate")

    def maximum(self, other: Operand) -> ADD:
        """Return the pointwise maximum max(f, g)."""
        return self._mgr._apply(_MAXIMUM, self, other, "Cudd_addMaximum")

    def minimum(self, other: Operand) -> ADD:
        """Return the pointwise minimum min(f, g)."""
        return self._mgr._apply(_MINIMUM, self, other, "Cudd_addMinimum")

    def abs(self) -> ADD:
        """Return the pointwise absolute value |f| = max(f, -f)."""
        return self.maximum(-self)

    def keep_at_least(self, t: Operand) -> ADD:
        """Return f where f >= t, and 0 elsewhere (Cudd_addThreshold)."""
        return self._mgr._apply(_KEEP_GEQ, self, t, "Cudd_addThreshold")

    def ite(self, then: Operand, else_: Operand) -> ADD:
        """Return `then` where this 0/1 ADD is 1 and `else_` where it is 0."""
        return self._mgr.ite(self, then, else_)

    # -- comparisons and logic: results are 0/1 ADDs -------------------------

    def greater(self, other: Operand) -> ADD:
        """Return [f > g]."""
        return self._mgr._apply(_GREATER, self, other, "Cudd_addOneZeroMaximum")

    def less(self, other: Operand) -> ADD:
        """Return [f < g]."""
        return self._mgr._apply_r(_GREATER, other, self, "Cudd_addOneZeroMaximum")

    def greater_equal(self, other: Operand) -> ADD:
        """Return [f >= g] = not [g > f]."""
        return self.less(other).logical_not()

    def less_equal(self, other: Operand) -> ADD:
        """Return [f <= g] = not [f > g]."""
        return self.greater(other).logical_not()

    def equal(self, other: Operand) -> ADD:
        """Return [f == g] = nor([f > g], [g > f])."""
        return self.greater(other)._nor(self.less(other))

    def not_equal(self, other: Operand) -> ADD:
        """Return [f != g] = or([f > g], [g > f])."""
        return self.greater(other).logical_or(self.less(other))

    def equal_const(self, c: float) -> ADD:
        """Return [f == c]."""
        return self.equal(c)

    def threshold(self, t: float) -> ADD:
        """Return [f >= t]."""
        return self.greater_equal(t)

    def strict_threshold(self, t: float) -> ADD:
        """Return [f > t]."""
        return self.greater(t)

    def interval(self, lo: float, hi: float) -> ADD:
        """Return [lo <= f <= hi] = nor([lo > f], [f > hi])."""
        return self.less(lo)._nor(self.greater(hi))

    def nonzero(self) -> ADD:
        """Return [f != 0]."""
        return self.logical_not().logical_not()

    def logical_not(self) -> ADD:
        """Return [f == 0] (Cudd_addCmpl): the complement of a 0/1 ADD."""
        mgr = self._mgr
        return mgr._wrap(mgr._lib.Cudd_addCmpl(mgr.ptr, self._node), "Cudd_addCmpl")

    def logical_and(self, other: Operand) -> ADD:
        """Return the conjunction of two 0/1 ADDs (their product)."""
        return self * other

    def logical_or(self, other: Operand) -> ADD:
        """Return the disjunction of two 0/1 ADDs (Cudd_addOr)."""
        return self._mgr._apply(_OR, self, other, "Cudd_addOr")

    def _nor(self, other: ADD) -> ADD:
        return self._mgr._apply(_NOR, self, other, "Cudd_addNor")

    # -- abstraction -------------------------------------------------------

    def _abstract(self, fn_name: str, variables: Iterable[int] | ADD) -> ADD:
        mgr = self._mgr
        if isinstance(variables, ADD):
            # a cube prepared once by the caller (`AddManager.cube`): a loop that
            # abstracts the same variables every sweep need not build it again
            cube = mgr._coerce(variables)
        else:
            cube = mgr.cube(_check_indices(variables))
        fn = getattr(mgr._lib, fn_name)
        return mgr._wrap(fn(mgr.ptr, self._node, cube._node), fn_name)

    def exist(self, variables: Iterable[int] | ADD) -> ADD:
        """Return the sum over all values of `variables` (sum_x f).

        `variables` is an iterable of indices, or their positive cube from
        `AddManager.cube` (built once when the same sum is taken repeatedly).
        """
        return self._abstract("Cudd_addExistAbstract", variables)

    def univ_abstract(self, variables: Iterable[int]) -> ADD:
        """Return the product over all values of `variables` (prod_x f)."""
        return self._abstract("Cudd_addUnivAbstract", variables)

    def or_abstract(self, variables: Iterable[int]) -> ADD:
        """Return the disjunction over `variables` of a 0/1 ADD (exists_x f)."""
        return self._abstract("Cudd_addOrAbstract", variables)

    def _extremum_abstract(self, op: int, name: str, variables: Iterable[int]) -> ADD:
        # CUDD has no max/min abstraction.  For each variable x in the
        # support: f := op(f|x=0, f|x=1), all in C.  Two ways:
        # * top-down, when every abstracted variable lies above every other
        #   support variable (max_value, or action bits on top of the order):
        #   while f's top variable is abstracted, f := op(else, then) -- the
        #   cofactors are f's children (Cudd_T/Cudd_E, no call that builds
        #   nodes), so each variable costs one apply;
        # * otherwise bottom level first: two Cudd_Cofactor calls and one apply
        #   per variable, each O(|f|) in practice (the cofactors then touch only
        #   the part of f above the variable).
        # Both give the same ADD (max and min are exact and associative).
        mgr = self._mgr
        wanted = set(_check_indices(variables))
        if not wanted:
            return mgr._wrap(self._node, "copy")
        support = self.support()
        todo = [i for i in support if i in wanted]
        if not todo:
            return mgr._wrap(self._node, "copy")
        deepest = max(mgr.level_of(i) for i in todo)
        kept = [mgr.level_of(i) for i in support if i not in wanted]
        if not kept or deepest < min(kept):
            return self._extremum_top_down(op, name, wanted)
        # Bottom level first: the cofactors then touch only the lower part.
        todo.sort(key=mgr.level_of, reverse=True)
        f = self
        for i in todo:
            pos = mgr.var(i)
            neg = pos.logical_not()
            f1 = mgr._wrap(mgr._lib.Cudd_Cofactor(mgr.ptr, f._node, pos._node), "Cudd_Cofactor")
            f0 = mgr._wrap(mgr._lib.Cudd_Cofactor(mgr.ptr, f._node, neg._node), "Cudd_Cofactor")
            f = mgr._apply(op, f0, f1, name)
        return f

    def _extremum_top_down(self, op: int, name: str, wanted: set[int]) -> ADD:
        """Return op-abstraction over `wanted`, which must lie above all other support vars."""
        mgr = self._mgr
        lib = mgr._lib
        f = self
        while not lib.Cudd_IsConstant(f._node) and int(lib.Cudd_NodeReadIndex(f._node)) in wanted:
            node = f._node
            # the children stay referenced through f while they are wrapped
            high = mgr._wrap(lib.Cudd_T(node), "Cudd_T")
            low = mgr._wrap(lib.Cudd_E(node), "Cudd_E")
            f = mgr._apply(op, low, high, name)
        if f is self:
            return mgr._wrap(self._node, "copy")
        return f

    def max_abstract(self, variables: Iterable[int]) -> ADD:
        """Return max over all values of `variables` of f."""
        return self._extremum_abstract(_MAXIMUM, "Cudd_addMaximum", variables)

    def min_abstract(self, variables: Iterable[int]) -> ADD:
        """Return min over all values of `variables` of f."""
        return self._extremum_abstract(_MINIMUM, "Cudd_addMinimum", variables)

    # -- substitution ------------------------------------------------------

    def cofactor(self, assignment: Mapping[int, bool]) -> ADD:
        """Return f with the variables of `assignment` fixed to its values."""
        mgr = self._mgr
        cube = mgr.cube(assignment)
        return mgr._wrap(mgr._lib.Cudd_Cofactor(mgr.ptr, self._node, cube._node), "Cudd_Cofactor")

    def permute(self, perm: Sequence[int] | Mapping[int, int]) -> ADD:
        """Return f with variable i renamed to perm[i] (a bijection).

        A sequence gives perm[i] for i = 0 .. len-1; a mapping gives only the
        moved variables.  Unlisted variables stay put.
        """
        mgr = self._mgr
        items = perm.items() if isinstance(perm, Mapping) else enumerate(perm)
        moves = {_check_index(i): _check_index(p) for i, p in items}
        size = max([mgr.n_vars, *[i + 1 for i in moves], *[p + 1 for p in moves.values()]])
        mgr.ensure_vars(size)
        full = list(range(size))
        for i, p in moves.items():
            full[i] = p
        if sorted(full) != list(range(size)):
            raise AddArgumentError(
                f"permute needs a bijection on variable indices, got {dict(moves)}; "
                "use swap() to exchange two sets of variables"
            )
        node = mgr._lib.Cudd_addPermute(mgr.ptr, self._node, int_array(full))
        return mgr._wrap(node, "Cudd_addPermute")

    def swap(self, x_vars: Sequence[int], y_vars: Sequence[int]) -> ADD:
        """Return f with variables x_vars[k] and y_vars[k] exchanged."""
        mgr = self._mgr
        xs, ys = _check_indices(x_vars), _check_indices(y_vars)
        if len(xs) != len(ys) or set(xs) & set(ys):
            raise AddArgumentError(
                f"swap needs two disjoint lists of equal length, got {xs} and {ys}"
            )
        if not xs:
            return mgr._wrap(self._node, "copy")
        x_adds, y_adds = [mgr.var(i) for i in xs], [mgr.var(i) for i in ys]
        node = mgr._lib.Cudd_addSwapVariables(
            mgr.ptr,
            self._node,
            node_array([v._node for v in x_adds]),
            node_array([v._node for v in y_adds]),
            len(xs),
        )
        return mgr._wrap(node, "Cudd_addSwapVariables")

    def compose(self, substitution: Mapping[int, ADD]) -> ADD:
        """Return f with each variable i replaced by the 0/1 ADD substitution[i]."""
        mgr = self._mgr
        subs = {_check_index(i): mgr._coerce(g) for i, g in substitution.items()}
        if subs:
            mgr.ensure_vars(max(subs) + 1)
        vector = [subs[i] if i in subs else mgr.var(i) for i in range(mgr.n_vars)]
        node = mgr._lib.Cudd_addVectorCompose(
            mgr.ptr, self._node, node_array([g._node for g in vector])
        )
        return mgr._wrap(node, "Cudd_addVectorCompose")

    # -- inspection --------------------------------------------------------

    @property
    def is_constant(self) -> bool:
        """Return whether f is a constant."""
        self._mgr.ptr
        return bool(self._mgr._lib.Cudd_IsConstant(self._node))

    @property
    def value(self) -> float:
        """Return the value of a constant ADD."""
        if not self.is_constant:
            raise AddArgumentError(
                f"value is only defined for constant ADDs, this one has support "
                f"{list(self.support())}"
            )
        return float(self._mgr._lib.Cudd_V(self._node))

    def dag_size(self) -> int:
        """Return the number of nodes, constants included."""
        self._mgr.ptr
        return int(self._mgr._lib.Cudd_DagSize(self._node))

    def count_leaves(self) -> int:
        """Return the number of distinct constant nodes reachable from f."""
        self._mgr.ptr
        return int(self._mgr._lib.Cudd_CountLeaves(self._node))

    def support(self) -> tuple[int, ...]:
        """Return the sorted indices of the variables f depends on."""
        mgr = self._mgr
        array = POINTER(c_int)()
        n = mgr._lib.Cudd_SupportIndices(mgr.ptr, self._node, byref(array))
        if n < 0:
            mgr._raise_null("Cudd_SupportIndices")
        try:
            return tuple(sorted(array[k] for k in range(n)))
        finally:
            if array:
                libc_free(array)

    def count_minterm(self, n_vars: int) -> float:
        """Return the number of assignments to `n_vars` variables where f != 0.

        The support of f must lie within those `n_vars` variables.
        """
        mgr = self._mgr
        n_vars = _check_index(n_vars, "n_vars")
        support = self.support()
        if len(support) > n_vars:
            raise AddArgumentError(
                f"f depends on {len(support)} variables {list(support)}, more than "
                f"n_vars={n_vars}"
            )
        count = float(mgr._lib.Cudd_CountMinterm(mgr.ptr, self._node, n_vars))
        if count < 0:
            mgr._raise_null("Cudd_CountMinterm")
        return count

    def eval(self, assignment: Mapping[int, bool]) -> float:
        """Return f at `assignment`, which must fix every support variable."""
        mgr = self._mgr
        missing = [i for i in self.support() if i not in assignment]
        if missing:
            raise AddArgumentError(
                f"eval needs values for the support variables {missing}"
            )
        inputs = [0] * mgr.n_vars
        for i, b in assignment.items():
            i = _check_index(i)
            if i < len(inputs):
                inputs[i] = int(bool(b))
        leaf = mgr._lib.Cudd_Eval(mgr.ptr, self._node, int_array(inputs))
        return float(mgr._lib.Cudd_V(leaf))

    def equal_sup_norm(self, other: ADD, tol: float) -> bool:
        """Return whether everywhere f == g or |f - g| < tol (Cudd_EqualSupNorm)."""
        mgr = self._mgr
        other = mgr._coerce(other)
        return bool(mgr._lib.Cudd_EqualSupNorm(mgr.ptr, self._node, other._node, float(tol), 0))

    def _nodes(self) -> Iterable[int]:
        """Yield every node reachable from f once (Python loop over the DAG)."""
        lib = self._mgr._lib
        self._mgr.ptr
        seen = {self._node}
        stack = [self._node]
        while stack:
            node = stack.pop()
            yield node
            if not lib.Cudd_IsConstant(node):
                for child in (lib.Cudd_T(node), lib.Cudd_E(node)):
                    if child not in seen:
                        seen.add(child)
                        stack.append(child)

    def leaf_values(self) -> list[float]:
        """Return the sorted distinct values of f (traversal, O(DAG size))."""
        lib = self._mgr._lib
        return sorted(float(lib.Cudd_V(n)) for n in self._nodes() if lib.Cudd_IsConstant(n))

    def max_value(self) -> float:
        """Return max over all assignments of f."""
        return self.max_abstract(self.support()).value

    def min_value(self) -> float:
        """Return min over all assignments of f."""
        return self.min_abstract(self.support()).value

    def to_dense(self, var_indices: Sequence[int]) -> np.ndarray:
        """Return the value table of f over `var_indices`, shape (2,) * k.

        Axis j is variable var_indices[j] (index 0 = false); the support of f
        must lie within var_indices.  O(2^k) numpy work, top-down by level.
        """
        mgr = self._mgr
        lib = mgr._lib
        indices = _check_indices(var_indices)
        outside = [i for i in self.support() if i not in set(indices)]
        if outside:
            raise AddArgumentError(
                f"f depends on variables {outside} outside var_indices {indices}"
            )
        k = len(indices)
        order = sorted(range(k), key=lambda j: mgr.level_of(indices[j]))
        current = np.array([self._node], dtype=np.uint64)
        for axis in order:
            var = indices[axis]
            nodes, inverse = np.unique(current, return_inverse=True)
            lo = np.empty_like(nodes)
            hi = np.empty_like(nodes)
            for pos, node in enumerate(nodes.tolist()):
                if not lib.Cudd_IsConstant(node) and lib.Cudd_NodeReadIndex(node) == var:
                    lo[pos], hi[pos] = lib.Cudd_E(node), lib.Cudd_T(node)
                else:
                    lo[pos] = hi[pos] = node
            inverse = inverse.reshape(-1)
            current = np.stack([lo[inverse], hi[inverse]], axis=1).reshape(-1)
        nodes, inverse = np.unique(current, return_inverse=True)
        values = np.array([lib.Cudd_V(n) for n in nodes.tolist()], dtype=float)
        table = values[inverse.reshape(-1)].reshape((2,) * k)
        # axes of `table` are in level order; put them back in var_indices order
        return np.transpose(table, np.argsort(order)) if k else table.reshape(())


def ite(cond: ADD, then: Operand, else_: Operand) -> ADD:
    """Return `then` where the 0/1 ADD `cond` is 1 and `else_` where it is 0."""
    return cond._mgr.ite(cond, then, else_)


# -- conversion to and from dd.cudd BDDs -----------------------------------


def bdd_to_add(mgr: AddManager, u: dd.cudd.Function) -> ADD:
    """Return the 0/1 ADD of the dd.cudd BDD `u`; BDD var index i is ADD var i.

    The one BDD -> ADD conversion of the symbolic engine. The BDD is read through raw
    CUDD node pointers (`symgame.symbolic.dd_adapter.bdd_nodes`), and one raw
    ``Cudd_addIte`` is made per needed (node, polarity), lowest BDD level first:
    O(DAG size) CUDD calls. Every intermediate result is referenced straight away (CUDD
    may collect garbage inside any call) and released once the root is wrapped as an
    `ADD`, so the one-reference-per-ADD discipline holds on return.
    """
    nodes = bdd_nodes(u)
    index, then_, else_, neg = nodes.index, nodes.then, nodes.else_, nodes.neg
    n = len(index)
    # parents before children: sort by the BDD's level (index order unless dd reordered)
    level = index_levels(u.bdd, {i for i in index if i != CONST_INDEX})
    level[CONST_INDEX] = CONST_INDEX
    by_level = sorted(range(n), key=lambda i: level[index[i]])
    need = [0] * n  # bit q set: the polarity-q function of node i is needed
    need[0] = 1 << nodes.root_neg
    for i in by_level:
        m = need[i]
        if m and index[i] != CONST_INDEX:
            need[then_[i]] |= m
            need[else_[i]] |= (((m & 1) << 1) | (m >> 1)) if neg[i] else m
    lib = mgr._lib
    dd_ptr = mgr.ptr
    pos = [0] * n  # raw ADD node of polarity 0 / 1
    inv = [0] * n
    owned: list[int] = []
    variables: dict[int, int] = {}
    try:
        for i in reversed(by_level):
            m = need[i]
            if not m:
                continue
            if index[i] == CONST_INDEX:
                pos[i] = lib.Cudd_ReadOne(dd_ptr)
                inv[i] = lib.Cudd_ReadZero(dd_ptr)
                continue
            var = variables.get(index[i])
            if var is None:
                var = lib.Cudd_addIthVar(dd_ptr, index[i])
                if not var:
                    mgr._raise_null("Cudd_addIthVar")
                lib.Cudd_Ref(var)
                owned.append(var)
                variables[index[i]] = var
            t, e = then_[i], else_[i]
            if neg[i]:
                children = ((pos, pos, inv), (inv, inv, pos))
            else:
                children = ((pos, pos, pos), (inv, inv, inv))
            for q, (out, hi_tab, lo_tab) in enumerate(children):
                if m >> q & 1:
                    r = lib.Cudd_addIte(dd_ptr, var, hi_tab[t], lo_tab[e])
                    if not r:
                        mgr._raise_null("Cudd_addIte")
                    lib.Cudd_Ref(r)
                    owned.append(r)
                    out[i] = r
        root = inv[0] if nodes.root_neg else pos[0]
        return mgr._wrap(root, "Cudd_addIte")
    finally:
        for r in owned:
            lib.Cudd_RecursiveDeref(dd_ptr, r)


def add_to_bdd(
    f: ADD,
    bdd: dd.cudd.BDD,
    var_names_by_index: Mapping[int, str] | Sequence[str] | None = None,
) -> dd.cudd.Function:
    """Return the dd.cudd BDD of the 0/1 ADD `f`.

    ADD variable i becomes the BDD variable `var_names_by_index[i]` (default:
    the dd variable whose CUDD index is i).  Memoised over ADD nodes, one
    `bdd.ite` per node.  Raises AddArgumentError on a leaf other than 0 or 1.
    """
    names: Mapping[int, str] | Sequence[str]
    names = dd_names_by_index(bdd) if var_names_by_index is None else var_names_by_index
    mgr = f._mgr
    lib = mgr._lib
    mgr.ptr
    memo: dict[int, dd.cudd.Function] = {}
    bdd_vars: dict[int, dd.cudd.Function] = {}
    stack = [f._node]
    while stack:
        node = stack[-1]
        if node in memo:
            stack.pop()
            continue
        if lib.Cudd_IsConstant(node):
            value = lib.Cudd_V(node)
            if value not in (0.0, 1.0):
                raise AddArgumentError(
                    f"add_to_bdd needs a 0/1 ADD, found leaf value {value}; "
                    "use nonzero_to_bdd or threshold_to_bdd"
                )
            memo[node] = bdd.true if value == 1.0 else bdd.false
            stack.pop()
            continue
        t, e = lib.Cudd_T(node), lib.Cudd_E(node)
        pending = [c for c in (t, e) if c not in memo]
        if pending:
            stack.extend(pending)
            continue
        stack.pop()
        index = int(lib.Cudd_NodeReadIndex(node))
        if index not in bdd_vars:
            try:
                name = names[index]
            except (KeyError, IndexError):
                raise AddArgumentError(
                    f"ADD variable {index} has no BDD variable name in {names!r}"
                ) from None
            bdd_vars[index] = bdd.var(name)
        memo[node] = bdd.ite(bdd_vars[index], memo[t], memo[e])
    return memo[f._node]


def nonzero_to_bdd(
    f: ADD,
    bdd: dd.cudd.BDD,
    var_names_by_index: Mapping[int, str] | Sequence[str] | None = None,
) -> dd.cudd.Function:
    """Return the BDD of the set where f != 0."""
    return add_to_bdd(f.nonzero(), bdd, var_names_by_index)


def threshold_to_bdd(
    f: ADD,
    t: float,
    bdd: dd.cudd.BDD,
    var_names_by_index: Mapping[int, str] | Sequence[str] | None = None,
    *,
    strict: bool = False,
) -> dd.cudd.Function:
    """Return the BDD of the set where f >= t (f > t if `strict`)."""
    g = f.strict_threshold(t) if strict else f.threshold(t)
    return add_to_bdd(g, bdd, var_names_by_index)

