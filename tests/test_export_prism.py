"""Tests of the PRISM export (`symgame.export`): expressions, parseability and model sizes.

Oracles: an independent evaluator of PRISM expressions (below) run on every generated
cell-set, lookup and visibility formula against the set it encodes; Storm's PRISM parser and
model builder (stormpy) for every format; the explicit engine's world MDP
(`symgame.explicit.mdp.build_world_mdp`: state, choice and observation counts) and abstract
game (number of blocks); and the counts of SEMANTICS.md section 5.

The Storm helpers here are shared with tests/test_storm_oracle.py.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
import stormpy
from stormpy.models import ModelType
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from symgame.world.cells import cell_tables
from symgame.explicit.game import build_abstract_game
from symgame.explicit.mdp import build_world_mdp
from symgame.export import ExportError
from symgame.export.expr import cells_expr, lookup_tree
from symgame.export.game import SmgCounts, game_counts, predicted_counts
from symgame.explicit.engine import ExplicitEngine
from symgame.export.prism import FORMATS, export, lifted_dtmc
from symgame.export.world import WorldText, mover_vars
from symgame.model import Cell, Heading, Mover, Refinement, Robot, Scenario
from symgame.results import SolveOptions, UnsupportedError
from symgame.world import build_world
from strategies import worlds



def solved(scenario: Scenario, options: SolveOptions):
    """Return the explicit engine's game solve of ``scenario`` (the exporter runs no engine itself)."""
    from symgame.progress import silent

    opts = SolveOptions(refinement=options.refinement, lift=False, mdp=False, naive=False, precision=options.precision)
    return ExplicitEngine().solve(scenario, opts, silent())


def synthesise(scenario: Scenario, options: SolveOptions):
    """Return the explicit engine's strategy table for ``scenario`` and its game value."""
    result = solved(scenario, options)
    return result.strategy.observation_table(scenario.name), float(result.game.value)


# --- scenarios -----------------------------------------------------------------------------


def make(width: int, height: int, *, obstacles=(), cameras=(), view_range: int = 3,
         movers: tuple[Cell, ...] | None = None, start: Cell = (0, 0), heading: Heading = Heading.E,
         goal: Cell | None = None, name: str | None = None) -> Scenario:
    """Return a scenario; by default SC1 (R at the top left facing E, goal and VC bottom right)."""
    goal = goal if goal is not None else (width - 1, height - 1)
    movers = movers if movers is not None else (goal,)
    return Scenario(
        width=width, height=height, obstacles=frozenset(obstacles),
        robot=Robot(start=start, heading=heading, goals=frozenset({goal})),
        movers=tuple(Mover(f"V{i + 1}", c) for i, c in enumerate(movers)),
        view_range=view_range, cameras=frozenset(cameras), name=name,
    )


SC1_3 = make(3, 3, name="SC1 3x3")
SC1_4 = make(4, 4, name="SC1 4x4")
SCENARIOS = {
    "sc1-3x3": SC1_3,
    "sc1-4x4": SC1_4,
    "obstacle-camera-4x4": make(4, 4, obstacles={(1, 2), (2, 1)}, cameras={(3, 0)}, view_range=1),
    "two-movers-3x3": make(3, 3, movers=((2, 2), (0, 2)), view_range=1),
}
"""The small scenarios of the brief: SC1 3x3 and 4x4, an obstacle and a camera, two movers."""

# SEMANTICS.md section 5: reachable states and choices of the world MDP
KNOWN_COUNTS = {"sc1-3x3": (290, 506), "sc1-4x4": (967, 1762)}

# --- an independent evaluator of PRISM expressions ---------------------------------------

_TOKEN = re.compile(r"\s*(<=|>=|!=|[A-Za-z_][A-Za-z_0-9]*|\d+|[()!&|=<>?:+\-*/])")


def _tokens(text: str) -> list[str]:
    pos, out = 0, []
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise ValueError(f"cannot tokenise {text[pos:pos + 20]!r}")
        out.append(m.group(1))
        pos = m.end()
    return out


