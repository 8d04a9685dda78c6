"""Pointwise arithmetic, comparisons, logic, abstraction and substitution of ADDs.

Part of the typed ADD layer over CUDD (docs/add_layer.md); it implements no section of
docs/semantics.md, but gives the operations of the symbolic value iteration of paper
section 5 (`*`, `exist`, `min_abstract`, `max_abstract`). Every operation is one or a
few CUDD calls (apply, abstraction, cofactor, permutation) on `symgame.symbolic.add.ADD`,
which inherits them from `AddOps`; no Python loop visits nodes here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Final, Self

from symgame.symbolic._cudd import OPS, int_array, node_array
from symgame.symbolic.add_errors import AddArgumentError, check_index, check_indices

__all__ = ["AddOps"]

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


class AddOps:
    """The operations of `symgame.symbolic.add.ADD` that build new ADDs with CUDD calls.

    A mixin: ``_mgr`` is the ADD's `symgame.symbolic.add.AddManager` and ``_node`` its
    referenced CUDD node (both set by the manager).
    """

    __slots__ = ()
    _mgr: Any
    _node: int

    # -- arithmetic (pointwise) --------------------------------------------

    def __add__(self, other: Self | float) -> Self:
        return self._mgr._apply(_PLUS, self, other, "Cudd_addPlus")

    __radd__ = __add__

    def __mul__(self, other: Self | float) -> Self:
        return self._mgr._apply(_TIMES, self, other, "Cudd_addTimes")

    __rmul__ = __mul__

    def __sub__(self, other: Self | float) -> Self:
        return self._mgr._apply(_MINUS, self, other, "Cudd_addMinus")

    def __rsub__(self, other: Self | float) -> Self:
        return self._mgr._apply_r(_MINUS, other, self, "Cudd_addMinus")

    def __truediv__(self, other: Self | float) -> Self:
        return self._mgr._apply(_DIVIDE, self, other, "Cudd_addDivide")

    def __rtruediv__(self, other: Self | float) -> Self:
        return self._mgr._apply_r(_DIVIDE, other, self, "Cudd_addDivide")

    def __neg__(self) -> Self:
        mgr = self._mgr
        return mgr._wrap(mgr._lib.Cudd_addNegate(mgr.ptr, self._node), "Cudd_addNegate")

    def maximum(self, other: Self | float) -> Self:
        """Return the pointwise maximum max(f, g)."""
        return self._mgr._apply(_MAXIMUM, self, other, "Cudd_addMaximum")

    def minimum(self, other: Self | float) -> Self:
        """Return the pointwise minimum min(f, g)."""
        return self._mgr._apply(_MINIMUM, self, other, "Cudd_addMinimum")

    def abs(self) -> Self:
        """Return the pointwise absolute value |f| = max(f, -f)."""
        return self.maximum(-self)

    def keep_at_least(self, t: Self | float) -> Self:
        """Return f where f >= t, and 0 elsewhere (Cudd_addThreshold)."""
        return self._mgr._apply(_KEEP_GEQ, self, t, "Cudd_addThreshold")

    def ite(self, then: Self | float, else_: Self | float) -> Self:
        """Return `then` where this 0/1 ADD is 1 and `else_` where it is 0."""
        return self._mgr.ite(self, then, else_)

    # -- comparisons and logic: results are 0/1 ADDs -------------------------

    def greater(self, other: Self | float) -> Self:
        """Return [f > g]."""
        return self._mgr._apply(_GREATER, self, other, "Cudd_addOneZeroMaximum")

    def less(self, other: Self | float) -> Self:
        """Return [f < g]."""
        return self._mgr._apply_r(_GREATER, other, self, "Cudd_addOneZeroMaximum")

    def greater_equal(self, other: Self | float) -> Self:
        """Return [f >= g] = not [g > f]."""
        return self.less(other).logical_not()

    def less_equal(self, other: Self | float) -> Self:
        """Return [f <= g] = not [f > g]."""
        return self.greater(other).logical_not()

    def equal(self, other: Self | float) -> Self:
        """Return [f == g] = nor([f > g], [g > f])."""
        return self.greater(other)._nor(self.less(other))

    def not_equal(self, other: Self | float) -> Self:
        """Return [f != g] = or([f > g], [g > f])."""
        return self.greater(other).logical_or(self.less(other))

    def equal_const(self, c: float) -> Self:
        """Return [f == c]."""
        return self.equal(c)

    def threshold(self, t: float) -> Self:
        """Return [f >= t]."""
        return self.greater_equal(t)

    def strict_threshold(self, t: float) -> Self:
        """Return [f > t]."""
        return self.greater(t)

    def interval(self, lo: float, hi: float) -> Self:
        """Return [lo <= f <= hi] = nor([lo > f], [f > hi])."""
        return self.less(lo)._nor(self.greater(hi))

    def nonzero(self) -> Self:
        """Return [f != 0]."""
        return self.logical_not().logical_not()

    def logical_not(self) -> Self:
        """Return [f == 0] (Cudd_addCmpl): the complement of a 0/1 ADD."""
        mgr = self._mgr
        return mgr._wrap(mgr._lib.Cudd_addCmpl(mgr.ptr, self._node), "Cudd_addCmpl")

    def logical_and(self, other: Self | float) -> Self:
        """Return the conjunction of two 0/1 ADDs (their product)."""
        return self * other

    def logical_or(self, other: Self | float) -> Self:
        """Return the disjunction of two 0/1 ADDs (Cudd_addOr)."""
        return self._mgr._apply(_OR, self, other, "Cudd_addOr")

    def _nor(self, other: Self) -> Self:
        return self._mgr._apply(_NOR, self, other, "Cudd_addNor")

    # -- abstraction -------------------------------------------------------

    def _abstract(self, fn_name: str, variables: Iterable[int] | Self) -> Self:
        mgr = self._mgr
        if isinstance(variables, type(self)):
            # a cube prepared once by the caller (`AddManager.cube`): a loop that
            # abstracts the same variables every sweep need not build it again
            cube = mgr._coerce(variables)
        else:
            cube = mgr.cube(check_indices(variables))
        fn = getattr(mgr._lib, fn_name)
        return mgr._wrap(fn(mgr.ptr, self._node, cube._node), fn_name)

    def exist(self, variables: Iterable[int] | Self) -> Self:
        """Return the sum over all values of `variables` (sum_x f).

        `variables` is an iterable of indices, or their positive cube from
        `AddManager.cube` (built once when the same sum is taken repeatedly).
        """
        return self._abstract("Cudd_addExistAbstract", variables)

    def univ_abstract(self, variables: Iterable[int]) -> Self:
        """Return the product over all values of `variables` (prod_x f)."""
        return self._abstract("Cudd_addUnivAbstract", variables)

    def or_abstract(self, variables: Iterable[int]) -> Self:
        """Return the disjunction over `variables` of a 0/1 ADD (exists_x f)."""
        return self._abstract("Cudd_addOrAbstract", variables)

    def _extremum_abstract(self, op: int, name: str, variables: Iterable[int]) -> Self:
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
        wanted = set(check_indices(variables))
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

    def _extremum_top_down(self, op: int, name: str, wanted: set[int]) -> Self:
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

    def max_abstract(self, variables: Iterable[int]) -> Self:
        """Return max over all values of `variables` of f."""
        return self._extremum_abstract(_MAXIMUM, "Cudd_addMaximum", variables)

    def min_abstract(self, variables: Iterable[int]) -> Self:
        """Return min over all values of `variables` of f."""
        return self._extremum_abstract(_MINIMUM, "Cudd_addMinimum", variables)

    # -- substitution ------------------------------------------------------

    def cofactor(self, assignment: Mapping[int, bool]) -> Self:
        """Return f with the variables of `assignment` fixed to its values."""
        mgr = self._mgr
        cube = mgr.cube(assignment)
        return mgr._wrap(mgr._lib.Cudd_Cofactor(mgr.ptr, self._node, cube._node), "Cudd_Cofactor")

    def permute(self, perm: Sequence[int] | Mapping[int, int]) -> Self:
        """Return f with variable i renamed to perm[i] (a bijection).

        A sequence gives perm[i] for i = 0 .. len-1; a mapping gives only the
        moved variables.  Unlisted variables stay put.
        """
        mgr = self._mgr
        items = perm.items() if isinstance(perm, Mapping) else enumerate(perm)
        moves = {check_index(i): check_index(p) for i, p in items}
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

    def swap(self, x_vars: Sequence[int], y_vars: Sequence[int]) -> Self:
        """Return f with variables x_vars[k] and y_vars[k] exchanged."""
        mgr = self._mgr
        xs, ys = check_indices(x_vars), check_indices(y_vars)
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

    def compose(self, substitution: Mapping[int, Self]) -> Self:
        """Return f with each variable i replaced by the 0/1 ADD substitution[i]."""
        mgr = self._mgr
        subs = {check_index(i): mgr._coerce(g) for i, g in substitution.items()}
        if subs:
            mgr.ensure_vars(max(subs) + 1)
        vector = [subs[i] if i in subs else mgr.var(i) for i in range(mgr.n_vars)]
        node = mgr._lib.Cudd_addVectorCompose(
            mgr.ptr, self._node, node_array([g._node for g in vector])
        )
        return mgr._wrap(node, "Cudd_addVectorCompose")
