"""Round trip: load -> format_scenario -> load gives an equal Scenario.

On every example file and on hypothesis-generated valid scenarios (small grids, random
obstacles, a robot whose goals it can reach, one or two movers, cameras, disjoint
regions, a refinement, a specification, constants). Reachability in the strategy is an
independent breadth-first search, not the checker's.
"""

from __future__ import annotations

from collections import deque
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lang
from lang.parse import keywords
from lang.printer import format_cells
from symgame.model import (
    Cell,
    Comparison,
    Heading,
    Movement,
    Mover,
    Refinement,
    Region,
    Robot,
    Scenario,
    Specification,
)

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.sg"))


def bfs(start: Cell, free: set[Cell]) -> set[Cell]:
    """Return the cells of ``free`` 4-connected to ``start`` (plain breadth-first search)."""
    seen = {start}
    queue = deque([start])
    while queue:
        x, y = queue.popleft()
        for nxt in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if nxt in free and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


NAMES = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,5}", fullmatch=True).filter(
    lambda name: name not in keywords()
)


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    """Draw a valid Scenario: one that satisfies every invariant the checker establishes."""
    width = draw(st.integers(1, 6))
    height = draw(st.integers(2 if width == 1 else 1, 6))
    cells = [(x, y) for y in range(height) for x in range(width)]
    obstacles = draw(st.sets(st.sampled_from(cells), max_size=len(cells) - 2))
    free = [c for c in cells if c not in obstacles]
    start = draw(st.sampled_from(free))
    reachable = sorted(bfs(start, set(free)))
    goals = draw(st.frozensets(st.sampled_from(reachable), min_size=1))
    others = [c for c in free if c != start]
    robot_name = draw(st.one_of(st.just("R"), NAMES))
    names = draw(st.lists(NAMES.filter(lambda n: n != robot_name), min_size=8, max_size=8, unique=True))
    mover_names, region_names, const_names = names[:2], names[2:5], names[5:]
    movers = tuple(
        Mover(name, draw(st.sampled_from(others)))
        for name in mover_names[: draw(st.integers(1, 2))]
    )
    cameras = draw(st.frozensets(st.sampled_from(free)))
    refinement = draw(st.one_of(st.none(), st.sampled_from(Refinement)))
    # Regions: label every free cell with a region index, or -1 for no region (which
    # `refine regions` forbids: there the regions must cover the free cells).
    low = 0 if refinement is Refinement.REGIONS else -1
    labels = draw(st.lists(st.integers(low, 2), min_size=len(free), max_size=len(free)))
    regions = tuple(
        Region(region_names[k], frozenset(c for c, lab in zip(free, labels) if lab == k))
        for k in range(3)
        if k in labels
    )
    cap = draw(st.one_of(st.none(), st.integers(1, 50))) if refinement is Refinement.MULTI_STEP else None
    comparison = draw(st.sampled_from(Comparison))
    threshold = None if comparison is Comparison.QUERY else draw(st.floats(0.0, 1.0))
    constants = tuple(
        (name, draw(st.integers(-10**12, 10**12)))
        for name in const_names[: draw(st.integers(0, 3))]
    )
    name = draw(st.one_of(
        st.none(),
        st.text(st.characters(exclude_characters="\n\r", exclude_categories=("Cs",)), max_size=12),
    ))
    # a compass robot needs a free neighbour at its start (docs/semantics.md section 10.2)
    sx, sy = start
    open_start = any(0 <= x < width and 0 <= y < height and (x, y) not in obstacles
                     for x, y in ((sx + 1, sy), (sx - 1, sy), (sx, sy + 1), (sx, sy - 1)))
    movement = draw(st.sampled_from(list(Movement) if open_start else [Movement.HEADING]))
    slip = draw(st.one_of(st.just(Fraction(0)), st.fractions(0, 1, max_denominator=1000).filter(lambda q: q < 1)))
    return Scenario(
        width=width,
        height=height,
        obstacles=frozenset(obstacles),
        robot=Robot(start, draw(st.sampled_from(Heading)), goals, robot_name, movement, slip),
        movers=movers,
        view_range=draw(st.integers(0, 10)),
        cameras=cameras,
        regions=regions,
        refinement=refinement,
        history_cap=cap,
        spec=Specification(comparison, threshold),
        name=name,
        constants=constants,
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_round_trip_of_generated_scenarios(scenario):
    text = lang.format_scenario(scenario)
    assert lang.load_string(text, "printed.sg") == scenario


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_round_trip_of_examples(path):
    scenario = lang.load_file(path)
    text = lang.format_scenario(scenario)
    again = lang.load_string(text, "printed.sg")
    assert again == scenario
    assert lang.format_scenario(again) == text  # printing is deterministic and idempotent


def test_examples_exist():
    names = {p.name for p in EXAMPLES}
    assert {"sc1_grid.sg", "sc2_cross.sg", "sc4_rooms.sg", "sc4_rooms_cameras.sg",
            "sc5_corridor.sg", "tiny_3x3.sg", "sc3_random_s1.sg"} <= names


@given(st.frozensets(st.tuples(st.integers(0, 7), st.integers(0, 7)), min_size=1))
def test_format_cells_covers_exactly_the_cells(cells):
    text = f"grid 8 x 8; robot at (0, 0) facing E; goal (7, 7); mover M at (7, 7);\ncamera {format_cells(cells)};"
    assert lang.load_string(text).cameras == cells


def test_format_cells_merges_rectangles():
    block = frozenset((x, y) for x in range(2, 5) for y in range(1, 4))
    assert format_cells(block) == "rect (2, 1) to (4, 3)"
    assert format_cells(block | {(0, 0)}) == "(0, 0), rect (2, 1) to (4, 3)"


def test_printed_text_is_readable():
    s = lang.load_string(
        'scenario "demo"; const W = 4; grid W x 3; obstacle (1, 1);\n'
        "robot at (0, 0) facing S; goal (3, 2); mover VC at (3, 2); view 2;\n"
        "region a = rect (0, 0) to (3, 1); region b = rect (0, 2) to (3, 2);\n"
        "refine multi-step cap 4; spec P > 0.75 [ !collision U goal ];"
    )
    assert lang.format_scenario(s) == (
        'scenario "demo";\n'
        "const W = 4;\n"
        "grid 4 x 3;\n"
        "map {\n"
        '  "...."\n'
        '  ".#.."\n'
        '  "...."\n'
        "}\n"
        "robot at (0, 0) facing S;\n"
        "goal (3, 2);\n"
        "mover VC at (3, 2);\n"
        "view 2;\n"
        "region a = rect (0, 0) to (3, 1);\n"
        "region b = rect (0, 2) to (3, 2);\n"
        "refine multi-step cap 4;\n"
        "spec P > 0.75 [ !collision U goal ];\n"
    )


def test_tiny_thresholds_print_without_exponent():
    base = "grid 2 x 1; robot at (0, 0) facing E; goal (1, 0); mover M at (1, 0);"
    for value in (1e-05, 5e-324, 0.1 + 0.2, 1.0, 0.0):
        s = lang.load_string(base + f"spec P >= {lang.printer._decimal(value)} [ !collision U goal ];")
        assert s.spec.threshold == value
        assert "e" not in lang.printer._decimal(value).lower()


@pytest.mark.parametrize(
    "change, pattern",
    [
        ({"name": "two\nlines"}, "line break"),
        ({"history_cap": 3}, "needs the multi-step refinement"),
        ({"spec": Specification(Comparison.GEQ, None)}, "needs a threshold"),
        ({"spec": Specification(Comparison.QUERY, 0.5)}, "has no threshold"),
        ({"constants": (("to", 1),)}, "not an identifier or is a keyword"),
        ({"movers": (Mover("bad name", (1, 0)),)}, "not an identifier"),
    ],
)
def test_printer_rejects_what_the_language_cannot_say(change, pattern):
    import dataclasses

    base = lang.load_string("grid 2 x 1; robot at (0, 0) facing E; goal (1, 0); mover M at (1, 0);")
    with pytest.raises(ValueError, match=pattern):
        lang.format_scenario(dataclasses.replace(base, **change))


@pytest.mark.parametrize("name", ['say "hi"', "back\\slash", "", "tab\there", "ünïcødé ✓", '\\"'])
def test_scenario_names_with_quotes_and_backslashes_round_trip(name):
    import dataclasses

    base = lang.load_string("grid 2 x 1; robot at (0, 0) facing E; goal (1, 0); mover M at (1, 0);")
    scenario = dataclasses.replace(base, name=name)
    assert lang.load_string(lang.format_scenario(scenario)) == scenario
