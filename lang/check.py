"""Give a parsed scenario its meaning: the second pass, producing `symgame.model.Scenario`.

The checker evaluates constants (with command-line overrides) and expressions, checks
names, and establishes every invariant that `symgame.model.Scenario` promises to the
engines (docs/semantics.md sections 1-4 and 7): cells on the grid; starts, goals, movers,
cameras and region cells free; every goal cell reachable by R (R turns in place and steps
forward, so it reaches exactly the free cells 4-connected to its start); unique names;
disjoint regions; at least one mover and one goal; ``view_range >= 0``; a field of view
in 90, 180, 270, 360 (docs/semantics.md section 10.3).

It works in two steps. The first walks the statements in source order, evaluating each
expression with the constants declared before it and checking what a statement can check
on its own (repeats, names, ranges). The second, once the grid is known, places the
cells. The first error found is raised; see docs/language.md for the full list.
"""

from __future__ import annotations

import itertools
import operator
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from scipy import ndimage

from lang import syntax as S
from lang.errors import (
    DuplicateNameError,
    InvalidValueError,
    OverrideError,
    PlacementError,
    StructureError,
    UnknownNameError,
)
from lang.limits import MAX_GRID_CELLS, MAX_LITERAL_DIGITS, MAX_MAGNITUDE
from lang.parse import keywords
from symgame.model import (
    FIELDS_OF_VIEW,
    Cell,
    Comparison,
    Heading,
    Mover,
    Movement,
    MoverRule,
    Refinement,
    Region,
    Robot,
    Scenario,
    Specification,
    ViewShape,
    WorldGraph,
)

DEFAULT_VIEW_RANGE = 3
"""The view range when a scenario has no ``view`` statement (the paper's r = 3)."""

DEFAULT_ROBOT_NAME = "R"
"""The robot's name when ``robot at ...`` gives none; it is taken in the namespace."""

Overrides = Mapping[str, int | str]

_INTEGER_TEXT = re.compile(r"[+-]?[0-9]+\Z")


def check(file: S.ScenarioFile, overrides: Overrides | None = None) -> Scenario:
    """Return the `Scenario` that ``file`` describes, with ``overrides`` for constants.

    ``overrides`` maps constant names to integers or to the strings given on the command
    line (``-c W=50`` gives ``{"W": "50"}``). Raise a `lang.errors.LanguageError`
    subclass for the first error found.
    """
    return _Checker(file, dict(overrides or {})).run()


# ----- evaluated pieces ----------------------------------------------------------------


@dataclass(frozen=True)
class _Item:
    """One evaluated cell or rectangle of a cell set, with the spans of its corners."""

    x1: int
    y1: int
    x2: int
    y2: int
    span: S.Span
    corner1: S.Span
    corner2: S.Span

    def describe(self) -> str:
        """Return the item as it would be written, for messages."""
        if (self.x1, self.y1) == (self.x2, self.y2):
            return f"cell ({self.x1}, {self.y1})"
        return f"rect ({self.x1}, {self.y1}) to ({self.x2}, {self.y2})"

    def cells(self) -> frozenset[Cell]:
        """Return the cells of the item (call only once it is known to be on the grid)."""
        return frozenset(
            itertools.product(range(self.x1, self.x2 + 1), range(self.y1, self.y2 + 1))
        )


@dataclass
class _Placed:
    """A statement's cell set waiting for the grid: its evaluated items."""

    items: list[_Item]
    span: S.Span


@dataclass
class _Map:
    """An evaluated map block."""

    x0: int
    y0: int
    rows: tuple[str, ...]
    span: S.Span


@dataclass
class _State:
    """What the first pass collects."""

    constants: dict[str, int] = field(default_factory=dict)
    names: dict[str, tuple[str, S.Span]] = field(default_factory=dict)
    once: dict[str, S.Span] = field(default_factory=dict)
    name: str | None = None
    grid: tuple[int, int] | None = None
    obstacles: list[_Placed] = field(default_factory=list)
    maps: list[_Map] = field(default_factory=list)
    robot: tuple[str, Cell, S.Span, Heading] | None = None
    robot_movement: Movement = Movement.HEADING
    robot_slip: Fraction = Fraction(0)
    goals: list[_Placed] = field(default_factory=list)
    movers: list[tuple[str, Cell, S.Span, _MoverModel]] = field(default_factory=list)
    view: int = DEFAULT_VIEW_RANGE
    view_shape: ViewShape = ViewShape.SQUARE
    fov: int = 360
    cameras: list[_Placed] = field(default_factory=list)
    regions: list[tuple[str, _Placed]] = field(default_factory=list)
    refinement: Refinement | None = None
    refine_span: S.Span | None = None
    cap: int | None = None
    spec: Specification = field(default_factory=Specification)
    graph: _Graph | None = None
    robot_stmt: S.RobotStmt | None = None
    view_span: S.Span | None = None
    fov_span: S.Span | None = None


