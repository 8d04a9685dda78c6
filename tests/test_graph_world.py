"""General world graphs (docs/semantics.md section 10.4, issue 14 item 4).

* the language: ``graph { node ...; edge ...; action ...; sees ...; }`` parses, prints back
  (examples/office_graph.sg and random graph worlds) and reports file:line:col errors
  (exit 2) for unknown nodes, duplicate labels and nodes, and the grid-only parts;
* the world tables of `symgame.world.graph_world` (labelled R edges, the movers' padded
  adjacency, explicit and range visibility, degrees above 4 with exact tables);
* a grid written as a graph (tests/graph_worlds.py) gives the values and counts of the grid
  with a compass robot, on examples and hypothesis worlds, in every refinement;
* hand-computed values on a triangle (uniform, stay, chase, avoid);
* explicit == symbolic == hybrid (counts exact, values 1e-6), game <= lifted <= MDP, and
  Storm's values of the exported MDP and lifted chain, on the example and random graphs;
* ``symgame check`` and ``symgame render`` on a graph world.
"""

from __future__ import annotations

import re
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from graph_worlds import compass, grid_as_graph
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import graph_worlds, worlds
from test_engines_agree import _assert_same

import lang
from lang.errors import LanguageError
from symgame.cli import main
from symgame.engines import get_engine
from symgame.export.prism import world_mdp
from symgame.model import Movement, Mover, MoverRule, Refinement
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.world import build_world

try:  # Storm is the oracle of the export tests (tests/test_storm_oracle.py)
    from test_export_prism import storm_model
    from test_storm_oracle import CHAIN_PROPERTY, MDP_PROPERTY, lifted_text, storm_value
except ImportError:  # pragma: no cover - without stormpy the Storm tests skip
    storm_model = None

ROOT = Path(__file__).resolve().parent.parent
OFFICE = ROOT / "examples" / "office_graph.sg"
TOL = 1e-6
ALL = [Refinement.NONE, Refinement.ONE_STEP, Refinement.MULTI_STEP, Refinement.REGIONS, Refinement.COMPONENTS]


def _solve(engine: str, scenario, refinement=Refinement.ONE_STEP, *, mdp=True, naive=True):
    opts = SolveOptions(refinement=refinement, mdp=mdp, naive=naive, tolerance=1e-10)
    return get_engine(engine).solve(scenario, opts, silent())


def _same_values_and_counts(a, b) -> None:
    """The grid and its graph: same values and the same counts (same numbering, same strategy)."""
    for model in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, model), getattr(b, model)
        assert x.value == pytest.approx(y.value, abs=TOL), model
        assert (x.states, x.choices, x.transitions) == (y.states, y.choices, y.transitions), model


def _refinements(scenario):
    return [r for r in ALL if r is not Refinement.REGIONS or scenario.regions]


# --- the language ------------------------------------------------------------------------------

TRIANGLE = """\
scenario "triangle";
graph {{
  node a at (0, 0); node b at (1, 0); node c at (0, 1);
  edge a - b - c - a;
  action go: a -> b, b -> c;
}}
view 5;
robot at a;
goal c;
mover VC at c{model};
"""


def test_office_example_parses_and_prints_back():
    s = lang.load_file(OFFICE)
    g = s.graph
    assert g is not None and g.n_nodes == 11 and len(g.links) == 13 and g.labels == ("east", "west", "south", "north")
    assert s.robot.movement is Movement.GRAPH and s.robot.start == g.cell("office1")
    assert s.movers[1].rule is MoverRule.TOWARD and s.movers[1].target == g.cell("office2")
    assert lang.load_string(lang.format_scenario(s)) == s


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph_worlds(regions=2))
def test_random_graph_worlds_print_back(scenario):
    assert lang.load_string(lang.format_scenario(scenario)) == scenario


def test_grid_written_as_graph_prints_back():
    s = grid_as_graph(compass(lang.load_file(ROOT / "examples" / "sc5_corridor.sg", {"L": 8})))
    assert lang.load_string(lang.format_scenario(s)) == s


GRAPH = "graph {\n  node a at (0, 0); node b at (1, 0);\n  edge a - b;\n  action go: a -> b, b -> a;\n}\n"
TAIL = "robot at a;\ngoal b;\nmover VC at b;\n"

