"""Print a `symgame.model.Scenario` back as scenario-language text.

The output parses back to an equal scenario (``load_string(format_scenario(s)) == s``),
constants included: constants are printed with the values that were used, and every
other number is printed evaluated. Obstacles are printed as one ``map`` block over the
whole grid; goals, cameras and regions as unions of cells and rectangles (a region also
lists the obstacle cells inside its bounding box, which reading drops again, so that it
stays one rectangle where it can).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from decimal import Decimal

import numpy as np

from lang.parse import keywords
from fractions import Fraction

from symgame.model import Cell, Comparison, Mover, MoverRule, Movement, Refinement, Scenario, ViewShape

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def format_probability(value: Fraction) -> str:
    """Return an exact probability as a decimal when it has a finite one (``0.25``), else ``a/b``."""
    den = value.denominator
    twos = fives = 0
    while den % 2 == 0:
        den //= 2
        twos += 1
    while den % 5 == 0:
        den //= 5
        fives += 1
    if den != 1 or value.denominator == 1:
        return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"
    digits = max(twos, fives)
    text = f"{Decimal(value.numerator) / Decimal(value.denominator):.{digits}f}"
    return text


def _mover_model(mover: Mover) -> str:
    """Return the clauses of ``mover``'s movement model (empty for the default model)."""
    parts = []
    if mover.stay != 0:
        parts.append(f" stay {format_probability(mover.stay)}")
    if mover.rule is MoverRule.TOWARD:
        assert mover.target is not None
        parts.append(f" toward {_cell(mover.target)} {format_probability(mover.weight)}")
    elif mover.rule is not None:
        parts.append(f" {mover.rule.value} {format_probability(mover.weight)}")
    return "".join(parts)


def format_scenario(scenario: Scenario) -> str:
    """Return scenario-language text for ``scenario`` (ends with a newline).

    Raise `ValueError` for a scenario the language cannot express: a name that is not
    an identifier or is a keyword, a scenario name with a line break, a ``history_cap``
    without the multi-step refinement, or a specification whose threshold does not
    match its comparison.
    """
    s = scenario
    out: list[str] = []
    if s.name is not None:
        out.append(f"scenario {_string(s.name)};")
    for name, value in s.constants:
        out.append(f"const {_identifier(name)} = {value};")
    out.append(f"grid {s.width} x {s.height};")
    if s.obstacles:
        chars = np.full((s.height, s.width), ".")
        xs, ys = np.array(sorted(s.obstacles)).T
        chars[ys, xs] = "#"
        out.append("map {")
        out.extend(f'  "{"".join(row)}"' for row in chars)
        out.append("}")
    robot = s.robot
    named = "" if robot.name == "R" else f" {_identifier(robot.name)}"
    moves = "" if robot.movement is Movement.HEADING else f" moves {robot.movement.value}"
    slip = "" if robot.slip == 0 else f" slip {robot.slip}"  # str(Fraction): "1/4", exact
    out.append(f"robot{named} at {_cell(robot.start)} facing {robot.heading.name}{moves}{slip};")
    out.append(f"goal {format_cells(robot.goals)};")
    for mover in s.movers:
        out.append(f"mover {_identifier(mover.name)} at {_cell(mover.start)}{_mover_model(mover)};")
    shape = "" if s.view_shape is ViewShape.SQUARE else f" {s.view_shape.value}"
    fov = "" if s.fov == 360 else f" fov {s.fov}"
    out.append(f"view {s.view_range}{shape}{fov};")
    if s.cameras:
        out.append(f"camera {format_cells(s.cameras)};")
    for region in s.regions:
        # Obstacle cells in a region are dropped when it is read, so adding those inside
        # its bounding box changes nothing and often turns it into a single rect.
        xs = [x for x, _ in region.cells]
        ys = [y for _, y in region.cells]
        inside = {
            (x, y) for x, y in s.obstacles
            if min(xs) <= x <= max(xs) and min(ys) <= y <= max(ys)
        }
        out.append(
            f"region {_identifier(region.name)} = {format_cells(region.cells | inside)};"
        )
    if s.history_cap is not None and s.refinement is not Refinement.MULTI_STEP:
        raise ValueError(
            f"history_cap={s.history_cap} needs the multi-step refinement, "
            f"got {s.refinement}"
        )
    if s.refinement is not None:
        cap = "" if s.history_cap is None else f" cap {s.history_cap}"
        out.append(f"refine {s.refinement.value}{cap};")
    out.append(f"spec {_bound(s)} [ !collision U goal ];")
    return "\n".join(out) + "\n"


