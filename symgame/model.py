"""The typed scenario model: what a scenario file means, with no syntax left.

This module implements the inputs of docs/semantics.md sections 1-4, 7 and 10.3 (grid,
static obstacles, the robot R and its goal, the moving obstacles, visibility range, view
shape and field of view, cameras,
regions, the refinement) and the specification of section 3. It is produced by the
language front end (`lang`) and consumed by the world layer and the engines.

It imports neither lark nor dd: it is plain, frozen data. Cells are ``(x, y)`` pairs,
``x`` the column from the left and ``y`` the row from the top, both 0-based.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from fractions import Fraction

Cell = tuple[int, int]
"""A grid cell ``(x, y)``: column from the left, row from the top, 0-based."""


class Heading(enum.IntEnum):
    """R's heading (docs/semantics.md section 1). The value is the index used in arrays."""

    N = 0  # towards y - 1
    E = 1  # towards x + 1
    S = 2  # towards y + 1
    W = 3  # towards x - 1

    @property
    def delta(self) -> Cell:
        """Return the cell offset ``(dx, dy)`` of one step along this heading."""
        return _HEADING_DELTA[self]


_HEADING_DELTA: dict[Heading, Cell] = {
    Heading.N: (0, -1),
    Heading.E: (1, 0),
    Heading.S: (0, 1),
    Heading.W: (-1, 0),
}


class ViewShape(enum.Enum):
    """The shape of R's view window of range ``r`` (docs/semantics.md sections 4 and 10.3)."""

    SQUARE = "square"  # max(|dx|, |dy|) <= r, the default
    DIAMOND = "diamond"  # |dx| + |dy| <= r
    DISC = "disc"  # dx**2 + dy**2 <= r**2

    def contains(self, dx: int, dy: int, r: int) -> bool:
        """Return whether the offset ``(dx, dy)`` lies in this shape of range ``r`` (exact integers)."""
        if self is ViewShape.SQUARE:
            return max(abs(dx), abs(dy)) <= r
        if self is ViewShape.DIAMOND:
            return abs(dx) + abs(dy) <= r
        return dx * dx + dy * dy <= r * r


FIELDS_OF_VIEW: tuple[int, ...] = (90, 180, 270, 360)
"""The fields of view R's sensor may have, in degrees (docs/semantics.md section 10.3)."""


class Refinement(enum.Enum):
    """The abstraction refinements of docs/semantics.md section 7."""

    NONE = "none"
    ONE_STEP = "one-step"
    MULTI_STEP = "multi-step"
    REGIONS = "regions"
    COMPONENTS = "components"

    @property
    def memoryless(self) -> bool:
        """Whether the far blocks carry no history, so a strategy is a table keyed by observation.

        True for ``none`` and ``one-step`` (docs/semantics.md section 7): their Player-1
        strategies are memoryless observation-based strategies of the POMDP.
        """
        return self in (Refinement.NONE, Refinement.ONE_STEP)


class Comparison(enum.Enum):
    """The bound of ``P ~ p [ ... ]``; ``QUERY`` is ``Pmax=?`` (no threshold)."""

    GEQ = ">="
    GT = ">"
    QUERY = "max=?"


@dataclass(frozen=True)
class Specification:
    """``P ~ p [ !collision U goal ]`` (docs/semantics.md section 3), maximised over R.

    ``threshold`` is ``None`` exactly when ``comparison`` is ``QUERY``.
    """

    comparison: Comparison = Comparison.QUERY
    threshold: float | None = None

    def holds(self, value: float) -> bool | None:
        """Return whether ``value`` meets the bound, or ``None`` for a query."""
        if self.comparison is Comparison.QUERY or self.threshold is None:
            return None
        if self.comparison is Comparison.GEQ:
            return value >= self.threshold
        return value > self.threshold


class Movement(enum.Enum):
    """How R moves (docs/semantics.md section 10.2)."""

    HEADING = "heading"
    """``fwd``, ``left``, ``right``: R has a heading and turns in place (section 2, the default)."""
    COMPASS = "compass"
    """``N``, ``E``, ``S``, ``W``: each moves one cell that way; R's state has no heading
    (unless a field of view below 360 makes it look the way it last moved)."""


@dataclass(frozen=True)
class Robot:
    """The controllable agent R: start cell, start heading, goal cells, movement and slip.

    ``slip`` is the exact probability ``q`` (``0 <= q < 1``) that a moving action (``fwd``
    or a compass move) leaves R where it is (docs/semantics.md section 10.2).
    """

    start: Cell
    heading: Heading
    goals: frozenset[Cell]
    name: str = "R"
    movement: Movement = Movement.HEADING
    slip: Fraction = Fraction(0)

    def __post_init__(self) -> None:
        if isinstance(self.slip, int) and not isinstance(self.slip, bool):
            object.__setattr__(self, "slip", Fraction(self.slip))
        if not isinstance(self.slip, Fraction) or not 0 <= self.slip < 1:
            raise ValueError(f"slip must be an exact Fraction in [0, 1), got {self.slip!r}")


class MoverRule(enum.Enum):
    """The directed rule of a mover's movement model (docs/semantics.md section 10.1)."""

    CHASE = "chase"
    AVOID = "avoid"
    TOWARD = "toward"


