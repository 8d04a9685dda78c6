"""The checker's shared pieces: what its first pass collects and the evaluated cell sets.

`lang.check` runs the checks of `lang.names`, `lang.world_check`, `lang.graph_check`,
`lang.agents`, `lang.sensors` and `lang.spec` over one `CheckState`; this module holds
that state, the evaluated items of a cell set (docs/language.md "Cell sets") waiting for
the grid, and the formatting of cells, fractions and positions in messages.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from lang import syntax as S
from symgame.model import (
    Cell,
    Heading,
    Movement,
    MoverRule,
    Refinement,
    Specification,
    ViewShape,
)

DEFAULT_VIEW_RANGE = 3
"""The view range when a scenario has no ``view`` statement (the paper's r = 3)."""

DEFAULT_ROBOT_NAME = "R"
"""The robot's name when ``robot at ...`` gives none; it is taken in the namespace."""

Overrides = Mapping[str, int | str]
"""Command-line values of constants: ``{"W": "50"}`` for ``-c W=50``, or ``{"W": 50}``."""



@dataclass(frozen=True)
class Item:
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
class Placed:
    """A statement's cell set waiting for the grid: its evaluated items."""

    items: list[Item]
    span: S.Span



@dataclass
class MapBlock:
    """An evaluated map block."""

    x0: int
    y0: int
    rows: tuple[str, ...]
    span: S.Span



@dataclass
class CheckState:
    """What the first pass collects."""

    constants: dict[str, int] = field(default_factory=dict)
    names: dict[str, tuple[str, S.Span]] = field(default_factory=dict)
    once: dict[str, S.Span] = field(default_factory=dict)
    name: str | None = None
    grid: tuple[int, int] | None = None
    obstacles: list[Placed] = field(default_factory=list)
    maps: list[MapBlock] = field(default_factory=list)
    robot: tuple[str, Cell, S.Span, Heading] | None = None
    robot_movement: Movement = Movement.HEADING
    robot_slip: Fraction = Fraction(0)
    goals: list[Placed] = field(default_factory=list)
    movers: list[tuple[str, Cell, S.Span, MoverModel]] = field(default_factory=list)
    view: int = DEFAULT_VIEW_RANGE
    view_shape: ViewShape = ViewShape.SQUARE
    fov: int = 360
    cameras: list[Placed] = field(default_factory=list)
    regions: list[tuple[str, Placed]] = field(default_factory=list)
    refinement: Refinement | None = None
    refine_span: S.Span | None = None
    cap: int | None = None
    spec: Specification = field(default_factory=Specification)
    graph: GraphBlock | None = None
    robot_stmt: S.RobotStmt | None = None
    view_span: S.Span | None = None
    fov_span: S.Span | None = None



@dataclass
class GraphBlock:
    """A graph block as the first pass evaluates it (docs/semantics.md section 10.4)."""

    span: S.Span
    coords: dict[int, tuple[int, int]] = field(default_factory=dict)
    links: set[tuple[int, int]] = field(default_factory=set)
    labels: list[str] = field(default_factory=list)
    steps: dict[tuple[int, int], tuple[int, S.Span]] = field(default_factory=dict)
    sees: dict[int, tuple[set[int], S.Span]] = field(default_factory=dict)



@dataclass(frozen=True)
class MoverModel:
    """A mover's movement model as the first pass evaluates it (its target not yet placed)."""

    stay: Fraction = Fraction(0)
    rule: MoverRule | None = None
    weight: Fraction = Fraction(0)
    target: Cell | None = None
    target_span: S.Span | None = None


def fmt_fraction(value: Fraction) -> str:
    """Return ``value`` as written in a scenario: ``3`` or ``1/4``."""
    return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"


def fmt_cell(cell: Cell) -> str:
    """Return ``cell`` as written in a scenario: ``(x, y)``."""
    return f"({cell[0]}, {cell[1]})"


def first_cell(cells: frozenset[Cell] | set[Cell]) -> Cell:
    """Return the first cell in reading order (row by row), for stable messages."""
    return min(cells, key=lambda c: (c[1], c[0]))


def where(span: S.Span) -> str:
    """Return ``line:col`` of ``span``, for messages that point at another statement."""
    return f"{span.line}:{span.column}"


class CheckerPart:
    """What every job of the checker reads (`lang.check` mixes the jobs into one checker).

    ``state`` is what the first pass collects, ``file`` the parsed file and ``nodes`` the
    node numbers of a graph world (None on a grid). A job calls the others' methods through
    ``self``: `lang.names.NameChecks.integer`, ``_cell``, ``_declare``, ``_once`` and so on.
    """

    state: CheckState
    file: S.ScenarioFile
    nodes: dict[str, int] | None