def to_python(text: str) -> str:
    """Translate a PRISM expression (the subset the exporter writes) into Python source.

    Precedence, loosest first: ``c ? a : b``, ``|``, ``&``, ``!``, relations, ``+ -``, ``* /``.
    """
    toks = _tokens(text)
    pos = 0

    def peek() -> str | None:
        return toks[pos] if pos < len(toks) else None

    def take(expected: str | None = None) -> str:
        nonlocal pos
        tok = toks[pos]
        if expected is not None and tok != expected:
            raise ValueError(f"expected {expected!r}, got {tok!r} in {text!r}")
        pos += 1
        return tok

    def ite() -> str:
        cond = disj()
        if peek() == "?":
            take("?")
            a = ite()
            take(":")
            b = ite()
            return f"(({a}) if ({cond}) else ({b}))"
        return cond

    def disj() -> str:
        parts = [conj()]
        while peek() == "|":
            take()
            parts.append(conj())
        return parts[0] if len(parts) == 1 else "(" + " or ".join(parts) + ")"

    def conj() -> str:
        parts = [neg()]
        while peek() == "&":
            take()
            parts.append(neg())
        return parts[0] if len(parts) == 1 else "(" + " and ".join(parts) + ")"

    def neg() -> str:
        if peek() == "!":
            take()
            return f"(not {neg()})"
        return rel()

    def rel() -> str:
        left = add()
        if peek() in ("=", "!=", "<=", ">=", "<", ">"):
            op = take()
            op = "==" if op == "=" else op
            return f"({left} {op} {add()})"
        return left

    def add() -> str:
        out = mul()
        while peek() in ("+", "-"):
            op = take()
            out = f"({out} {op} {mul()})"
        return out

    def mul() -> str:
        out = unary()
        while peek() in ("*", "/"):
            op = take()
            out = f"({out} {op} {unary()})"
        return out

    def unary() -> str:
        if peek() == "-":
            take()
            return f"(-{unary()})"
        tok = take()
        if tok == "(":
            inner = ite()
            take(")")
            return inner
        if tok in ("true", "false"):
            return "True" if tok == "true" else "False"
        return tok

    out = ite()
    if pos != len(toks):
        raise ValueError(f"trailing tokens {toks[pos:]} in {text!r}")
    return out


def evaluator(text: str):
    """Return a function of keyword variables that evaluates the PRISM expression ``text``."""
    code = compile(to_python(text), "<prism>", "eval")
    return lambda **env: eval(code, {"__builtins__": {}}, env)


def test_evaluator_precedence() -> None:
    """The test evaluator itself: PRISM precedence, ternaries and negation."""
    f = evaluator("x=1|y=2&!z=3 ? x+1 : (y<=2 ? 7 : -1)")
    assert f(x=1, y=0, z=3) == 2
    assert f(x=0, y=2, z=3) == 7
    assert f(x=0, y=2, z=4) == 1
    assert f(x=0, y=5, z=4) == -1


# --- Storm helpers (shared with test_storm_oracle.py) -------------------------------------


def storm_program(text: str):
    """Return Storm's parse of PRISM ``text``."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.prism"
        path.write_text(text)
        return stormpy.parse_prism_program(str(path))


def storm_model(text: str, prop: str | None = None, *, exact: bool = False):
    """Return ``(model, properties)`` built by Storm from PRISM ``text`` (rational if ``exact``)."""
    program = storm_program(text)
    props = stormpy.parse_properties(prop, program) if prop else []
    builder = stormpy.build_model[stormpy.Rational] if exact else stormpy.build_model
    return (builder(program, props) if props else builder(program)), props


# --- cell-set expressions --------------------------------------------------------------------


@st.composite
def masks(draw):
    """Draw a grid, a box inside it and ``want`` / ``care`` masks over the box."""
    width, height = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    x0, y0 = draw(st.integers(0, width - 1)), draw(st.integers(0, height - 1))
    bw, bh = draw(st.integers(1, width - x0)), draw(st.integers(1, height - y0))
    bits = st.lists(st.booleans(), min_size=bw * bh, max_size=bw * bh)
    want = np.array(draw(bits), dtype=bool).reshape(bh, bw)
    care = np.array(draw(bits), dtype=bool).reshape(bh, bw)
    return width, height, x0, y0, want, care


@settings(max_examples=300, deadline=None)
@given(masks())
def test_cells_expr_is_exact(case) -> None:
    """A cell-set expression holds on every wanted cell, on no cared-for unwanted cell and
    on no cell outside its box."""
    width, height, x0, y0, want, care = case
    f = evaluator(cells_expr(want, care, "u", "v", origin=(x0, y0), grid=(width, height)))
    bh, bw = want.shape
    for y in range(height):
        for x in range(width):
            got = f(u=x, v=y)
            inside = x0 <= x < x0 + bw and y0 <= y < y0 + bh
            if not inside:
                assert not got, (x, y)
            elif want[y - y0, x - x0]:
                assert got, (x, y)
            elif care[y - y0, x - x0]:
                assert not got, (x, y)


def test_cells_expr_is_compact() -> None:
    """A rectangle becomes one conjunction of bounds; the whole grid becomes ``true``."""
    full = np.ones((10, 10), dtype=bool)
    assert cells_expr(full, full, "x", "y") == "true"
    rect = np.zeros((10, 10), dtype=bool)
    rect[2:5, 3:9] = True
    assert cells_expr(rect, full, "x", "y").count("&") == 3
    assert cells_expr(np.zeros((3, 3), dtype=bool), full[:3, :3], "x", "y") == "false"


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.tuples(st.integers(0, 5), st.integers(0, 3)), st.integers(0, 2), min_size=1))
def test_lookup_tree(table) -> None:
    """The lookup returns the table's value on every key of the table."""
    f = evaluator(lookup_tree({k: str(v) for k, v in table.items()}, ("a", "b")))
    for (a, b), v in table.items():
        assert f(a=a, b=b) == v