ERRORS = [
    # (text, error pattern, line, column)
    (GRAPH.replace("edge a - b;", "edge a - z;") + TAIL, r"unknown node 'z'; the nodes are: a, b", 3, 12),
    (GRAPH.replace("b -> a;", "b -> a, a -> b;") + TAIL, r"label 'go' appears twice at node 'a' \(first at 4:14\)", 4, 30),
    (GRAPH.replace("node b at (1, 0);", "node b at (1, 0); node a at (2, 0);") + TAIL,
     r"duplicate name 'a': already declared as a node", 2, 44),
    (GRAPH + TAIL.replace("mover VC at b", "mover VC at q"), r"unknown node 'q'", 8, 13),
    (GRAPH + TAIL.replace("robot at a", "robot at q"), r"unknown node 'q'", 6, 10),
    (GRAPH + TAIL.replace("goal b", "goal q"), r"unknown node 'q'", 7, 6),
    (GRAPH + TAIL.replace("mover VC at b", "mover VC at b toward q 0.5"), r"unknown node 'q'", 8, 22),
    (GRAPH + TAIL.replace("robot at a", "robot at (0, 0)"), r"graph world: name a node instead of a cell", 6, 10),
    (GRAPH + TAIL.replace("robot at a", "robot at a facing E"), r"no heading: .*drop 'facing'", 6, 1),
    (GRAPH + TAIL.replace("robot at a", "robot at a moves compass"), r"drop 'moves'", 6, 1),
    (GRAPH + "grid 2 x 2;\n" + TAIL, r"a 'grid' or a 'graph', not both", 1, 1),
    (GRAPH + "view 2 fov 90;\n" + TAIL, r"no field of view", 6, 12),
    (GRAPH.replace("}", "  sees a: b;\n}") + "view 2;\n" + TAIL, r"explicit 'sees' lists.*'view'", 7, 1),
    (GRAPH.replace("}", "  sees a: b;\n  sees a: b;\n}") + TAIL, r"a second 'sees' list for node 'a'", 6, 3),
    (GRAPH.replace("node b at (1, 0);", "node b at (1, 0); node c at (2, 0);") + TAIL.replace("goal b", "goal c"),
     r"goal node 'c' cannot be reached", 7, 6),
    (GRAPH.replace("node b at (1, 0);", "node b at (1, 0); node c at (2, 0);").replace(
        "action go: a -> b, b -> a;", "action go: a -> b;\n  action back: a -> c;") + TAIL.replace("goal b", "goal c"),
     r"can reach node 'b', which has no edge of the robot out of it", 7, 10),
    (GRAPH.replace("edge a - b;", "edge a - a;") + TAIL, r"edge from node 'a' to itself", 3, 12),
    (GRAPH.replace("action go: a -> b, b -> a;", "action go: a -> b, b -> a;\n  action wait: a -> a;") + TAIL,
     r"edge 'wait' goes from node 'a' to itself", 5, 21),
    (GRAPH + TAIL.replace("goal b", "goal rect a to b"), r"'rect' needs a grid", 7, 6),
    (GRAPH + "obstacle a;\n" + TAIL, r"no obstacles or maps", 6, 1),
    ("grid 3 x 3;\nrobot at (0, 0) facing E;\ngoal hall;\nmover VC at (2, 2);\n", r"'hall' is not a cell", 3, 6),
    ("grid 3 x 3;\nrobot at (0, 0);\ngoal (2, 2);\nmover VC at (2, 2);\n", r"needs a heading on a grid", 2, 1),
]


@pytest.mark.parametrize("text,pattern,line,column", ERRORS)
def test_graph_errors_have_file_line_col(text, pattern, line, column):
    with pytest.raises(LanguageError) as info:
        lang.load_string(text, "t.sg")
    err = info.value
    assert re.search(pattern, str(err)), str(err)
    assert (err.span.line, err.span.column) == (line, column), str(err)
    assert str(err).startswith(f"t.sg:{line}:{column}:"), str(err)


