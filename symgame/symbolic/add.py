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

The layer is four modules, one job each: this one constructs ADDs (the manager, its
references, constants, variables, cubes, ``ite``) and converts between dd BDDs and ADDs;
`symgame.symbolic.add_ops` holds the pointwise arithmetic, comparisons, abstraction and
substitution, `symgame.symbolic.add_tables` the leaf walks and dense tables (`ADD` and
`AddManager` inherit both), `symgame.symbolic.add_errors` the errors and argument checks.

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
from typing import TYPE_CHECKING, Any, Union

from symgame.symbolic._cudd import (
    CUDD_CACHE_SLOTS,
    CUDD_UNIQUE_SLOTS,
    LIB,
    AddError,
    CuddSymbolError,
    int_array,
    libc_free,
    node_array,
)
from symgame.symbolic.add_errors import (
    EXACT_EPSILON,
    AddArgumentError,
    AddLeakError,
    AddManagerError,
    CuddCallError,
    check_index,
    check_indices,
    cudd_error_name,
)
from symgame.symbolic.add_ops import AddOps
from symgame.symbolic.add_tables import AddTables, ManagerTables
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


Operand = Union["ADD", float]


class AddManager(ManagerTables):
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
        n_vars = check_index(n_vars, "n_vars")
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
        name = cudd_error_name(code)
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
        n = check_index(n, "number of variables")
        if n > self.n_vars:
            # BDD projection functions are owned by the manager: no Ref.
            if not self._lib.Cudd_bddIthVar(self.ptr, n - 1):
                self._raise_null("Cudd_bddIthVar")

    def level_of(self, i: int) -> int:
        """Return the level (position in the order) of variable `i`."""
        i = check_index(i)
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
        i = check_index(i)
        return self._wrap(self._lib.Cudd_addIthVar(self.ptr, i), "Cudd_addIthVar")

    def cube(self, assignment: Mapping[int, bool] | Iterable[int]) -> ADD:
        """Return the 0/1 ADD of a conjunction of literals.

        `assignment` maps variable index to its phase; a plain iterable of
        indices means all positive.
        """
        if isinstance(assignment, Mapping):
            items = [(check_index(i), bool(b)) for i, b in assignment.items()]
        else:
            items = [(i, True) for i in check_indices(assignment)]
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


class ADD(AddOps, AddTables):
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
        n_vars = check_index(n_vars, "n_vars")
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
            i = check_index(i)
            if i < len(inputs):
                inputs[i] = int(bool(b))
        leaf = mgr._lib.Cudd_Eval(mgr.ptr, self._node, int_array(inputs))
        return float(mgr._lib.Cudd_V(leaf))

    def equal_sup_norm(self, other: ADD, tol: float) -> bool:
        """Return whether everywhere f == g or |f - g| < tol (Cudd_EqualSupNorm)."""
        mgr = self._mgr
        other = mgr._coerce(other)
        return bool(mgr._lib.Cudd_EqualSupNorm(mgr.ptr, self._node, other._node, float(tol), 0))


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