# --- the world lookups -------------------------------------------------------------------------


def check_visibility_formulas(scenario: Scenario) -> None:
    """Assert that ``vis_j``, ``seen(c)`` and the per-cell visibility match the world layer."""
    world = build_world(scenario)
    wt = WorldText(world)
    visible = world.visible.toarray()
    cells = [world.grid.cell(i) for i in range(world.grid.n_free)]
    mx, my = mover_vars(1)
    vis = evaluator(wt.vis_expr(1))
    for c, (cx, cy) in enumerate(cells):
        seen = evaluator(wt.seen_expr(c))
        for p, (px, py) in enumerate(cells):
            assert vis(x=px, y=py, **{mx: cx, my: cy}) == visible[p, c], (p, c)
            assert seen(x=px, y=py) == visible[p, c], (p, c)
    for p in range(len(cells)):
        local = evaluator(wt.local_vis(p, 1))
        for c, (cx, cy) in enumerate(cells):
            assert local(**{mx: cx, my: cy}) == visible[p, c], (p, c)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_visibility_formulas(name: str) -> None:
    """The visibility lookups equal `symgame.world.visibility` on the fixed scenarios."""
    check_visibility_formulas(SCENARIOS[name])


@settings(max_examples=25, deadline=None)
@given(worlds(ends="random", movers=1))
def test_visibility_formulas_random(scenario: Scenario) -> None:
    """The visibility lookups equal `symgame.world.visibility` on random small worlds."""
    check_visibility_formulas(scenario)


def test_guards_and_moves_match_world_graphs() -> None:
    """R's forward guards and the movers' neighbourhood shapes match `symgame.world`."""
    scenario = SCENARIOS["obstacle-camera-4x4"]
    world = build_world(scenario)
    wt = WorldText(world)
    cells = [world.grid.cell(i) for i in range(world.grid.n_free)]
    for h in range(4):
        f = evaluator(wt.fwd_expr(h))
        for i, (x, y) in enumerate(cells):
            assert f(x=x, y=y) == (world.grid.neighbours[i, h] >= 0)
    moves = [(evaluator(g), dist) for g, dist in wt.mover_moves(1)]
    for i, (x, y) in enumerate(cells):
        matching = [dist for f, dist in moves if f(mx1=x, my1=y)]
        assert len(matching) == 1, (x, y)
        assert matching[0].count(":") == int((world.grid.neighbours[i] >= 0).sum())


# --- every format parses and builds ------------------------------------------------------------


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_world_mdp_sizes(name: str) -> None:
    """Storm's MDP of the export has symgame's (and SEMANTICS.md's) state and choice counts."""
    scenario = SCENARIOS[name]
    model, _ = storm_model(export(scenario, "prism-mdp", SolveOptions()))
    assert model.model_type == ModelType.MDP
    mdp = build_world_mdp(build_world(scenario))
    assert (model.nr_states, model.nr_choices) == (mdp.game.n_states, mdp.game.n_choices)
    assert model.nr_transitions == mdp.game.n_transitions
    if name in KNOWN_COUNTS:
        assert (model.nr_states, model.nr_choices) == KNOWN_COUNTS[name]
    assert model.labeling.get_states("goal").get_number_of_set_bits() == int(mdp.game.goal.sum())


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_world_pomdp_observations(name: str) -> None:
    """Storm's POMDP has the MDP's states and symgame's number of distinct observations."""
    scenario = SCENARIOS[name]
    model, _ = storm_model(export(scenario, "prism-pomdp", SolveOptions()))
    assert model.model_type == ModelType.POMDP
    world = build_world(scenario)
    mdp = build_world_mdp(world)
    ids = mdp.observations(world, cell_tables(world))
    assert model.nr_states == mdp.game.n_states
    assert model.nr_choices == mdp.game.n_choices
    assert model.nr_observations == len(np.unique(ids))