def test_cli_error_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.sg"
    path.write_text(GRAPH.replace("edge a - b;", "edge a - z;") + TAIL)
    assert main(["check", str(path)]) == 2
    assert f"{path}:3:12:" in capsys.readouterr().err


def test_check_summary_names_the_graph(capsys):
    assert main(["check", str(OFFICE)]) == 0
    out = capsys.readouterr().out
    assert "11 nodes, 13 mover edges, 21 robot edges (labels east, west, south, north)" in out
    assert "R at office1" in out and "visitor at meeting, cleaner at kitchen" in out
    assert "explicit 'sees' lists" in out


# --- the world tables --------------------------------------------------------------------------


def test_world_tables_of_the_office():
    s = lang.load_file(OFFICE)
    w = build_world(s)
    g = s.graph
    i = g.names.index
    assert w.robot.actions == g.labels and not w.robot.has_heading and w.robot.edge_width == 4
    assert w.robot.succ[i("hall0"), g.labels.index("north")] == i("office1")
    assert w.robot.succ[i("office1"), g.labels.index("east")] == i("hall1")
    assert w.robot.succ[i("hall2"), g.labels.index("north")] == -1  # R may not enter office 2
    assert (w.robot.succ[i("office2")] == -1).all()
    assert sorted(w.mover.moves[i("hall4")][w.mover.moves[i("hall4")] >= 0]) == sorted(
        [i("hall3"), i("office3"), i("lobby")])
    vis = w.visible.toarray()
    assert vis[i("office1"), i("hall0")] and not vis[i("office1"), i("hall2")]
    assert vis[i("office1"), i("hall3")] and vis[i("kitchen"), i("hall3")]  # a camera
    assert vis[i("lobby"), i("lobby")]


def test_range_visibility_has_no_occlusion():
    text = ("graph { node a at (0, 0); node b at (2, 0); node c at (5, 0); node d at (1, 1);\n"
            "edge a - b - c; action e: a -> b, b -> c, c -> b, d -> a; }\n"
            "view 2 diamond;\nrobot at a;\ngoal c;\nmover VC at c;\n")
    vis = build_world(lang.load_string(text)).visible.toarray()
    # a sees b (distance 2) and d (1 + 1), not c (5); no obstacle is ever in the way
    assert vis[0].tolist() == [True, True, False, True]
    assert vis[3].tolist() == [True, True, False, True]  # d to b: |1| + |1| = 2


def test_degree_above_four_has_exact_tables():
    """A hub with 6 neighbours: stay 1/7, chase 1/2, rest uniform; every row sums to exactly 1."""
    nodes = "".join(f"node l{k} at ({k}, 2); " for k in range(6))
    edges = "".join(f"edge hub - l{k}; " for k in range(6))
    acts = ", ".join([f"hub -> l{k}" for k in range(1)] + [f"l{k} -> hub" for k in range(6)])
    text = (f"graph {{ node hub at (3, 0); {nodes}{edges} action go: {acts}; }}\n"
            "robot at l0;\ngoal hub;\nmover VC at l3 stay 1/7 chase 1/2;\n")
    s = lang.load_string(text)
    w = build_world(s)
    assert w.mover.moves.shape == (7, 6)
    t = w.move_table(0)
    F = 7
    cells = np.tile(np.arange(F), F)
    rcells = np.repeat(np.arange(F), F)
    row, new, num, den = t.exact_steps(cells, rcells)
    sums = [sum((Fraction(int(a), int(b)) for a, b, r in zip(num, den, row) if r == k), Fraction(0))
            for k in range(cells.size)]
    assert all(x == 1 for x in sums)
    # R on l0, mover on the hub: chase 1/2 to l0 (the only closest), uniform 1 - 1/7 - 1/2 over 6, stay 1/7
    k = int(np.flatnonzero((cells == 0) & (rcells == 1))[0])
    dist = {int(n): Fraction(int(a), int(b)) for a, b, n, r in zip(num, den, new, row) if r == k}
    assert dist[1] == Fraction(1, 2) + Fraction(5, 14) / 6 and dist[0] == Fraction(1, 7)
    assert dist[2] == Fraction(5, 14) / 6
    explicit = _solve("explicit", s)
    _assert_same(_solve("hybrid", s), explicit)


