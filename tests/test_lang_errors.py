"""Tests for the scenario language's errors: class, message, line and column of each.

Every error the checker or the parser can raise appears here at least once, with its
message pinned by a regular expression and its position checked by hand.
"""

from __future__ import annotations

import re

import pytest

import lang
from lang.errors import (
    CheckError,
    DuplicateNameError,
    InvalidValueError,
    LanguageError,
    OverrideError,
    ParseError,
    PlacementError,
    StructureError,
    UnknownNameError,
)

# The rest of a valid scenario, appended after the statement under test (so that the
# statement under test is on line 1).
REST = "\ngrid 5 x 4;\nrobot at (0, 0) facing E;\ngoal (4, 3);\nmover VC at (4, 3);\n"
GRID = "grid 5 x 4;\n"
ROBOT = "robot at (0, 0) facing E;\n"
GOAL = "goal (4, 3);\n"
MOVER = "mover VC at (4, 3);\n"


def raises(text: str, overrides=None) -> LanguageError:
    """Return the error that loading ``text`` raises."""
    with pytest.raises(LanguageError) as info:
        lang.load_string(text, "t.sg", overrides)
    return info.value


# (id, text, class, message regex, line, column)
CASES = [
    # --- syntax ---
    ("missing-semicolon", "view 3\nrobot at (0, 0) facing E;", ParseError,
     r"expected one of ';', 'diamond', 'disc', 'fov' or 'square', got 'robot'", 2, 1),
    ("grid-without-x", "grid 5 4;", ParseError, r"expected 'x', got the number 4", 1, 8),
    ("unknown-statement", "walls (1, 2);" + REST, ParseError,
     r"expected a statement \(camera, const, goal, graph, grid, map, mover, obstacle, refine, "
     r"region, robot, scenario, spec, view\), got the name 'walls'", 1, 1),
    ("bad-refinement", "refine two-step;" + REST, ParseError,
     r"expected one of 'components', 'multi-step', 'none', 'one-step' or 'regions', "
     r"got the name 'two'", 1, 8),
    ("bad-heading", "robot at (0, 0) facing Q;", ParseError,
     r"expected a heading \(N, E, S or W\), got the name 'Q'", 1, 24),
    ("bad-character", "grid 5 @ 4;", ParseError,
     r"unexpected character '@', expected 'x'", 1, 8),
    ("missing-expression", "view ;", ParseError, r"expected an expression, got ';'", 1, 6),
    ("end-of-input", "grid 5 x 4", ParseError,
     r"unexpected end of input, expected ';'", 1, 11),
    ("unterminated-string", 'scenario "abc;\n', ParseError, r"unterminated string", 1, 10),
    ("unterminated-comment", "view 3; /* never closed\n", ParseError,
     r"unterminated block comment", 1, 9),
    ("unknown-escape", 'scenario "a\\tb";', ParseError, r"unknown escape '\\t'", 1, 12),
    ("cap-without-multi-step", "refine one-step cap 3;", ParseError,
     r"expected ';', got 'cap'", 1, 17),
    ("spec-formula-is-fixed", "spec P >= 0.5 [ F goal ];", ParseError,
     r"expected '!', got the name 'F'", 1, 17),
    # --- names ---
    ("unknown-name", "const W = 5; const H = 4;\nview Q;" + REST, UnknownNameError,
     r"unknown name 'Q'; the known constants are: W, H", 2, 6),
    ("unknown-name-no-constants", "view Q;" + REST, UnknownNameError,
     r"unknown name 'Q'; no constants are declared before this point", 1, 6),
    ("used-before-declaration", "view W;\nconst W = 2;" + REST, UnknownNameError,
     r"constant 'W' is used before its declaration at 2:7", 1, 6),
    ("self-reference", "const A = A + 1;" + REST, UnknownNameError,
     r"constant 'A' cannot refer to itself", 1, 11),
    ("mover-is-not-a-constant", "mover M at (1, 1);\nview M;" + REST, UnknownNameError,
     r"'M' is a mover, not a constant", 2, 6),
    ("duplicate-constant", "const W = 1;\nconst W = 2;" + REST, DuplicateNameError,
     r"duplicate name 'W': already declared as a constant at 1:7", 2, 7),
    ("duplicate-mover", MOVER + GRID + ROBOT + GOAL + "mover VC at (1, 1);",
     DuplicateNameError, r"duplicate name 'VC': already declared as a mover at 1:7", 5, 7),
    ("duplicate-region", "region a = (1, 1);\nregion a = (2, 2);" + REST, DuplicateNameError,
     r"duplicate name 'a': already declared as a region at 1:8", 2, 8),
    ("constant-vs-mover", "const VC = 3;" + REST, DuplicateNameError,
     r"duplicate name 'VC': already declared as a constant at 1:7", 5, 7),
    ("robot-default-name", "const R = 1;" + REST, DuplicateNameError,
     r"duplicate name 'R' \(an unnamed robot is called R; .*\): already declared as a "
     r"constant at 1:7", 3, 1),
    ("robot-name-taken-later", GRID + ROBOT + GOAL + MOVER + "region R = (1, 1);",
     DuplicateNameError, r"duplicate name 'R': already declared as the robot at 2:1", 5, 8),
    ("keyword-as-name", "const rect = 1;" + REST, DuplicateNameError,
     r"'rect' is a keyword and cannot be used as a name", 1, 7),
    # --- values ---
    ("decimal-for-integer", "grid 2.5 x 4;" + ROBOT + GOAL + MOVER, InvalidValueError,
     r"expected an integer, got 2\.5", 1, 6),
    ("decimal-constant", "const P0 = 0.5;" + REST, InvalidValueError,
     r"expected an integer, got 0\.5", 1, 12),
    ("decimal-in-threshold-arithmetic", "spec P >= 0.5 + 0.1 [ !collision U goal ];" + REST,
     InvalidValueError, r"expected an integer, got 0\.5 \(a decimal threshold must stand alone", 1, 11),
    ("division-by-zero", "const Z = 0;\nview 6 / (Z * 2);" + REST, InvalidValueError,
     r"division by zero: the divisor evaluates to 0 \(dividend 6\)", 2, 11),
    ("constant-without-value", "const K;" + REST, InvalidValueError,
     r"constant 'K' has no value: give one on the command line with -c K=<integer>", 1, 7),
    ("grid-width-zero", "grid 0 x 4;" + ROBOT + GOAL + MOVER, InvalidValueError,
     r"grid width must be a positive integer, got 0", 1, 6),
    ("grid-height-negative", "grid 5 x 2 - 3;" + ROBOT + GOAL + MOVER, InvalidValueError,
     r"grid height must be a positive integer, got -1", 1, 10),
    ("negative-view", "view -1;" + REST, InvalidValueError,
     r"view range must be a non-negative integer, got -1", 1, 6),
    ("cap-not-positive", "refine multi-step cap 0;" + REST, InvalidValueError,
     r"history cap must be a positive integer, got 0", 1, 23),
    ("threshold-above-one", "spec P >= 1.5 [ !collision U goal ];" + REST, InvalidValueError,
     r"threshold 1\.5 is outside \[0, 1\]", 1, 11),
    ("threshold-integer-two", "spec P > 2 [ !collision U goal ];" + REST, InvalidValueError,
     r"threshold 2 is outside \[0, 1\]", 1, 10),
    ("threshold-negative", "spec P >= -0.5 [ !collision U goal ];" + REST, InvalidValueError,
     r"threshold -0\.5 is outside \[0, 1\]", 1, 11),
    ("rect-corner-order", "obstacle rect (3, 2) to (1, 1);" + REST, InvalidValueError,
     r"rect corners must go from top-left to bottom-right \(x1 <= x2 and y1 <= y2\), "
     r"got \(3, 2\) to \(1, 1\)", 1, 10),
    ("map-bad-character", 'map {\n  "..x.."\n}' + REST, InvalidValueError,
     r"unexpected character 'x' in a map row; a map row may only contain '#' \(obstacle\) "
     r"and '\.' \(free\)", 2, 6),
    ("map-unequal-rows", 'map {\n  "....."\n  "..."\n}' + REST, InvalidValueError,
     r"map rows must have equal length: this row has 3 characters, the first row has 5", 3, 3),
    ("map-empty-row", 'map { "" }' + REST, InvalidValueError, r"empty map row", 1, 7),
    # --- structure ---
    ("repeated-grid", "grid 3 x 3;" + REST, StructureError,
     r"repeated 'grid' statement: it may appear only once \(the first is at 1:1\)", 2, 1),
    ("repeated-robot", ROBOT + REST, StructureError, r"repeated 'robot' statement", 4, 1),
    ("repeated-scenario", 'scenario "a";\nscenario "b";' + REST, StructureError,
     r"repeated 'scenario' statement", 2, 1),
    ("repeated-refine", "refine none;\nrefine one-step;" + REST, StructureError,
     r"repeated 'refine' statement", 2, 1),
    ("repeated-spec", "spec Pmax=? [ !collision U goal ];\nspec Pmax=? [ !collision U goal ];"
     + REST, StructureError, r"repeated 'spec' statement", 2, 1),
    ("repeated-view", "view 1; view 2;" + REST, StructureError,
     r"repeated 'view' statement", 1, 9),
    ("missing-grid", ROBOT + GOAL + MOVER, StructureError,
     r"missing 'grid' statement, e\.g\. 'grid 10 x 10;'", 3, 20),
    ("missing-robot", GRID + GOAL + MOVER, StructureError, r"missing 'robot' statement", 3, 20),
    ("missing-goal", GRID + ROBOT + MOVER, StructureError,
     r"no goal: add a 'goal' statement", 3, 20),
    ("missing-mover", GRID + ROBOT + GOAL, StructureError,
     r"missing 'mover' statement: a scenario needs at least one moving obstacle", 3, 13),
    ("empty-file", "", StructureError, r"missing 'grid' statement", 1, 1),
    ("refine-regions-without-regions", "refine regions;" + REST, StructureError,
     r"'refine regions' needs regions", 1, 1),
    # --- placement ---
    ("cell-outside-grid", "obstacle (5, 0);" + REST, PlacementError,
     r"cell \(5, 0\) is outside the 5 x 4 grid \(x must be in 0\.\.4, y in 0\.\.3\)", 1, 10),
    ("rect-corner-outside-grid", "camera rect (0, 0) to (2, 4);" + REST, PlacementError,
     r"cell \(2, 4\) is outside the 5 x 4 grid", 1, 23),
    ("robot-outside-grid", "robot at (-1, 0) facing E;" + GRID + GOAL + MOVER, PlacementError,
     r"cell \(-1, 0\) is outside the 5 x 4 grid", 1, 10),
    ("mover-outside-grid", "mover M at (0, 9);" + REST, PlacementError,
     r"cell \(0, 9\) is outside the 5 x 4 grid", 1, 12),
    ("region-outside-grid", "region a = (7, 7);" + REST, PlacementError,
     r"cell \(7, 7\) is outside the 5 x 4 grid", 1, 12),
    ("start-on-obstacle", "obstacle (0, 0);" + REST, PlacementError,
     r"robot start \(0, 0\) is on an obstacle; it must be free", 3, 10),
    ("goal-on-obstacle", 'map at (4, 3) { "#" }' + REST, PlacementError,
     r"goal cell \(4, 3\) is on an obstacle; goal cells must be free", 4, 6),
    ("goal-rect-on-obstacle", "obstacle (2, 1);\ngoal rect (1, 1) to (3, 2);" + REST,
     PlacementError,
     r"goal rect \(1, 1\) to \(3, 2\) contains obstacle cell \(2, 1\); goal cells must be free",
     2, 6),
    ("mover-on-obstacle", "obstacle (2, 2);\nmover M at (2, 2);" + REST, PlacementError,
     r"mover 'M' starts at \(2, 2\), which is an obstacle; it must start on a free cell", 2, 12),
    ("mover-on-robot-start", "mover M at (0, 0);" + REST, PlacementError,
     r"mover 'M' starts at \(0, 0\), the robot's start: the scenario would begin with a "
     r"collision", 1, 12),
    ("camera-on-obstacle", "obstacle (1, 1);\ncamera (0, 1), (1, 1);" + REST, PlacementError,
     r"camera cell \(1, 1\) is on an obstacle; camera cells must be free", 2, 16),
    ("goal-unreachable", "obstacle rect (2, 0) to (2, 3);" + REST, PlacementError,
     r"goal cell \(4, 3\) cannot be reached by the robot from its start \(0, 0\): "
     r"obstacles cut it off", 4, 6),
    ("goal-rect-reversed", "obstacle (3, 0), (4, 1);\ngoal rect (3, 1) to (4, 0);"
     + REST, InvalidValueError, r"rect corners must go from top-left", 2, 6),
    ("goal-corner-unreachable", "obstacle (3, 0), (4, 1);\ngoal (0, 1), (4, 0);" + REST,
     PlacementError, r"goal cell \(4, 0\) cannot be reached", 2, 14),
    ("map-does-not-fit", 'map at (3, 0) {\n "###"\n}' + REST, PlacementError,
     r"the 3 x 1 map at \(3, 0\) does not fit the 5 x 4 grid: it covers x in 3\.\.5 and y in "
     r"0\.\.0, the grid has x in 0\.\.4 and y in 0\.\.3", 1, 1),
    ("regions-overlap", "region top = rect (0, 0) to (4, 1);\nregion mid = (0, 2), rect (1, 1) to (2, 2);"
     + REST, PlacementError,
     r"regions 'top' and 'mid' overlap at cell \(1, 1\); regions must be disjoint", 2, 22),
    ("region-all-obstacles", "obstacle (2, 2);\nregion a = (2, 2);" + REST, PlacementError,
     r"region 'a' has no free cell: all its cells are obstacles", 2, 1),
    ("regions-do-not-cover", "region top = rect (0, 0) to (4, 2);\nrefine regions;" + REST,
     PlacementError,
     r"'refine regions' needs regions that cover every free cell, but free cell \(0, 3\) is "
     r"in no region", 2, 1),
]