@dataclass
class _Graph:
    """A graph block as the first pass evaluates it (docs/semantics.md section 10.4)."""

    span: S.Span
    coords: dict[int, tuple[int, int]] = field(default_factory=dict)
    links: set[tuple[int, int]] = field(default_factory=set)
    labels: list[str] = field(default_factory=list)
    steps: dict[tuple[int, int], tuple[int, S.Span]] = field(default_factory=dict)
    sees: dict[int, tuple[set[int], S.Span]] = field(default_factory=dict)


@dataclass(frozen=True)
class _MoverModel:
    """A mover's movement model as the first pass evaluates it (its target not yet placed)."""

    stay: Fraction = Fraction(0)
    rule: MoverRule | None = None
    weight: Fraction = Fraction(0)
    target: Cell | None = None
    target_span: S.Span | None = None


def _fmt_fraction(value: Fraction) -> str:
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"


def _fmt_cell(cell: Cell) -> str:
    return f"({cell[0]}, {cell[1]})"


def _first(cells: frozenset[Cell] | set[Cell]) -> Cell:
    """Return the first cell in reading order (row by row), for stable messages."""
    return min(cells, key=lambda c: (c[1], c[0]))


def _where(span: S.Span) -> str:
    return f"{span.line}:{span.column}"


class _Checker:
    """One run of the checker over one file."""

    def __init__(self, file: S.ScenarioFile, overrides: dict[str, int | str]):
        self.file = file
        self.state = _State()
        self.declared_constants = {
            st.name.text: st for st in file.statements if isinstance(st, S.ConstStmt)
        }
        self.overrides = self._parse_overrides(overrides)
        # node names are known from the start, so that a cell may name a node declared later
        self.nodes: dict[str, int] | None = None
        for st in file.statements:
            if isinstance(st, S.GraphStmt) and self.nodes is None:
                self.nodes = {}
                for item in st.items:
                    if isinstance(item, S.GraphNode) and item.name.text not in self.nodes:
                        self.nodes[item.name.text] = len(self.nodes)

    # ----- overrides -------------------------------------------------------------------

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

    # ----- expressions -----------------------------------------------------------------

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
                f"{_where(later.name.span)}; {self._known_constants()}",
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

    def _items(self, cells: S.CellSet) -> list[_Item]:
        """Evaluate the items of a cell set (corners only: the grid is not known yet)."""
        items: list[_Item] = []
        for item in cells.items:
            if isinstance(item, S.RectExpr) and self.nodes is not None:
                raise PlacementError("'rect' needs a grid; in a graph world list the nodes", item.span)
            if isinstance(item, (S.CellExpr, S.NodeCell)):
                x, y = self._cell(item)
                items.append(_Item(x, y, x, y, item.span, item.span, item.span))
                continue
            x1, y1 = self._cell(item.corner1)
            x2, y2 = self._cell(item.corner2)
            if x1 > x2 or y1 > y2:
                raise InvalidValueError(
                    "rect corners must go from top-left to bottom-right "
                    f"(x1 <= x2 and y1 <= y2), got ({x1}, {y1}) to ({x2}, {y2})",
                    item.span,
                )
            items.append(_Item(x1, y1, x2, y2, item.span, item.corner1.span, item.corner2.span))
        return items

    # ----- names and once-only statements ----------------------------------------------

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
                f"at {_where(previous[1])}",
                span,
            )
        self.state.names[name] = (kind, span)

    def _once(self, keyword: str, span: S.Span) -> None:
        """Record a statement that may appear at most once."""
        first = self.state.once.get(keyword)
        if first is not None:
            raise StructureError(
                f"repeated '{keyword}' statement: it may appear only once "
                f"(the first is at {_where(first)})",
                span,
            )
        self.state.once[keyword] = span

    # ----- first pass: statements in order ---------------------------------------------

    def run(self) -> Scenario:
        """Check the whole file and return the scenario."""
        for statement in self.file.statements:
            handler = getattr(self, "_stmt_" + type(statement).__name__)
            handler(statement)
        return self._place()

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

    def _stmt_GridStmt(self, st: S.GridStmt) -> None:
        self._once("grid", st.span)
        width = self.integer(st.width)
        height = self.integer(st.height)
        for what, value, expr in (("width", width, st.width), ("height", height, st.height)):
            if value <= 0:
                raise InvalidValueError(
                    f"grid {what} must be a positive integer, got {value}", expr.span
                )
        if width * height > MAX_GRID_CELLS:
            raise InvalidValueError(
                f"a {width} x {height} grid has {width * height:,} cells, more than the limit of "
                f"{MAX_GRID_CELLS:,}; choose a smaller width or height",
                st.span,
            )
        self.state.grid = (width, height)

    def _stmt_ObstacleStmt(self, st: S.ObstacleStmt) -> None:
        self.state.obstacles.append(_Placed(self._items(st.cells), st.span))

    def _stmt_MapStmt(self, st: S.MapStmt) -> None:
        x0, y0 = (0, 0) if st.origin is None else self._cell(st.origin)
        first = st.rows[0]
        for row in st.rows:
            for i, ch in enumerate(row.text):
                if ch not in "#.":
                    col = row.span.column + 1 + i
                    raise InvalidValueError(
                        f"unexpected character {ch!r} in a map row; "
                        "a map row may only contain '#' (obstacle) and '.' (free)",
                        S.Span(row.span.file, row.span.line, col, row.span.line, col + 1),
                    )
            if not row.text:
                raise InvalidValueError(
                    "empty map row; a map row needs at least one cell", row.span
                )
            if len(row.text) != len(first.text):
                raise InvalidValueError(
                    f"map rows must have equal length: this row has {len(row.text)} "
                    f"characters, the first row has {len(first.text)}",
                    row.span,
                )
        self.state.maps.append(_Map(x0, y0, tuple(r.text for r in st.rows), st.span))

    def _stmt_RobotStmt(self, st: S.RobotStmt) -> None:
        self._once("robot", st.span)
        if st.name is None:
            self._declare(
                DEFAULT_ROBOT_NAME, "the robot", st.span,
                note=" (an unnamed robot is called R; name it with 'robot NAME at ...')",
            )
            name = DEFAULT_ROBOT_NAME
        else:
            self._declare(st.name.text, "the robot", st.name.span)
            name = st.name.text
        self.state.robot_stmt = st
        self.state.robot = (name, self._cell(st.start), st.start.span, Heading.E if st.heading is None else st.heading)
        self.state.robot_movement = st.movement
        if st.slip is not None:
            if not 0 <= st.slip.value < 1:
                raise InvalidValueError(
                    f"slip {st.slip.text} is outside [0, 1); the probability that a move "
                    "leaves the robot in place must be at least 0 and below 1",
                    st.slip.span,
                )
            self.state.robot_slip = st.slip.value

    def _stmt_GoalStmt(self, st: S.GoalStmt) -> None:
        self.state.goals.append(_Placed(self._items(st.cells), st.span))

    def _stmt_MoverStmt(self, st: S.MoverStmt) -> None:
        self._declare(st.name.text, "a mover", st.name.span)
        self.state.movers.append((st.name.text, self._cell(st.start), st.start.span, self._mover_model(st)))

    def _probability(self, expr: S.Expr, what: str) -> Fraction:
        """Return the exact probability written as a decimal, an integer or ``a / b`` (section 10.1)."""
        if isinstance(expr, S.DecimalLit):
            value = Fraction(expr.text)
        elif isinstance(expr, S.Neg) and isinstance(expr.operand, S.DecimalLit):
            value = -Fraction(expr.operand.text)
        elif isinstance(expr, S.BinOp) and expr.op == "/":
            hint = " (a probability a/b needs integer a and b)"
            num, den = self.integer(expr.left, hint), self.integer(expr.right, hint)
            if den == 0:
                raise InvalidValueError(f"division by zero in the {what} probability {num}/0", expr.right.span)
            value = Fraction(num, den)
        else:
            value = Fraction(self.integer(expr, " (a probability is a decimal such as 0.25, or a/b)"))
        if not 0 <= value <= 1:
            raise InvalidValueError(
                f"{what} probability {_fmt_fraction(value)} is outside [0, 1]; expected a probability "
                "between 0 and 1", expr.span)
        return value

    def _mover_model(self, st: S.MoverStmt) -> _MoverModel:
        """Return the movement model of the clauses of ``st`` (docs/semantics.md section 10.1)."""
        stay: Fraction | None = None
        rule: tuple[MoverRule, Fraction, Cell | None, S.Span | None, S.Span] | None = None
        for clause in st.clauses:
            value = self._probability(clause.probability, clause.kind)
            if clause.kind == "stay":
                if stay is not None:
                    raise InvalidValueError(f"mover '{st.name.text}' has two 'stay' clauses; give one", clause.span)
                stay = value
                continue
            if rule is not None:
                raise InvalidValueError(
                    f"mover '{st.name.text}' has a second directed rule '{clause.kind}' after "
                    f"'{rule[0].value}' (at {_where(rule[4])}); a mover has at most one of chase, avoid, toward",
                    clause.span)
            target = None if clause.target is None else self._cell(clause.target)
            rule = (MoverRule(clause.kind), value, target,
                    None if clause.target is None else clause.target.span, clause.span)
        stay = Fraction(0) if stay is None else stay
        if rule is None:
            return _MoverModel(stay)
        kind, weight, target, target_span, span = rule
        if stay + weight > 1:
            raise InvalidValueError(
                f"mover '{st.name.text}': stay {_fmt_fraction(stay)} plus {kind.value} {_fmt_fraction(weight)} "
                f"is {_fmt_fraction(stay + weight)}, above 1; the probabilities of a mover's model sum to at most 1",
                span)
        return _MoverModel(stay, kind, weight, target, target_span)

    def _stmt_ViewStmt(self, st: S.ViewStmt) -> None:
        self._once("view", st.span)
        value = self.integer(st.range)
        if value < 0:
            raise InvalidValueError(
                f"view range must be a non-negative integer, got {value}", st.range.span
            )
        self.state.view = value
        self.state.view_span = st.span
        if st.shape is not None:
            self.state.view_shape = st.shape
        if st.fov is not None:
            angle = self.integer(st.fov)
            if angle not in FIELDS_OF_VIEW:
                allowed = ", ".join(str(a) for a in FIELDS_OF_VIEW)
                raise InvalidValueError(
                    f"field of view must be one of {allowed} degrees, got {angle}", st.fov.span
                )
            self.state.fov = angle
            self.state.fov_span = st.fov.span

    def _stmt_GraphStmt(self, st: S.GraphStmt) -> None:
        self._once("graph", st.span)
        graph = _Graph(st.span)
        label_of: dict[str, int] = {}
        for item in st.items:
            if isinstance(item, S.GraphNode):
                self._declare(item.name.text, "a node", item.name.span)
                graph.coords[self._node(item.name.text, item.name.span)] = (self.integer(item.x), self.integer(item.y))
            elif isinstance(item, S.GraphEdge):
                ids = [self._node(n.text, n.span) for n in item.nodes]
                for k, (a, b) in enumerate(zip(ids, ids[1:])):
                    if a == b:
                        raise InvalidValueError(f"edge from node '{item.nodes[k].text}' to itself; a mover edge "
                                                "joins two different nodes (a mover never stays by an edge)",
                                                item.nodes[k + 1].span)
                    graph.links.add((min(a, b), max(a, b)))
            elif isinstance(item, S.GraphAction):
                label = item.label.text
                if label not in label_of:
                    label_of[label] = len(graph.labels)
                    graph.labels.append(label)
                k = label_of[label]
                for src, dst in item.arrows:
                    a, b = self._node(src.text, src.span), self._node(dst.text, dst.span)
                    if a == b:
                        raise InvalidValueError(
                            f"the robot's edge '{label}' goes from node '{src.text}' to itself; every action of "
                            "the robot moves it to another node (a slip is what leaves it in place)", dst.span)
                    first = graph.steps.get((a, k))
                    if first is not None:
                        raise DuplicateNameError(
                            f"label '{label}' appears twice at node '{src.text}' (first at {_where(first[1])}); "
                            "a label names at most one of R's edges out of a node", src.span)
                    graph.steps[(a, k)] = (b, src.span)
            else:
                a = self._node(item.node.text, item.node.span)
                if a in graph.sees:
                    raise StructureError(f"a second 'sees' list for node '{item.node.text}' (the first is at "
                                         f"{_where(graph.sees[a][1])}); give one list per node", item.span)
                graph.sees[a] = ({self._node(n.text, n.span) for n in item.seen}, item.span)
        self.state.graph = graph

    def _stmt_CameraStmt(self, st: S.CameraStmt) -> None:
        self.state.cameras.append(_Placed(self._items(st.cells), st.span))

    def _stmt_RegionStmt(self, st: S.RegionStmt) -> None:
        name = st.name.text
        self._declare(name, "a region", st.name.span)
        self.state.regions.append(
            (name, _Placed(self._items(st.cells), st.span))
        )

    def _stmt_RefineStmt(self, st: S.RefineStmt) -> None:
        self._once("refine", st.span)
        self.state.refinement = st.kind
        self.state.refine_span = st.span
        if st.cap is not None:
            cap = self.integer(st.cap)
            if cap <= 0:
                raise InvalidValueError(
                    f"history cap must be a positive integer, got {cap}", st.cap.span
                )
            self.state.cap = cap

    def _stmt_SpecStmt(self, st: S.SpecStmt) -> None:
        self._once("spec", st.span)
        if st.threshold is None:
            self.state.spec = Specification(Comparison.QUERY, None)
            return
        expr = st.threshold
        if isinstance(expr, S.DecimalLit):
            value, text = Fraction(expr.text), expr.text
        elif isinstance(expr, S.Neg) and isinstance(expr.operand, S.DecimalLit):
            value, text = -Fraction(expr.operand.text), "-" + expr.operand.text
        else:
            hint = " (a decimal threshold must stand alone, without arithmetic)"
            number = self.integer(expr, hint)
            value, text = Fraction(number), str(number)
        if not 0 <= value <= 1:
            raise InvalidValueError(
                f"threshold {text} is outside [0, 1]; a probability bound must be "
                "between 0 and 1",
                expr.span,
            )
        self.state.spec = Specification(st.comparison, float(value))

    # ----- second pass: placing cells on the grid --------------------------------------

    def _missing(self, message: str) -> StructureError:
        return StructureError(message, self.file.end)

    def _on_grid(self, x: int, y: int, span: S.Span) -> None:
        width, height = self.state.grid  # type: ignore[misc]
        if not (0 <= x < width and 0 <= y < height):
            raise PlacementError(
                f"cell ({x}, {y}) is outside the {width} x {height} grid "
                f"(x must be in 0..{width - 1}, y in 0..{height - 1})",
                span,
            )

    def _expand(self, placed: _Placed) -> list[tuple[_Item, frozenset[Cell]]]:
        """Check that every item of ``placed`` is on the grid and return its cells."""
        result = []
        for item in placed.items:
            self._on_grid(item.x1, item.y1, item.corner1)
            self._on_grid(item.x2, item.y2, item.corner2)
            result.append((item, item.cells()))
        return result

    def _require_free(
        self, what: str, expanded: list[tuple[_Item, frozenset[Cell]]], obstacles: frozenset[Cell]
    ) -> None:
        """Check that no cell of ``expanded`` (the items of a goal or camera) is an obstacle."""
        for item, cells in expanded:
            blocked = cells & obstacles
            if not blocked:
                continue
            if len(cells) == 1:
                problem = f"{what} {item.describe()} is on an obstacle"
            else:
                problem = (
                    f"{what} {item.describe()} contains obstacle cell "
                    f"{_fmt_cell(_first(blocked))}"
                )
            raise PlacementError(f"{problem}; {what} cells must be free", item.span)

    def _place(self) -> Scenario:
        st = self.state
        if st.graph is not None:
            return self._place_graph()
        if st.robot_stmt is not None and st.robot_stmt.heading is None:
            raise PlacementError("the robot needs a heading on a grid: add 'facing N|E|S|W'", st.robot_stmt.span)
        if st.grid is None:
            raise self._missing("missing 'grid' statement, e.g. 'grid 10 x 10;'")
        if st.robot is None:
            raise self._missing("missing 'robot' statement, e.g. 'robot at (0, 0) facing E;'")
        if not st.goals:
            raise self._missing("no goal: add a 'goal' statement, e.g. 'goal (9, 9);'")
        if not st.movers:
            raise self._missing(
                "missing 'mover' statement: a scenario needs at least one moving "
                "obstacle, e.g. 'mover VC at (9, 9);'"
            )
        width, height = st.grid

        obstacles = self._obstacles()

        robot_name, start, start_span, heading = st.robot
        self._on_grid(*start, start_span)
        if start in obstacles:
            raise PlacementError(
                f"robot start {_fmt_cell(start)} is on an obstacle; it must be free",
                start_span,
            )

        goal_parts = [part for placed in st.goals for part in self._expand(placed)]
        self._require_free("goal", goal_parts, obstacles)
        goals = frozenset().union(*(cells for _, cells in goal_parts))
        component = self._component(start, obstacles)
        if st.robot_movement is Movement.COMPASS:
            self._check_compass(component, start, start_span)
        for item, cells in goal_parts:
            xs, ys = np.array(sorted(cells)).T
            cut_off = ~component[ys, xs]
            if cut_off.any():
                cell = _first(set(zip(xs[cut_off].tolist(), ys[cut_off].tolist())))
                raise PlacementError(
                    f"goal cell {_fmt_cell(cell)} cannot be reached by the robot from "
                    f"its start {_fmt_cell(start)}: obstacles cut it off",
                    item.span,
                )

        movers = []
        for name, cell, span, model in st.movers:
            self._on_grid(*cell, span)
            if cell in obstacles:
                raise PlacementError(
                    f"mover '{name}' starts at {_fmt_cell(cell)}, which is an obstacle; "
                    "it must start on a free cell",
                    span,
                )
            if cell == start:
                raise PlacementError(
                    f"mover '{name}' starts at {_fmt_cell(cell)}, the robot's start: "
                    "the scenario would begin with a collision",
                    span,
                )
            if model.target is not None:
                assert model.target_span is not None
                self._on_grid(*model.target, model.target_span)
                if model.target in obstacles:
                    raise PlacementError(
                        f"mover '{name}' heads toward {_fmt_cell(model.target)}, which is an obstacle; "
                        "a 'toward' target must be a free cell",
                        model.target_span,
                    )
            movers.append(Mover(name, cell, stay=model.stay, rule=model.rule, weight=model.weight,
                                target=model.target))

        camera_parts = [part for placed in st.cameras for part in self._expand(placed)]
        self._require_free("camera", camera_parts, obstacles)
        cameras = frozenset().union(*(cells for _, cells in camera_parts))

        regions = self._regions(obstacles)
        self._check_refinement(regions, obstacles)
        if st.robot_movement is Movement.COMPASS and st.robot_slip != 0 and st.fov != 360:
            # docs/language.md: a slip would turn R and change its view; not built yet
            raise InvalidValueError(f"slip {st.robot_slip} with a compass robot and fov {st.fov} is not supported "
                                    "yet; use slip 0, fov 360 or a heading robot", st.fov_span)

        return Scenario(
            width=width,
            height=height,
            obstacles=obstacles,
            robot=Robot(start=start, heading=heading, goals=goals, name=robot_name,
                        movement=st.robot_movement, slip=st.robot_slip),
            movers=tuple(movers),
            view_range=st.view,
            view_shape=st.view_shape,
            fov=st.fov,
            cameras=cameras,
            regions=regions,
            refinement=st.refinement,
            history_cap=st.cap,
            spec=st.spec,
            name=st.name,
            constants=tuple(st.constants.items()),
        )

    def _place_graph(self) -> Scenario:
        """Return the scenario of a graph world (docs/semantics.md section 10.4)."""
        st = self.state
        graph = st.graph
        assert graph is not None and self.nodes is not None
        if st.grid is not None:
            raise StructureError(f"a scenario has a 'grid' or a 'graph', not both (the grid is at "
                                 f"{_where(st.once['grid'])})", graph.span)
        if st.obstacles or st.maps:
            span = (st.obstacles[0].span if st.obstacles else st.maps[0].span)
            raise StructureError("a graph world has no obstacles or maps: leave the blocked places out of the graph",
                                 span)
        if not self.nodes:
            raise StructureError("the graph has no node: declare them with 'node NAME at (x, y);'", graph.span)
        if st.robot is None:
            raise self._missing("missing 'robot' statement, e.g. 'robot at hall;'")
        if not st.goals:
            raise self._missing("no goal: add a 'goal' statement, e.g. 'goal exit;'")
        if not st.movers:
            raise self._missing("missing 'mover' statement, e.g. 'mover VC at hall;'")
        rs = st.robot_stmt
        assert rs is not None
        if rs.heading is not None:
            raise PlacementError("on a graph R has no heading: its actions are its edge labels; drop 'facing'", rs.span)
        if rs.movement_given:
            raise PlacementError("on a graph R moves along its labelled edges; drop 'moves'", rs.span)
        if st.fov != 360:
            raise InvalidValueError("a graph world has no field of view (R has no heading); drop 'fov'", st.fov_span)
        if graph.sees and st.view_span is not None:
            raise StructureError("this graph gives explicit 'sees' lists, so a 'view' range would not be used; "
                                 "drop the 'view' statement or the 'sees' lists", st.view_span)
        n = len(self.nodes)
        names = tuple(self.nodes)
        robot_name, start, start_span, heading = st.robot
        succ: dict[int, list[int]] = {}
        for (a, _), (b, _) in graph.steps.items():
            succ.setdefault(a, []).append(b)
        goal_parts = [(item, cells) for placed in st.goals for item, cells in ((i, i.cells()) for i in placed.items)]
        goal_nodes = {c[0] for _, cells in goal_parts for c in cells}
        reach, todo = {start[0]}, [start[0]]
        while todo:
            a = todo.pop()
            if a in goal_nodes:
                continue  # the goal is absorbing: R needs no action there and never leaves it
            if a not in succ:
                raise PlacementError(f"the robot can reach node '{names[a]}', which has no edge of the robot "
                                     f"out of it: it would have no action there (add an 'action' edge out of it)",
                                     start_span)
            for b in succ[a]:
                if b not in reach:
                    reach.add(b)
                    todo.append(b)
        for item, cells in goal_parts:
            for c in cells:
                if c[0] not in reach:
                    raise PlacementError(f"goal node '{names[c[0]]}' cannot be reached by the robot from its start "
                                         f"'{names[start[0]]}' along its edges", item.span)
        goals = frozenset().union(*(cells for _, cells in goal_parts))
        movers = []
        for name, cell, span, model in st.movers:
            if cell == start:
                raise PlacementError(f"mover '{name}' starts at node '{names[cell[0]]}', the robot's start: "
                                     "the scenario would begin with a collision", span)
            movers.append(Mover(name, cell, stay=model.stay, rule=model.rule, weight=model.weight,
                                target=model.target))
        cameras = frozenset(c for placed in st.cameras for item in placed.items for c in item.cells())
        st.grid = (n, 1)  # node i is cell (i, 0): the region checks work on this strip
        regions = self._regions(frozenset())
        self._check_refinement(regions, frozenset())
        sees = None
        if graph.sees:
            sees = tuple(frozenset(graph.sees.get(i, (set(), None))[0] | {i}) for i in range(n))
        world_graph = WorldGraph(
            names=names, coords=tuple(graph.coords[i] for i in range(n)), links=tuple(sorted(graph.links)),
            labels=tuple(graph.labels),
            steps=tuple((a, k, b) for (a, k), (b, _) in sorted(graph.steps.items())), sees=sees)
        return Scenario(
            width=n, height=1, obstacles=frozenset(),
            robot=Robot(start=start, heading=heading, goals=goals, name=robot_name,
                        movement=Movement.GRAPH, slip=st.robot_slip),
            movers=tuple(movers), view_range=st.view, view_shape=st.view_shape, fov=360,
            cameras=cameras, regions=regions, refinement=st.refinement, history_cap=st.cap, spec=st.spec,
            name=st.name, constants=tuple(st.constants.items()), graph=world_graph)

    def _obstacles(self) -> frozenset[Cell]:
        """Return the union of the obstacle statements and of the maps' '#' cells."""
        width, height = self.state.grid  # type: ignore[misc]
        cells: set[Cell] = set()
        for placed in self.state.obstacles:
            for _, part in self._expand(placed):
                cells |= part
        for block in self.state.maps:
            w, h = len(block.rows[0]), len(block.rows)
            if block.x0 < 0 or block.y0 < 0 or block.x0 + w > width or block.y0 + h > height:
                raise PlacementError(
                    f"the {w} x {h} map at ({block.x0}, {block.y0}) does not fit the "
                    f"{width} x {height} grid: it covers x in {block.x0}..{block.x0 + w - 1} "
                    f"and y in {block.y0}..{block.y0 + h - 1}, the grid has x in "
                    f"0..{width - 1} and y in 0..{height - 1}",
                    block.span,
                )
            grid = np.array([list(row) for row in block.rows]) == "#"
            ys, xs = np.nonzero(grid)
            cells.update(zip((xs + block.x0).tolist(), (ys + block.y0).tolist()))
        return frozenset(cells)

    def _check_compass(self, component: np.ndarray, start: Cell, span: S.Span) -> None:
        """Reject a compass robot that can reach a cell without a free 4-neighbour (section 10.2).

        Such a robot would have no enabled action there; only the start cell of a walled-in
        robot can be one (every other reachable cell has the neighbour R came from).
        """
        padded = np.pad(component, 1)
        neighbours = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
        stuck = component & ~neighbours
        if stuck.any():
            ys, xs = np.nonzero(stuck)
            cell = (int(xs[0]), int(ys[0]))
            raise PlacementError(
                f"the compass robot can reach {_fmt_cell(cell)}, which has no free 4-neighbour: "
                f"it would have no move there (start {_fmt_cell(start)}); free a neighbour or "
                "use 'moves heading'",
                span,
            )

    def _component(self, start: Cell, obstacles: frozenset[Cell]) -> np.ndarray:
        """Return the ``(height, width)`` mask of the free cells 4-connected to ``start``.

        These are exactly the cells R can reach: it turns in place and steps forward.
        """
        width, height = self.state.grid  # type: ignore[misc]
        free = np.ones((height, width), dtype=bool)
        if obstacles:
            xs, ys = np.array(sorted(obstacles)).T
            free[ys, xs] = False
        labels, _ = ndimage.label(free)  # default structure: the 4-neighbourhood
        return labels == labels[start[1], start[0]]

    def _regions(self, obstacles: frozenset[Cell]) -> tuple[Region, ...]:
        """Return the regions, obstacle cells dropped, checking that they are disjoint."""
        regions: list[Region] = []
        for name, placed in self.state.regions:
            parts = [(item, cells - obstacles) for item, cells in self._expand(placed)]
            cells = frozenset().union(*(c for _, c in parts))
            if not cells:
                raise PlacementError(
                    f"region '{name}' has no free cell: all its cells are obstacles",
                    placed.span,
                )
            for other in regions:
                shared = cells & other.cells
                if shared:
                    cell = _first(shared)
                    item = next(i for i, c in parts if cell in c)
                    raise PlacementError(
                        f"regions '{other.name}' and '{name}' overlap at cell "
                        f"{_fmt_cell(cell)}; regions must be disjoint",
                        item.span,
                    )
            regions.append(Region(name, cells))
        return tuple(regions)

    def _check_refinement(self, regions: tuple[Region, ...], obstacles: frozenset[Cell]) -> None:
        """Check that ``refine regions`` has regions partitioning the free cells."""
        st = self.state
        if st.refinement is not Refinement.REGIONS:
            return
        assert st.refine_span is not None and st.grid is not None
        if not regions:
            raise StructureError(
                "'refine regions' needs regions: declare them with "
                "'region NAME = cells;'",
                st.refine_span,
            )
        width, height = st.grid
        covered = frozenset().union(*(r.cells for r in regions))
        # Count first: the uncovered cells are only listed when there are some.
        if len(covered) + len(obstacles) < width * height:
            every = frozenset(itertools.product(range(width), range(height)))
            uncovered = every - covered - obstacles
            raise PlacementError(
                f"'refine regions' needs regions that cover every free cell, but free "
                f"cell {_fmt_cell(_first(uncovered))} is in no region",
                st.refine_span,
            )