# --- hand-computed values ----------------------------------------------------------------------


@pytest.mark.parametrize("model,value", [
    # R a -> b -> c (goal), the mover starts on c; everything is visible (view 5, no occlusion).
    # R's first step takes it to b; then the mover moves; then R's only action takes it onto c,
    # where a mover still on c is a collision *on the goal*, which counts as success
    # (docs/semantics.md section 3). So R fails exactly when the mover steps onto b.
    # uniform: a or b, 1/2 each: 1/2.
    ("", Fraction(1, 2)),
    # stay 1/2: c (1/2, success on the goal), a (1/4), b (1/4, collision): 3/4.
    (" stay 1/2", Fraction(3, 4)),
    # chase 1: R is on b; the mover's neighbours a (distance 1 to b) and b (0 < d(c, b) = 1):
    # it steps onto b: 0.
    (" chase 1", Fraction(0)),
    # avoid 1: d(c, b) = 1, neighbours a (1) and b (0): none strictly farther, so the mass stays
    # on c: 1.
    (" avoid 1", Fraction(1)),
    # avoid 1/2: 1/2 stays on c, 1/4 to a, 1/4 to b: 3/4.
    (" avoid 1/2", Fraction(3, 4)),
    # chase 1/3: 1/3 to b, uniform 2/3 split a / b: fails with 1/3 + 1/3: 1/3.
    (" chase 1/3", Fraction(1, 3)),
])
def test_triangle_values_by_hand(model, value):
    s = lang.load_string(TRIANGLE.format(model=model))
    for engine in ("explicit", "hybrid"):
        r = _solve(engine, s)
        for name in ("game", "lifted", "mdp"):
            assert getattr(r, name).value == pytest.approx(float(value), abs=TOL), (engine, name)


# --- a grid written as a graph -----------------------------------------------------------------


@pytest.mark.parametrize("name,constants", [("tiny_3x3.sg", {}), ("sc5_corridor.sg", {"L": 4}),
                                            ("warehouse_compass.sg", {"W": 5, "H": 5}),
                                            ("sc4_exit_crowd.sg", None)])
def test_grid_as_graph_equals_compass_grid_on_examples(name, constants):
    path = ROOT / "examples" / name
    if constants is None:
        s = lang.load_file(path)
        if s.free_cell_count > 40:
            # the exit crowd on a smaller floor: the same movers and models, toward the same exit
            s = replace(s, width=min(s.width, 5), height=min(s.height, 5), obstacles=frozenset(
                c for c in s.obstacles if c[0] < 5 and c[1] < 5), cameras=frozenset(), regions=(),
                robot=replace(s.robot, goals=frozenset({(4, 4)})),
                movers=tuple(replace(m, start=(4, 3 - k), target=None if m.target is None else (4, 4))
                             for k, m in enumerate(s.movers[:2])))
    else:
        s = lang.load_file(path, constants)
    s = compass(s)
    g = grid_as_graph(s)
    for refinement in _refinements(s):
        _same_values_and_counts(_solve("explicit", s, refinement), _solve("explicit", g, refinement))


def test_grid_as_graph_equals_compass_grid_quick():
    """The default run's case: SC1 on 4 x 3 with view 1 (partly observable), one-step and components."""
    s = compass(lang.load_file(ROOT / "examples" / "sc1_grid.sg", {"W": 4, "H": 3}))
    s = replace(s, view_range=1)
    g = grid_as_graph(s)
    for refinement in (Refinement.ONE_STEP, Refinement.COMPONENTS):
        _same_values_and_counts(_solve("explicit", s, refinement), _solve("explicit", g, refinement))


@st.composite
def _compass_worlds(draw):
    s = draw(worlds(max_side=4, regions=draw(st.sampled_from([0, 2]))))
    movers = tuple(draw(st.sampled_from([m, replace(m, stay=Fraction(1, 3)),
                                         Mover(m.name, m.start, Fraction(0), MoverRule.CHASE, Fraction(1, 2))]))
                   for m in s.movers)
    return compass(replace(s, movers=movers, robot=replace(s.robot, slip=draw(st.sampled_from(
        [Fraction(0), Fraction(1, 5)])))))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_compass_worlds(), st.sampled_from(ALL))