@pytest.mark.parametrize(
    "text, cls, pattern, line, column", [case[1:] for case in CASES], ids=[c[0] for c in CASES]
)
def test_error(text, cls, pattern, line, column):
    with pytest.raises(cls, match=pattern) as info:
        lang.load_string(text, "t.sg")
    error = info.value
    assert (error.line, error.column) == (line, column)
    assert str(error).startswith(f"t.sg:{line}:{column}: ")
    assert error.span is not None and error.span.file == "t.sg"


def test_every_error_class_is_covered():
    used = {case[2] for case in CASES}
    classes = {ParseError, UnknownNameError, DuplicateNameError, InvalidValueError,
               StructureError, PlacementError}
    assert classes <= used
    assert all(issubclass(c, CheckError) for c in classes - {ParseError})
    assert all(issubclass(c, LanguageError) for c in classes | {OverrideError})


def test_the_message_does_not_leak_lark():
    error = raises("grid 5 x ;")
    assert "lark" not in type(error).__module__
    assert error.__cause__ is None and error.__suppress_context__


# ----- rendering -----------------------------------------------------------------------


def test_format_renders_source_line_and_carets():
    text = "const W = 10;\ngrid 2.5 x W;\n"
    error = raises(text)
    assert error.format() == (
        "t.sg:2:6: expected an integer, got 2.5\n"
        "grid 2.5 x W;\n"
        "     ^^^"
    )