def format_cells(cells: Iterable[Cell]) -> str:
    """Return a cell set as ``(x, y)`` and ``rect (x1, y1) to (x2, y2)`` items.

    Row runs of consecutive cells are merged downwards while the run below spans the
    same columns, so a filled rectangle prints as one ``rect``.
    """
    by_row: dict[int, list[int]] = {}
    for x, y in cells:
        by_row.setdefault(y, []).append(x)
    if not by_row:
        raise ValueError("cannot print an empty cell set")
    open_rects: dict[tuple[int, int], list[int]] = {}  # (x1, x2) -> [y1, y2]
    done: list[tuple[int, int, int, int]] = []
    for y in sorted(by_row):
        runs = _runs(sorted(by_row[y]))
        still_open: dict[tuple[int, int], list[int]] = {}
        for run in runs:
            rect = open_rects.pop(run, None)
            if rect is not None and rect[1] == y - 1:
                rect[1] = y
                still_open[run] = rect
            else:
                if rect is not None:
                    done.append((run[0], rect[0], run[1], rect[1]))
                still_open[run] = [y, y]
        done.extend((x1, ys[0], x2, ys[1]) for (x1, x2), ys in open_rects.items())
        open_rects = still_open
    done.extend((x1, ys[0], x2, ys[1]) for (x1, x2), ys in open_rects.items())
    done.sort(key=lambda r: (r[1], r[0]))
    items = []
    for x1, y1, x2, y2 in done:
        if (x1, y1) == (x2, y2):
            items.append(_cell((x1, y1)))
        else:
            items.append(f"rect {_cell((x1, y1))} to {_cell((x2, y2))}")
    return ", ".join(items)


def _runs(xs: list[int]) -> list[tuple[int, int]]:
    """Return the maximal runs of consecutive integers in sorted ``xs`` as (first, last)."""
    runs: list[tuple[int, int]] = []
    start = prev = xs[0]
    for x in xs[1:]:
        if x != prev + 1:
            runs.append((start, prev))
            start = x
        prev = x
    runs.append((start, prev))
    return runs


def _cell(cell: Cell) -> str:
    return f"({cell[0]}, {cell[1]})"


def _identifier(name: str) -> str:
    if not _NAME.match(name) or name in keywords():
        raise ValueError(f"cannot print the name {name!r}: it is not an identifier or is a keyword")
    return name


def _string(text: str) -> str:
    if "\n" in text or "\r" in text:
        raise ValueError(f"cannot print the scenario name {text!r}: it contains a line break")
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _bound(s: Scenario) -> str:
    spec = s.spec
    if spec.comparison is Comparison.QUERY:
        if spec.threshold is not None:
            raise ValueError(f"a Pmax=? query has no threshold, got {spec.threshold}")
        return "Pmax=?"
    if spec.threshold is None:
        raise ValueError(f"'P {spec.comparison.value}' needs a threshold")
    return f"P {spec.comparison.value} {_decimal(spec.threshold)}"


def _decimal(value: float) -> str:
    """Return ``value`` as a plain decimal that reads back as the same float.

    ``repr`` gives the shortest string that round-trips; `Decimal` removes its exponent.
    """
    text = format(Decimal(repr(float(value))), "f")
    return text if "." in text else text + ".0"
