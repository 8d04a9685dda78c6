"""World checks: the grid, obstacles, maps and goals, and the grid scenario's placement.

Checks docs/language.md "grid W x H;", "obstacle CELLS;", "map at (X, Y) { ... }" and
"goal CELLS;", and establishes docs/semantics.md section 1 (cells on the grid, obstacles)
and the goal part of section 3 (every goal cell free and reachable by R from its start).
`WorldChecks._place` is the second pass of a grid scenario: it places every collected
cell set on the grid and assembles the `symgame.model.Scenario`.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from lang import syntax as S
from lang.check_state import CheckerPart, Item, MapBlock, Placed, first_cell, fmt_cell
from lang.errors import InvalidValueError, PlacementError, StructureError
from lang.limits import MAX_GRID_CELLS
from symgame.model import Cell, Movement, Mover, Robot, Scenario


class WorldChecks(CheckerPart):
    """The grid and its cells, and the second pass of a grid scenario (a mixin of `lang.check`)."""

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
        self.state.obstacles.append(Placed(self._items(st.cells), st.span))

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
        self.state.maps.append(MapBlock(x0, y0, tuple(r.text for r in st.rows), st.span))

    def _stmt_GoalStmt(self, st: S.GoalStmt) -> None:
        self.state.goals.append(Placed(self._items(st.cells), st.span))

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

    def _expand(self, placed: Placed) -> list[tuple[Item, frozenset[Cell]]]:
        """Check that every item of ``placed`` is on the grid and return its cells."""
        result = []
        for item in placed.items:
            self._on_grid(item.x1, item.y1, item.corner1)
            self._on_grid(item.x2, item.y2, item.corner2)
            result.append((item, item.cells()))
        return result

    def _require_free(
        self, what: str, expanded: list[tuple[Item, frozenset[Cell]]], obstacles: frozenset[Cell]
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
                    f"{fmt_cell(first_cell(blocked))}"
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
                f"robot start {fmt_cell(start)} is on an obstacle; it must be free",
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
                cell = first_cell(set(zip(xs[cut_off].tolist(), ys[cut_off].tolist())))
                raise PlacementError(
                    f"goal cell {fmt_cell(cell)} cannot be reached by the robot from "
                    f"its start {fmt_cell(start)}: obstacles cut it off",
                    item.span,
                )

        movers = []
        for name, cell, span, model in st.movers:
            self._on_grid(*cell, span)
            if cell in obstacles:
                raise PlacementError(
                    f"mover '{name}' starts at {fmt_cell(cell)}, which is an obstacle; "
                    "it must start on a free cell",
                    span,
                )
            if cell == start:
                raise PlacementError(
                    f"mover '{name}' starts at {fmt_cell(cell)}, the robot's start: "
                    "the scenario would begin with a collision",
                    span,
                )
            if model.target is not None:
                assert model.target_span is not None
                self._on_grid(*model.target, model.target_span)
                if model.target in obstacles:
                    raise PlacementError(
                        f"mover '{name}' heads toward {fmt_cell(model.target)}, which is an obstacle; "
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
