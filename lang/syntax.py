"""The syntax tree of a scenario file: what was written, with where it was written.

The parser (`lang.parse`) builds these frozen dataclasses from the grammar in
``grammar.lark``; the checker (`lang.check`) gives them meaning (docs/semantics.md sections
1-4 and 7) and produces a `symgame.model.Scenario`. Every node carries the `Span` of its
source text so that every error can point at it. Expressions are kept unevaluated here:
constants and command-line overrides are only known to the checker.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Literal, Union

from symgame.model import Comparison, Heading, Movement, Refinement, ViewShape


@dataclass(frozen=True)
class Span:
    """A stretch of source text: 1-based lines and columns, ``end_column`` exclusive."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        """Return ``file:line:col``."""
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True)
class Name:
    """An identifier as written (a constant, mover, region or robot name)."""

    text: str
    span: Span


# ----- expressions ---------------------------------------------------------------------


@dataclass(frozen=True)
class IntLit:
    """An integer literal such as ``10``."""

    value: int
    span: Span


@dataclass(frozen=True)
class DecimalLit:
    """A decimal literal such as ``0.9``; only a threshold may be one."""

    text: str
    span: Span


@dataclass(frozen=True)
class NameRef:
    """A use of a constant in an expression."""

    name: str
    span: Span


@dataclass(frozen=True)
class Neg:
    """Unary minus ``-e``."""

    operand: Expr
    span: Span


BinaryOperator = Literal["+", "-", "*", "/"]


@dataclass(frozen=True)
class BinOp:
    """``left op right``; ``/`` is floor division (rounds toward minus infinity)."""

    op: BinaryOperator
    left: Expr
    right: Expr
    span: Span


Expr = Union[IntLit, DecimalLit, NameRef, Neg, BinOp]


# ----- cells ---------------------------------------------------------------------------


@dataclass(frozen=True)
class CellExpr:
    """A cell ``(x, y)`` written with two expressions."""

    x: Expr
    y: Expr
    span: Span


@dataclass(frozen=True)
class RectExpr:
    """The inclusive rectangle ``rect (x1, y1) to (x2, y2)``."""

    corner1: CellExpr
    corner2: CellExpr
    span: Span


CellItem = Union[CellExpr, RectExpr]
"""One part of a cell set; braced groups are flattened by the parser."""


@dataclass(frozen=True)
class CellSet:
    """A comma-separated union of cells and rectangles (braces only group)."""

    items: tuple[CellItem, ...]
    span: Span


# ----- statements ----------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioStmt:
    """``scenario "name";``"""

    name: str
    span: Span


@dataclass(frozen=True)
class ConstStmt:
    """``const NAME = expr;`` or ``const NAME;`` (value from the command line)."""

    name: Name
    default: Expr | None
    span: Span


@dataclass(frozen=True)
class GridStmt:
    """``grid W x H;`` (W columns, H rows)."""

    width: Expr
    height: Expr
    span: Span


@dataclass(frozen=True)
class ObstacleStmt:
    """``obstacle cells;``"""

    cells: CellSet
    span: Span


@dataclass(frozen=True)
class MapRow:
    """One quoted row of a map block, without its quotes; ``span`` covers the quotes."""

    text: str
    span: Span


@dataclass(frozen=True)
class MapStmt:
    """``map at (x, y) { "..#." ... }``: ``#`` is an obstacle, ``.`` is free."""

    origin: CellExpr | None
    rows: tuple[MapRow, ...]
    span: Span


@dataclass(frozen=True)
class RobotStmt:
    """``robot [NAME] at (x, y) facing N|E|S|W [moves heading|compass] [slip q];``"""

    name: Name | None
    start: CellExpr
    heading: Heading
    span: Span
    movement: Movement = Movement.HEADING
    slip: "ProbLit | None" = None


@dataclass(frozen=True)
class ProbLit:
    """An exact probability as written: ``0.25``, ``1/4`` or ``0``; ``value`` is its exact value."""

    text: str
    value: Fraction
    span: Span


@dataclass(frozen=True)
class GoalStmt:
    """``goal cells;``"""

    cells: CellSet
    span: Span


@dataclass(frozen=True)
class MoverClause:
    """One clause of a mover's movement model: ``stay p``, ``chase p``, ``avoid p`` or ``toward (x, y) p``."""

    kind: Literal["stay", "chase", "avoid", "toward"]
    probability: Expr
    target: CellExpr | None
    span: Span


@dataclass(frozen=True)
class MoverStmt:
    """``mover NAME at (x, y) [clause ...];`` (clauses: docs/semantics.md section 10.1)"""

    name: Name
    start: CellExpr
    span: Span
    clauses: tuple[MoverClause, ...] = ()


@dataclass(frozen=True)
class ViewStmt:
    """``view r [square | diamond | disc] [fov A];``"""

    range: Expr
    span: Span
    shape: ViewShape | None = None
    fov: Expr | None = None


@dataclass(frozen=True)
class CameraStmt:
    """``camera cells;``"""

    cells: CellSet
    span: Span


@dataclass(frozen=True)
class RegionStmt:
    """``region NAME = cells;``"""

    name: Name
    cells: CellSet
    span: Span


@dataclass(frozen=True)
class RefineStmt:
    """``refine KIND;`` where ``multi-step`` may take ``cap e``."""

    kind: Refinement
    cap: Expr | None
    span: Span


@dataclass(frozen=True)
class SpecStmt:
    """``spec P >= p [ !collision U goal ];`` (also ``P > p`` and ``Pmax=?``)."""

    comparison: Comparison
    threshold: Expr | None
    span: Span


Statement = Union[
    ScenarioStmt,
    ConstStmt,
    GridStmt,
    ObstacleStmt,
    MapStmt,
    RobotStmt,
    GoalStmt,
    MoverStmt,
    ViewStmt,
    CameraStmt,
    RegionStmt,
    RefineStmt,
    SpecStmt,
]


@dataclass(frozen=True)
class ScenarioFile:
    """A whole parsed file: its statements in source order, and where the text ends."""

    statements: tuple[Statement, ...]
    end: Span