def test_grid_as_graph_equals_compass_grid_on_random_worlds(scenario, refinement):
    if refinement is Refinement.REGIONS and not scenario.regions:
        refinement = Refinement.COMPONENTS
    a = _solve("explicit", scenario, refinement)
    b = _solve("explicit", grid_as_graph(scenario), refinement)
    _same_values_and_counts(a, b)


def test_grid_as_graph_can_fail():
    """The equivalence test sees a difference: drop one R edge of the graph and a value changes."""
    s = compass(lang.load_file(ROOT / "examples" / "tiny_3x3.sg"))
    g = grid_as_graph(s)
    steps = tuple(st_ for st_ in g.graph.steps if st_[0] != 0 or st_[1] != 1)  # no E out of (0, 0)
    cut = replace(g, graph=replace(g.graph, steps=steps))
    assert _solve("explicit", cut).mdp.value < _solve("explicit", s).mdp.value - 1e-3


# --- engines agree, bounds hold, Storm -----------------------------------------------------------


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph_worlds(regions=2), st.sampled_from(ALL))
def test_engines_agree_and_bounds_on_random_graphs(scenario, refinement):
    if refinement is Refinement.REGIONS and not scenario.regions:
        refinement = Refinement.ONE_STEP
    explicit = _solve("explicit", scenario, refinement)
    _assert_same(_solve("hybrid", scenario, refinement), explicit)
    if refinement in (Refinement.NONE, Refinement.ONE_STEP):
        _assert_same(_solve("symbolic", scenario, refinement, mdp=False, naive=False),
                     _solve("explicit", scenario, refinement, mdp=False, naive=False))
    assert explicit.game.value <= explicit.lifted.value + TOL
    assert explicit.lifted.value <= explicit.mdp.value + TOL
    coarse = _solve("explicit", scenario, Refinement.NONE, mdp=False, naive=False)
    assert coarse.game.value <= _solve("explicit", scenario, Refinement.ONE_STEP, mdp=False, naive=False).game.value + TOL


@pytest.mark.parametrize("refinement", [r for r in ALL if r is not Refinement.MULTI_STEP])  # multi-step: 120k blocks
def test_engines_agree_on_the_office(refinement):
    s = lang.load_file(OFFICE)
    explicit = _solve("explicit", s, refinement)
    _assert_same(_solve("hybrid", s, refinement), explicit)
    assert explicit.game.value <= explicit.lifted.value + TOL <= explicit.mdp.value + 2 * TOL


def test_symbolic_agrees_on_the_office():
    s = lang.load_file(OFFICE)
    _assert_same(_solve("symbolic", s, Refinement.NONE, mdp=False, naive=False),
                 _solve("explicit", s, Refinement.NONE, mdp=False, naive=False))


def _storm_checks(scenario) -> None:
    result = _solve("explicit", scenario, naive=False)
    assert storm_value(world_mdp(scenario), MDP_PROPERTY, exact=False) == pytest.approx(result.mdp.value, abs=TOL)
    assert storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=False) == pytest.approx(
        result.lifted.value, abs=TOL)
    pomdp, _ = storm_model(world_mdp(scenario, pomdp=True))
    mdp, _ = storm_model(world_mdp(scenario))
    assert pomdp.nr_states == mdp.nr_states


def test_storm_agrees_on_the_office():
    pytest.importorskip("stormpy")
    _storm_checks(lang.load_file(OFFICE))


def test_storm_agrees_on_random_graphs():
    pytest.importorskip("stormpy")
    _storm_on_random_graphs()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph_worlds(movers=1))
def _storm_on_random_graphs(scenario):
    _storm_checks(scenario)


# --- render --------------------------------------------------------------------------------------


def test_render_draws_a_graph_world(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "office.png"
    assert main(["render", str(OFFICE), "-o", str(out), "--view", "hall2", "--values", "--strategy"]) == 0
    assert out.stat().st_size > 10_000 and "graph of 11 nodes" in capsys.readouterr().out
    assert main(["render", str(OFFICE), "-o", str(tmp_path / "x.png"), "--view", "nowhere"]) == 2
    assert "give a node name" in capsys.readouterr().err