@dataclass(frozen=True)
class Mover:
    """A randomly moving obstacle (a "VC"), named, with its start cell and movement model.

    The model (docs/semantics.md section 10.1): with probability ``stay`` the mover stays on
    its cell, with probability ``weight`` it follows its directed ``rule`` (``chase`` R,
    ``avoid`` R, or ``toward`` the fixed free cell ``target``), and the remaining mass
    ``1 - stay - weight`` is the uniform move of section 2. Probabilities are exact
    fractions. The default (``stay = 0``, no rule) is the uniform mover of the paper.
    """

    name: str
    start: Cell
    stay: Fraction = Fraction(0)
    rule: MoverRule | None = None
    weight: Fraction = Fraction(0)
    target: Cell | None = None

    def __post_init__(self) -> None:
        for what in ("stay", "weight"):
            value = getattr(self, what)
            if not isinstance(value, Fraction):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f"mover {self.name!r}: {what} must be a Fraction or an int, got {value!r}")
                object.__setattr__(self, what, Fraction(value))
        if not (0 <= self.stay <= 1 and 0 <= self.weight <= 1 and self.stay + self.weight <= 1):
            raise ValueError(f"mover {self.name!r}: stay {self.stay} and rule weight {self.weight} must be in [0, 1] "
                             "with a sum of at most 1")
        if self.rule is None and self.weight != 0:
            raise ValueError(f"mover {self.name!r}: a rule weight {self.weight} needs a rule")
        if (self.rule is MoverRule.TOWARD) != (self.target is not None):
            raise ValueError(f"mover {self.name!r}: a target cell goes with the rule 'toward' and only with it")

    @property
    def uniform(self) -> bool:
        """Return whether the model is the uniform move of section 2 (``stay 0``, no rule mass)."""
        return self.stay == 0 and (self.rule is None or self.weight == 0)

    @property
    def robot_dependent(self) -> bool:
        """Return whether the move distribution depends on R's cell (``chase`` or ``avoid`` with mass)."""
        return self.rule in (MoverRule.CHASE, MoverRule.AVOID) and self.weight > 0

    @property
    def may_stay(self) -> bool:
        """Return whether the model may leave the mover on its cell (``stay`` or directed mass)."""
        return not self.uniform

    @property
    def model_key(self) -> tuple:
        """Return a key equal for two movers exactly when their move tables are equal."""
        if self.uniform:
            return ("uniform",)
        if self.rule is None or self.weight == 0:
            return ("model", self.stay, None, Fraction(0), None)
        return ("model", self.stay, self.rule, self.weight, self.target)


@dataclass(frozen=True)
class Region:
    """A named set of cells, used by the region-based refinement."""

    name: str
    cells: frozenset[Cell]


@dataclass(frozen=True)
class Scenario:
    """A complete, checked scenario: everything an engine needs, nothing of the syntax.

    Invariants (established by the checker in `lang`, relied upon by every engine):
    cells lie on the grid; starts, goals, cameras and region cells are free;
    mover and region names are unique; regions are pairwise disjoint; ``movers`` is
    non-empty; ``goals`` is non-empty; ``view_range >= 0``; ``fov`` in `FIELDS_OF_VIEW`.
    """

    width: int
    height: int
    obstacles: frozenset[Cell]
    robot: Robot
    movers: tuple[Mover, ...]
    view_range: int
    cameras: frozenset[Cell] = frozenset()
    regions: tuple[Region, ...] = ()
    refinement: Refinement | None = None
    history_cap: int | None = None
    """Cap on the multi-step history counter (``None``: the diameter, docs/semantics.md section 7)."""
    spec: Specification = field(default_factory=Specification)
    name: str | None = None
    constants: tuple[tuple[str, int], ...] = ()
    """The named constants with the values used (after command-line overrides)."""
    view_shape: ViewShape = ViewShape.SQUARE
    """The shape of R's view window (docs/semantics.md section 10.3)."""
    fov: int = 360
    """R's field of view in degrees, one of `FIELDS_OF_VIEW`; below 360 it depends on R's heading."""

    def __post_init__(self) -> None:
        # The checker establishes every invariant; a Scenario built by hand gets the cheap
        # ones checked here, so that an engine never meets an empty mover list.
        if not (isinstance(self.width, int) and isinstance(self.height, int) and self.width > 0 and self.height > 0):
            raise ValueError(f"a scenario needs a positive integer width and height, got {self.width!r} x {self.height!r}")
        if not self.movers:
            raise ValueError("a scenario needs at least one mover (movers=() is empty)")
        if not self.robot.goals:
            raise ValueError("a scenario needs at least one goal cell (robot.goals is empty)")
        if not (isinstance(self.view_range, int) and self.view_range >= 0):
            raise ValueError(f"view_range must be a non-negative integer, got {self.view_range!r}")
        if self.fov not in FIELDS_OF_VIEW:
            raise ValueError(f"fov must be one of {FIELDS_OF_VIEW} degrees, got {self.fov!r}")

    def is_free(self, cell: Cell) -> bool:
        """Return whether ``cell`` is on the grid and not a static obstacle."""
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height and cell not in self.obstacles

    @property
    def free_cell_count(self) -> int:
        """Return the number of free (non-obstacle) cells."""
        return self.width * self.height - len(self.obstacles)