@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_lifted_dtmc_builds(name: str, refinement: Refinement) -> None:
    """The lifted chain is a DTMC whose every state has exactly one distribution."""
    options = SolveOptions(refinement=refinement)
    text = export(SCENARIOS[name], "prism-dtmc", options, solved(SCENARIOS[name], options).strategy)
    model, _ = storm_model(text)
    assert model.model_type == ModelType.DTMC
    assert model.nr_choices == model.nr_states


# --- the abstract game (prism-smg) ---------------------------------------------------------------


def storm_smg_counts(text: str) -> SmgCounts:
    """Return the sizes of the SMG that Storm builds from ``text``, as `SmgCounts`."""
    model, _ = storm_model(text)
    assert model.model_type == ModelType.SMG
    players = np.array([model.get_player_of_state(s) for s in range(model.nr_states)])
    assert set(players.tolist()) <= {0, 1}
    assert players[model.initial_states[0]] == 0  # the initial block is at R's turn
    selectors = model.labeling.get_states("selector").get_number_of_set_bits()
    return SmgCounts(states=model.nr_states, choices=model.nr_choices, transitions=model.nr_transitions,
                     blocks=model.nr_states - selectors, selectors=selectors,
                     player1=int((players == 0).sum()), player2=int((players == 1).sum()))


@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_smg_counts(name: str, refinement: Refinement) -> None:
    """Storm's SMG of the export has the states, choices, transitions and players that
    `predicted_counts` derives from the explicit engine's solved game."""
    scenario = SCENARIOS[name]
    got = storm_smg_counts(export(scenario, "prism-smg", SolveOptions(refinement=refinement)))
    assert got == predicted_counts(scenario, refinement)
    world = build_world(scenario)
    assert got.blocks == build_abstract_game(world, cell_tables(world), refinement).n_blocks


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(ends="random", movers=1))
def test_smg_counts_random(scenario: Scenario) -> None:
    """The same on random worlds up to 5x5, with obstacles and cameras."""
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        text = export(scenario, "prism-smg", SolveOptions(refinement=refinement))
        assert storm_smg_counts(text) == predicted_counts(scenario, refinement)


_FORMULA = re.compile(r"^formula (\w+) = (.*?);(?: //.*)?$", re.M)


def smg_formulas(text: str) -> dict[str, str]:
    """Return the formulas of an exported file by name."""
    return dict(_FORMULA.findall(text))


def check_smg_formulas(scenario: Scenario) -> None:
    """Assert that the smg's reveal formulas match visibility computed cell by cell here.

    For R at cell ``p`` facing ``h`` with the cell ``q`` ahead: ``new_X_Y`` = (X, Y) hidden
    from ``p`` and visible from ``q``; ``fwd_hides`` = some cell hidden from both;
    ``fwd_split`` = a far mover has two or more outcomes (appear at a new cell / stay
    hidden); ``ahead1`` = mover 1's cell visible from ``q``. For R at ``p``: ``rim_X_Y`` =
    (X, Y) hidden with a visible free neighbour, ``deep`` = some hidden cell has none,
    ``see_X_Y`` = (X, Y) visible.
    """
    world = build_world(scenario)
    grid = world.grid
    text = export(scenario, "prism-smg", SolveOptions())
    formulas = {name: evaluator(expr) for name, expr in smg_formulas(text).items()}
    visible = world.visible.toarray()
    cells = [grid.cell(i) for i in range(grid.n_free)]
    nbrs = [[int(n) for n in grid.neighbours[c] if n >= 0] for c in range(grid.n_free)]

    def holds(prefix: str, c: int, **env) -> bool:
        name = f"{prefix}_{cells[c][0]}_{cells[c][1]}"
        return bool(formulas[name](**env)) if name in formulas else False

    for p, (px, py) in enumerate(cells):
        hidden = [c for c in range(grid.n_free) if not visible[p, c]]
        rim = [c for c in hidden if any(visible[p, n] for n in nbrs[c])]
        assert bool(formulas["deep"](x=px, y=py)) == (len(rim) < len(hidden))
        for c in range(grid.n_free):
            assert holds("rim", c, x=px, y=py) == (c in rim), (p, c)
            see = formulas.get(f"see_{cells[c][0]}_{cells[c][1]}")
            if see is not None:
                assert bool(see(x=px, y=py)) == visible[p, c]
        for h in range(4):
            q = int(grid.neighbours[p, h])
            if q < 0:
                continue  # R cannot step forward: the formulas are don't-care here
            new = [c for c in hidden if visible[q, c]]
            env = {"x": px, "y": py, "h": h}
            for c in range(grid.n_free):
                assert holds("new", c, **env) == (c in new), (p, h, c)
                mx, my = cells[c]
                assert bool(formulas["ahead1"](mx1=mx, my1=my, **env)) == visible[q, c]
            stays = len(hidden) > len(new)
            assert bool(formulas["fwd_hides"](**env)) == stays
            assert bool(formulas["fwd_split"](**env)) == (len(new) + stays >= 2)


