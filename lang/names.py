"""Names and positions: constants, expressions, the one namespace, cells and nodes.

Checks docs/language.md "const NAME = EXPR;", "Expressions", "Cell sets" and "Names"
(one namespace for constants, movers, regions, nodes and the robot; statements that may
appear once), with the command-line overrides of constants, and turns a written cell or
node into the cell of docs/semantics.md section 1 (a node ``i`` of a graph world is the
cell ``(i, 0)``, section 10.4).
"""

from __future__ import annotations

import operator
import re

from lang import syntax as S
from lang.check_state import CheckerPart, Item, where
from lang.errors import (
    DuplicateNameError,
    InvalidValueError,
    OverrideError,
    PlacementError,
    StructureError,
    UnknownNameError,
)
from lang.limits import MAX_LITERAL_DIGITS, MAX_MAGNITUDE
from lang.parse import keywords
from symgame.model import Cell

_INTEGER_TEXT = re.compile(r"[+-]?[0-9]+\Z")


class NameChecks(CheckerPart):
    """Constants, expressions, names and cells of one checker run (a mixin of `lang.check`)."""
    declared_constants: dict[str, S.ConstStmt]
    overrides: dict[str, int]

    def _parse_overrides(self, overrides: dict[str, int | str]) -> dict[str, int]:
        """Return the overrides as integers, checking that each names a constant."""
        result: dict[str, int] = {}
        for name, value in overrides.items():
            if name not in self.declared_constants:
                if self.declared_constants:
                    known = "the constants are: " + ", ".join(self.declared_constants)
                else:
                    known = "the scenario declares no constants"
                raise OverrideError(name, value, f"unknown constant '{name}'; {known}")
            if isinstance(value, str):
                text = value.strip()
                if not _INTEGER_TEXT.match(text):
                    raise OverrideError(name, value, f"expected an integer, got {value!r}")
                if len(text.lstrip("+-0")) > MAX_LITERAL_DIGITS:  # int() of a huge text is slow
                    raise OverrideError(name, value[:20] + "...",
                                        f"longer than {MAX_LITERAL_DIGITS} digits (the limit)")
                value = int(text)
            elif isinstance(value, bool):
                raise OverrideError(name, value, f"expected an integer, got {value!r}")
            else:
                try:  # any integral number (int, numpy.int64, ...), nothing that would be rounded
                    value = operator.index(value)
                except TypeError:
                    raise OverrideError(name, value, f"expected an integer, got {value!r}") from None
            if abs(value) > MAX_MAGNITUDE:
                raise OverrideError(name, value, f"{value} is beyond the limit of +-{MAX_MAGNITUDE:,}")
            result[name] = value
        return result

    def _known_constants(self) -> str:
        if not self.state.constants:
            return "no constants are declared before this point"
        return "the known constants are: " + ", ".join(self.state.constants)

    def _lookup(self, ref: S.NameRef) -> int:
        """Return the value of a constant declared before ``ref``."""
        st = self.state
        if ref.name in st.constants:
            return st.constants[ref.name]
        later = self.declared_constants.get(ref.name)
        if later is not None and ref.name not in st.names:
            raise UnknownNameError(
                f"constant '{ref.name}' is used before its declaration at "
                f"{where(later.name.span)}; {self._known_constants()}",
                ref.span,
            )
        if later is not None and st.names.get(ref.name, ("", None))[1] == later.name.span:
            raise UnknownNameError(
                f"constant '{ref.name}' cannot refer to itself; {self._known_constants()}",
                ref.span,
            )
        if ref.name in st.names:
            kind = st.names[ref.name][0]
            raise UnknownNameError(
                f"'{ref.name}' is {kind}, not a constant; {self._known_constants()}",
                ref.span,
            )
        raise UnknownNameError(
            f"unknown name '{ref.name}'; {self._known_constants()}", ref.span
        )

    def integer(self, expr: S.Expr, hint: str = "") -> int:
        """Return the integer value of ``expr``; ``/`` rounds toward minus infinity.

        Every intermediate value must stay within ``+-MAX_MAGNITUDE``: repeated squaring
        of constants would otherwise build integers of millions of digits.
        """
        value = self._evaluate(expr, hint)
        if abs(value) > MAX_MAGNITUDE:
            raise InvalidValueError(
                f"the value {value} is beyond the limit of +-{MAX_MAGNITUDE:,} for any "
                "number in a scenario",
                expr.span,
            )
        return value

    def _evaluate(self, expr: S.Expr, hint: str) -> int:
        """Return the value of ``expr``, its operands checked by `integer`."""
        if isinstance(expr, S.IntLit):
            return expr.value
        if isinstance(expr, S.DecimalLit):
            raise InvalidValueError(f"expected an integer, got {expr.text}{hint}", expr.span)
        if isinstance(expr, S.NameRef):
            return self._lookup(expr)
        if isinstance(expr, S.Neg):
            return -self.integer(expr.operand, hint)
        left = self.integer(expr.left, hint)
        right = self.integer(expr.right, hint)
        if expr.op == "+":
            return left + right
        if expr.op == "-":
            return left - right
        if expr.op == "*":
            return left * right
        if right == 0:
            raise InvalidValueError(
                f"division by zero: the divisor evaluates to 0 (dividend {left})",
                expr.right.span,
            )
        return left // right  # floor division, as documented: -7 / 2 == -4

    def _check_names(self, expr: S.Expr) -> None:
        """Check that ``expr`` uses only known constants, without evaluating it."""
        if isinstance(expr, S.NameRef):
            self._lookup(expr)
        elif isinstance(expr, S.Neg):
            self._check_names(expr.operand)
        elif isinstance(expr, S.BinOp):
            self._check_names(expr.left)
            self._check_names(expr.right)

    def _cell(self, cell: S.CellExpr | S.NodeCell) -> Cell:
        if isinstance(cell, S.NodeCell):
            return (self._node(cell.name, cell.span), 0)
        if self.nodes is not None:
            raise PlacementError("this scenario is a graph world: name a node instead of a cell (x, y)", cell.span)
        return (self.integer(cell.x), self.integer(cell.y))

    def _node(self, name: str, span: S.Span) -> int:
        """Return the number of the node called ``name`` (docs/semantics.md section 10.4)."""
        if self.nodes is None:
            raise UnknownNameError(f"'{name}' is not a cell: this scenario has a grid, write a cell (x, y) "
                                   "(node names exist only in a 'graph' world)", span)
        if name not in self.nodes:
            known = ", ".join(list(self.nodes)[:20]) + (", ..." if len(self.nodes) > 20 else "")
            raise UnknownNameError(f"unknown node '{name}'; the nodes are: {known}", span)
        return self.nodes[name]

    def _items(self, cells: S.CellSet) -> list[Item]:
        """Evaluate the items of a cell set (corners only: the grid is not known yet)."""
        items: list[Item] = []
        for item in cells.items:
            if isinstance(item, S.RectExpr) and self.nodes is not None:
                raise PlacementError("'rect' needs a grid; in a graph world list the nodes", item.span)
            if isinstance(item, (S.CellExpr, S.NodeCell)):
                x, y = self._cell(item)
                items.append(Item(x, y, x, y, item.span, item.span, item.span))
                continue
            x1, y1 = self._cell(item.corner1)
            x2, y2 = self._cell(item.corner2)
            if x1 > x2 or y1 > y2:
                raise InvalidValueError(
                    "rect corners must go from top-left to bottom-right "
                    f"(x1 <= x2 and y1 <= y2), got ({x1}, {y1}) to ({x2}, {y2})",
                    item.span,
                )
            items.append(Item(x1, y1, x2, y2, item.span, item.corner1.span, item.corner2.span))
        return items

    def _declare(self, name: str, kind: str, span: S.Span, note: str = "") -> None:
        """Enter ``name`` into the one namespace shared by every kind of name."""
        if name in keywords():
            raise DuplicateNameError(
                f"'{name}' is a keyword and cannot be used as a name{note}", span
            )
        previous = self.state.names.get(name)
        if previous is not None:
            raise DuplicateNameError(
                f"duplicate name '{name}'{note}: already declared as {previous[0]} "
                f"at {where(previous[1])}",
                span,
            )
        self.state.names[name] = (kind, span)

    def _once(self, keyword: str, span: S.Span) -> None:
        """Record a statement that may appear at most once."""
        first = self.state.once.get(keyword)
        if first is not None:
            raise StructureError(
                f"repeated '{keyword}' statement: it may appear only once "
                f"(the first is at {where(first)})",
                span,
            )
        self.state.once[keyword] = span

    def _stmt_ScenarioStmt(self, st: S.ScenarioStmt) -> None:
        self._once("scenario", st.span)
        self.state.name = st.name

    def _stmt_ConstStmt(self, st: S.ConstStmt) -> None:
        name = st.name.text
        self._declare(name, "a constant", st.name.span)
        if name in self.overrides:
            if st.default is not None:
                self._check_names(st.default)
            value = self.overrides[name]
        elif st.default is None:
            raise InvalidValueError(
                f"constant '{name}' has no value: give one on the command line "
                f"with -c {name}=<integer>",
                st.name.span,
            )
        else:
            value = self.integer(st.default)
        self.state.constants[name] = value
