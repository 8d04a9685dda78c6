"""The specification, the refinement and its regions.

Checks docs/language.md "spec BOUND [ !collision U goal ];", "refine KIND;" and
"region NAME = CELLS;": a threshold in [0, 1] (docs/semantics.md section 3), a positive
history cap, disjoint regions with a free cell each, and under ``refine regions`` regions
that cover every free cell (section 7.4).
"""

from __future__ import annotations

import itertools
from fractions import Fraction

from lang import syntax as S
from lang.check_state import CheckerPart, Placed, first_cell, fmt_cell
from lang.errors import InvalidValueError, PlacementError, StructureError
from symgame.model import Cell, Comparison, Refinement, Region, Specification


class SpecChecks(CheckerPart):
    """The specification, refinement and regions of one checker run (a mixin of `lang.check`)."""

    def _stmt_RegionStmt(self, st: S.RegionStmt) -> None:
        name = st.name.text
        self._declare(name, "a region", st.name.span)
        self.state.regions.append(
            (name, Placed(self._items(st.cells), st.span))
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
                    cell = first_cell(shared)
                    item = next(i for i, c in parts if cell in c)
                    raise PlacementError(
                        f"regions '{other.name}' and '{name}' overlap at cell "
                        f"{fmt_cell(cell)}; regions must be disjoint",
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
                f"cell {fmt_cell(first_cell(uncovered))} is in no region",
                st.refine_span,
            )