def test_format_single_caret_and_tabs_and_multiline_span():
    error = raises("\tview\t-1;" + REST)
    assert error.format() == "t.sg:1:7: view range must be a non-negative integer, got -1\n\tview\t-1;\n\t    \t^^"
    error = raises("grid 5 x 4")  # end of input: zero-width span, one caret
    assert error.format().splitlines()[1:] == ["grid 5 x 4", "          ^"]
    error = raises('map at (9, 0) {\n "#"\n}' + REST)  # span over lines: to end of line
    assert error.format().splitlines()[1:] == ["map at (9, 0) {", "^" * len("map at (9, 0) {")]


def test_load_file_names_the_file(tmp_path):
    path = tmp_path / "bad.sg"
    path.write_text("grid 5 x 4;\nview -2;\n", encoding="utf-8")
    with pytest.raises(InvalidValueError) as info:
        lang.load_file(path)
    assert str(info.value) == f"{path}:2:6: view range must be a non-negative integer, got -2"
    assert info.value.format().endswith("view -2;\n     ^^")


# ----- overrides -----------------------------------------------------------------------

CONSTS = "const W = 5; const H = 4;\ngrid W x H;\n" + ROBOT + GOAL + MOVER


@pytest.mark.parametrize(
    "overrides, pattern",
    [
        ({"W": "abc"}, r"-c W=abc: expected an integer, got 'abc'"),
        ({"W": "2.5"}, r"-c W=2\.5: expected an integer, got '2\.5'"),
        ({"W": "1_000"}, r"-c W=1_000: expected an integer, got '1_000'"),
        ({"W": ""}, r"-c W=: expected an integer, got ''"),
        ({"W": True}, r"-c W=True: expected an integer, got True"),
        ({"Q": "3"}, r"-c Q=3: unknown constant 'Q'; the constants are: W, H"),
        ({"VC": "3"}, r"-c VC=3: unknown constant 'VC'; the constants are: W, H"),
    ],
)
def test_override_errors(overrides, pattern):
    with pytest.raises(OverrideError, match=pattern) as info:
        lang.load_string(CONSTS, "t.sg", overrides)
    error = info.value
    assert error.span is None and error.line is None
    assert str(error) == error.format()
    assert error.format().startswith("<command line>: -c ")


def test_override_error_rendering_and_no_constants():
    with pytest.raises(OverrideError) as info:
        lang.load_string(CONSTS, "t.sg", {"W": "abc"})
    assert info.value.format() == "<command line>: -c W=abc: expected an integer, got 'abc'"
    with pytest.raises(OverrideError, match=re.escape(
        "-c W=5: unknown constant 'W'; the scenario declares no constants"
    )):
        lang.load_string(GRID + ROBOT + GOAL + MOVER, "t.sg", {"W": "5"})


def test_override_does_not_hide_unknown_names_in_the_default():
    with pytest.raises(UnknownNameError, match="unknown name 'Z'") as info:
        lang.load_string("const A = Z;" + REST, "t.sg", {"A": "1"})
    assert (info.value.line, info.value.column) == (1, 11)


def test_override_can_make_a_scenario_invalid_with_a_position():
    with pytest.raises(InvalidValueError, match="grid width must be a positive integer, got 0") as info:
        lang.load_string(CONSTS, "t.sg", {"W": "0"})
    assert (info.value.line, info.value.column) == (2, 6)