@pytest.mark.parametrize("name", ["sc1-4x4", "obstacle-camera-4x4"])
def test_smg_formulas(name: str) -> None:
    """The smg's reveal formulas are exact on the fixed scenarios."""
    check_smg_formulas(SCENARIOS[name])


@settings(max_examples=15, deadline=None)
@given(worlds(ends="random", movers=1))
def test_smg_formulas_random(scenario: Scenario) -> None:
    """The smg's reveal formulas are exact on random small worlds."""
    check_smg_formulas(scenario)


def test_smg_text_is_exact_and_symbolic() -> None:
    """Probabilities are exact fractions, and the file has commands per cell, not per state."""
    scenario = make(6, 6, obstacles={(2, 2), (3, 3)}, movers=((5, 5), (0, 5)), view_range=2)
    text = export(scenario, "prism-smg", SolveOptions())
    assert not re.search(r"\d\.\d", text)  # no decimals anywhere
    probabilities = set(re.findall(r"(?<![\w.])(\d+/\d+):", text))
    assert probabilities and probabilities <= {"1/2", "1/3", "1/4"}
    commands = [line for line in text.splitlines() if line.startswith("  [")]
    free = 36 - 2
    assert len(commands) <= 2 * (2 * free + 12) + 12  # per mover: cells it moves from or appears at
    assert len(commands) < predicted_counts(scenario).states / 10
    assert "[reveal]" in text and "[move2]" in text


# --- errors, the CLI, speed --------------------------------------------------------------------


def test_errors() -> None:
    """Unknown formats and unsupported refinements are `UnsupportedError`s naming the value."""
    with pytest.raises(ExportError, match="unknown export format 'prism-ctmc'; allowed: prism-mdp"):
        export(SC1_3, "prism-ctmc", SolveOptions())
    for fmt in ("prism-dtmc", "prism-smg"):
        with pytest.raises(UnsupportedError, match="refinements none, one-step, not 'multi-step'"):
            export(SC1_3, fmt, SolveOptions(refinement=Refinement.MULTI_STEP))
    strategy, _ = synthesise(SC1_3, SolveOptions())
    two = SCENARIOS["two-movers-3x3"]
    with pytest.raises(ExportError, match="has 1 movers, the scenario has 2"):
        lifted_dtmc(two, strategy)


def test_cli_export(tmp_path: Path) -> None:
    """``symgame export`` writes every format to a file that Storm parses."""
    import lang
    from symgame.cli import main

    src = tmp_path / "tiny.sg"
    src.write_text(lang.format_scenario(SC1_3))
    for fmt in FORMATS:
        out = tmp_path / f"model-{fmt}.prism"
        assert main(["export", str(src), "--format", fmt, "-o", str(out)]) == 0
        storm_program(out.read_text())
    bad = tmp_path / "bad.prism"
    assert main(["export", str(src), "--format", "prism-smg", "--refine", "regions", "-o", str(bad)]) == 2


