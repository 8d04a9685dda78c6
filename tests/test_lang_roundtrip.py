"""Round trip: load -> format_scenario -> load gives an equal Scenario.

On every example file and on hypothesis-generated valid scenarios (small grids, random
obstacles, a robot whose goals it can reach, one or two movers, cameras, disjoint
regions, a refinement, a specification, constants). Reachability in the strategy is an
independent breadth-first search, not the checker's (tests/strategies.py).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lang
from lang.printer import format_cells
from strategies import valid_scenarios
from symgame.model import Comparison, Mover, Specification

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.sg"))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenarios())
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