def test_export_10x10_is_compact() -> None:
    """A 10x10 world with obstacles and a camera exports to compact files Storm parses.

    How fast (under a second of CPU per format) is measured by bench/timings.py.
    """
    rng = np.random.default_rng(7)
    cells = [(x, y) for y in range(10) for x in range(10)]
    picks = rng.choice(len(cells), size=12, replace=False)
    obstacles = {cells[i] for i in picks} - {(0, 0), (9, 9), (0, 1), (1, 0), (8, 9), (9, 8)}
    scenario = make(10, 10, obstacles=obstacles, cameras={(5, 0)} - obstacles or set())
    for fmt in ("prism-mdp", "prism-pomdp", "prism-smg"):
        text = export(scenario, fmt, SolveOptions())
        assert len(text) < 200_000, fmt
    strategy, _ = synthesise(scenario, SolveOptions())
    text = lifted_dtmc(scenario, strategy)
    assert len(text) < 300_000
    storm_program(text)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(ends="random", movers=1))
def test_random_worlds_build(scenario: Scenario) -> None:
    """On random small worlds, Storm's MDP and POMDP sizes equal symgame's."""
    model, _ = storm_model(export(scenario, "prism-pomdp", SolveOptions()))
    world = build_world(scenario)
    mdp = build_world_mdp(world)
    assert (model.nr_states, model.nr_choices) == (mdp.game.n_states, mdp.game.n_choices)
    assert model.nr_observations == len(np.unique(mdp.observations(world, cell_tables(world))))


# --- the size table of docs/export.md ------------------------------------------------------------

DOCS = Path(__file__).resolve().parent.parent / "docs" / "export.md"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
_ROW = re.compile(r"^\| `(\w+\.sg)` " + r"\| ([\d,]+) " * 7 + r"\|$", re.M)
"""A row of the size table: the example, then seven numbers."""


def _size_rows() -> dict[str, tuple[int, ...]]:
    """Return the rows of the smg size table: example -> its seven numbers."""
    return {m[0]: tuple(int(v.replace(",", "")) for v in m[1:]) for m in _ROW.findall(DOCS.read_text())}


def _size_params() -> list:
    """One parameter per row, and one for Storm's build of rows up to 200 free cells; rows
    above 60 free cells are slow (SC1 10x10's counts are also checked by a slow test)."""
    params = []
    for name, row in sorted(_size_rows().items()):
        marks = [pytest.mark.slow] if row[0] > 60 else []
        params.append(pytest.param(name, False, id=name, marks=marks))
        if row[0] <= 200:
            params.append(pytest.param(name, True, id=f"{name}-storm", marks=marks))
    return params


def test_size_table_lists_every_example() -> None:
    """The table has a row per example file: the smg export takes every robot, slip and graph
    world (a compass robot whose slip turns it included, `symgame.export.game_slip`)."""
    import lang

    names = [path.name for path in EXAMPLES.glob("*.sg")]
    assert sorted(_size_rows()) == sorted(names)
    assert any(build_world(lang.load_file(EXAMPLES / name)).slip_turns for name in names)


@pytest.mark.parametrize(("name", "storm"), _size_params())
def test_smg_size_table(name: str, storm: bool) -> None:
    """docs/export.md's sizes: free cells, blocks, selectors, PRISM states, choices and
    transitions of the one-step export (by `game_counts`, or Storm's build of the file), and
    the paper game's states."""
    import lang

    scenario = lang.load_file(str(EXAMPLES / name))
    row = _size_rows()[name]
    if storm:
        got = storm_smg_counts(export(scenario, "prism-smg", SolveOptions(refinement=Refinement.ONE_STEP)))
        assert (got.blocks, got.selectors, got.states, got.choices, got.transitions) == row[1:6]
        return
    world = build_world(scenario)
    abstract = build_abstract_game(world, cell_tables(world), Refinement.ONE_STEP)
    c = game_counts(world, abstract)
    assert (world.grid.n_free, c.blocks, c.selectors, c.states, c.choices, c.transitions, abstract.counts.states) == row


def test_docs_excerpt_is_exported() -> None:
    """The excerpt of docs/export.md is SC1 10x10's file (up to its "...")."""
    text = export(make(10, 10), "prism-smg", SolveOptions())
    doc = DOCS.read_text()
    excerpt = doc[doc.index("Excerpt (SC1 10x10):"):]
    excerpt = excerpt[excerpt.index("```\n") + 4:]
    excerpt = excerpt[:excerpt.index("```")]
    exported = text.splitlines()
    for line in excerpt.splitlines():
        head = line.split("...")[0]
        assert any(e.startswith(head) for e in exported), line
