"""Hypothesis strategies for random scenarios: the one module every property test draws its worlds from.

* `grids`: a grid with obstacles, R's start and a goal reachable from it;
* `worlds`: a solvable scenario on such a grid (movers, view range, cameras, regions), the
  random worlds of the engine, refinement, export and Storm tests; its keyword options
  give each test family about the worlds it drew before (see `worlds`);
* `worlds_with_regions`: `worlds` with a random partition into regions (refinement tests);
* `visibility_scenarios`: grids up to 8 x 8 with any obstacles, for the visibility relation
  (no reachability needed);
* `graph_worlds`: a solvable general world graph (docs/semantics.md section 10.4);
* `valid_scenarios`: every field of a checked `Scenario` (names, regions, refinement,
  specification, constants), for the language's round trip.

Reachability is a plain breadth-first search here, independent of the checker's.
Strategies over text and bytes (tests/test_fuzz.py) and over PRISM cell masks
(tests/test_export_prism.py) are not scenarios and stay with their tests.
"""

from __future__ import annotations

from collections import deque
from fractions import Fraction
from typing import Literal, NamedTuple

from hypothesis import strategies as st

from symgame.model import (
    FIELDS_OF_VIEW,
    Cell,
    Comparison,
    Heading,
    Movement,
    Mover,
    MoverRule,
    Refinement,
    Region,
    Robot,
    Scenario,
    Specification,
    ViewShape,
    WorldGraph,
)

GRID_MOVEMENTS = [Movement.HEADING, Movement.COMPASS]
"""How R may move on a grid (docs/semantics.md 10.2); `Movement.GRAPH` belongs to graph worlds."""

Ends = Literal["corner", "random"]
"""Where R starts and its goal lies: ``corner`` (0, 0) and the lower right, or ``random`` cells."""


class Grid(NamedTuple):
    """A drawn grid: its size, obstacles and free cells, R's start and a goal reachable from it."""

    width: int
    height: int
    obstacles: frozenset[Cell]
    free: list[Cell]
    start: Cell
    goal: Cell


def reachable(start: Cell, free: set[Cell] | list[Cell]) -> set[Cell]:
    """Return the cells of ``free`` 4-connected to ``start`` (breadth-first search)."""
    free = set(free)
    seen, todo = {start}, deque([start])
    while todo:
        x, y = todo.popleft()
        for nxt in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if nxt in free and nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


@st.composite
def grids(draw: st.DrawFn, max_side: int = 5, ends: Ends = "corner") -> Grid:
    """Draw a ``w`` x ``h`` grid (2 <= w, h <= ``max_side``) whose goal is reachable from the start.

    ``corner``: start (0, 0), goal in the lower right, about a quarter of the other cells
    obstacles. ``random``: start and goal two distinct random cells, up to a third of the
    cells obstacles. If the obstacles cut the goal off, the grid is left empty (no
    ``assume``: every draw gives a world).
    """
    w, h = draw(st.integers(2, max_side)), draw(st.integers(2, max_side))
    cells = [(x, y) for y in range(h) for x in range(w)]
    if ends == "corner":
        start, goal = (0, 0), (w - 1, h - 1)
        obstacles = frozenset(c for c in cells if c not in (start, goal) and draw(st.booleans()) and draw(st.booleans()))
    else:
        start, goal = draw(st.lists(st.sampled_from(cells), min_size=2, max_size=2, unique=True))
        obstacles = frozenset(draw(st.sets(st.sampled_from(cells), max_size=len(cells) // 3)) - {start, goal})
    free = [c for c in cells if c not in obstacles]
    if goal not in reachable(start, free):
        obstacles, free = frozenset(), cells
    return Grid(w, h, obstacles, free, start, goal)


@st.composite
def worlds(draw: st.DrawFn, max_side: int = 5, ends: Ends = "corner", movers: int = 2,
           several_movers_up_to: int = 12, views: tuple[int, int] = (1, 3), cameras: int = 2,
           regions: int = 0, mover_on_start: bool = False, mover_models: bool = False,
           robot_moves: bool = False, sensors: bool = False) -> Scenario:
    """Draw a solvable scenario: a `grids` grid, up to ``movers`` movers, a view range, cameras, regions.

    More than one mover only on grids of at most ``several_movers_up_to`` free cells (the
    models grow with the power of the free cells). The view range lies in ``views``; up to
    ``cameras`` cameras; with ``regions`` > 0 the free cells are split at random into up to
    that many regions (a cell may belong to none). A mover starts on a free cell other than
    R's start unless ``mover_on_start``. The test families use: engines and bounds the
    defaults; symbolic construction ``ends="random", several_movers_up_to=16,
    mover_on_start=True``; the PRISM export and Storm ``ends="random", movers=1``;
    refinements `worlds_with_regions`.

    The options of issue 14 (docs/semantics.md section 10) draw its parameters together:
    ``mover_models`` a movement model per mover (`_mover_model`: stay, chase/avoid/toward),
    ``robot_moves`` R's movement (heading or compass, the latter when R's start has a free
    neighbour) and a slip from a few exact fractions, ``sensors`` a view shape and a field
    of view. Every combination is drawn, a compass robot with a field of view and slip
    included.
    """
    g = draw(grids(max_side, ends))
    n_movers = draw(st.integers(1, movers)) if len(g.free) <= several_movers_up_to else 1
    starts = g.free if mover_on_start else [c for c in g.free if c != g.start]
    if mover_models:
        mover_list = tuple(_mover_model(draw, f"M{i}", draw(st.sampled_from(starts)), g.free) for i in range(n_movers))
    else:
        mover_list = tuple(Mover(f"M{i}", draw(st.sampled_from(starts))) for i in range(n_movers))
    shape = draw(st.sampled_from(ViewShape)) if sensors else ViewShape.SQUARE
    fov = draw(st.sampled_from(FIELDS_OF_VIEW)) if sensors else 360
    movement, slip = Movement.HEADING, Fraction(0)
    if robot_moves:
        sx, sy = g.start
        open_start = any(n in g.free for n in ((sx + 1, sy), (sx - 1, sy), (sx, sy + 1), (sx, sy - 1)))
        movement = draw(st.sampled_from(GRID_MOVEMENTS if open_start else [Movement.HEADING]))
        # every movement with every field of view: a compass robot below 360 degrees turns
        # when it slips (docs/semantics.md section 10.2)
        slip = draw(st.sampled_from([Fraction(0), Fraction(1, 4), Fraction(1, 3), Fraction(9, 10)]))
    region_list: tuple[Region, ...] = ()
    if regions:
        # label -1 leaves a cell outside every region ("rest")
        labels = [draw(st.integers(-1, regions - 1)) for _ in g.free]
        region_list = tuple(Region(f"r{k}", frozenset(c for c, lab in zip(g.free, labels) if lab == k))
                            for k in range(regions) if k in labels)
    return Scenario(width=g.width, height=g.height, obstacles=g.obstacles,
                    robot=Robot(g.start, draw(st.sampled_from(list(Heading))), frozenset({g.goal}),
                                movement=movement, slip=slip),
                    movers=mover_list, view_range=draw(st.integers(*views)), view_shape=shape, fov=fov,
                    cameras=frozenset(draw(st.sets(st.sampled_from(g.free), max_size=cameras))),
                    regions=region_list)


def worlds_with_regions() -> st.SearchStrategy[Scenario]:
    """Draw a `worlds` scenario with up to 4 random regions, view 0-2, one camera (refinement tests)."""
    return worlds(several_movers_up_to=9, views=(0, 2), cameras=1, regions=4)


@st.composite
def visibility_scenarios(draw: st.DrawFn) -> Scenario:
    """Draw a grid up to 8 x 8 with any obstacles (but (0, 0) free), up to 3 cameras, view 0-4.

    R sits on the first free cell and the mover and goal on the last; the goal need not be
    reachable (only the visibility relation is tested on these).
    """
    w, h = draw(st.integers(1, 8)), draw(st.integers(1, 8))
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = set(draw(st.lists(st.sampled_from(cells), max_size=len(cells))))
    obstacles.discard((0, 0))  # keep one free cell
    free = [c for c in cells if c not in obstacles]
    cameras = frozenset(draw(st.lists(st.sampled_from(free), max_size=3)))
    return Scenario(width=w, height=h, obstacles=frozenset(obstacles),
                    robot=Robot(start=free[0], heading=Heading.E, goals=frozenset({free[-1]})),
                    movers=(Mover("vc", free[-1]),), view_range=draw(st.integers(0, 4)), cameras=cameras)


def _names() -> st.SearchStrategy[str]:
    from lang.parse import keywords

    return st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,5}", fullmatch=True).filter(lambda name: name not in keywords())


def _mover_model(draw: st.DrawFn, name: str, start: Cell, free: list[Cell]) -> Mover:
    """Draw a mover with a movement model (docs/semantics.md section 10.1): stay and rule weights sum to <= 1."""
    stay = draw(st.one_of(st.just(Fraction(0)), st.fractions(0, 1, max_denominator=20)))
    rule = draw(st.one_of(st.none(), st.sampled_from(MoverRule)))
    if rule is None:
        return Mover(name, start, stay)
    weight = draw(st.fractions(0, 1 - stay, max_denominator=20))
    target = draw(st.sampled_from(free)) if rule is MoverRule.TOWARD else None
    return Mover(name, start, stay, rule, weight, target)


@st.composite
def valid_scenarios(draw: st.DrawFn) -> Scenario:
    """Draw a valid Scenario: one that satisfies every invariant the checker establishes.

    Grids up to 6 x 6 with random obstacles, a robot with goals it can reach, one or two
    movers, cameras, disjoint regions, a refinement (and cap), a specification, constants
    and a name.
    """
    names_of = _names()
    width = draw(st.integers(1, 6))
    height = draw(st.integers(2 if width == 1 else 1, 6))
    cells = [(x, y) for y in range(height) for x in range(width)]
    obstacles = draw(st.sets(st.sampled_from(cells), max_size=len(cells) - 2))
    free = [c for c in cells if c not in obstacles]
    start = draw(st.sampled_from(free))
    goals = draw(st.frozensets(st.sampled_from(sorted(reachable(start, free))), min_size=1))
    others = [c for c in free if c != start]
    robot_name = draw(st.one_of(st.just("R"), names_of))
    names = draw(st.lists(names_of.filter(lambda n: n != robot_name), min_size=8, max_size=8, unique=True))
    mover_names, region_names, const_names = names[:2], names[2:5], names[5:]
    movers = tuple(_mover_model(draw, name, draw(st.sampled_from(others)), free)
                   for name in mover_names[: draw(st.integers(1, 2))])
    cameras = draw(st.frozensets(st.sampled_from(free)))
    refinement = draw(st.one_of(st.none(), st.sampled_from(Refinement)))
    # a compass robot needs a free neighbour at its start (docs/semantics.md section 10.2)
    sx, sy = start
    open_start = any((x, y) in free for x, y in ((sx + 1, sy), (sx - 1, sy), (sx, sy + 1), (sx, sy - 1)))
    movement = draw(st.sampled_from(GRID_MOVEMENTS if open_start else [Movement.HEADING]))
    slip = draw(st.one_of(st.just(Fraction(0)), st.fractions(0, 1, max_denominator=1000).filter(lambda q: q < 1)))
    # a compass robot with a field of view looks along its last move (section 10.3)
    fov = draw(st.sampled_from(FIELDS_OF_VIEW))
    # Regions: label every free cell with a region index, or -1 for no region (which
    # `refine regions` forbids: there the regions must cover the free cells).
    low = 0 if refinement is Refinement.REGIONS else -1
    labels = draw(st.lists(st.integers(low, 2), min_size=len(free), max_size=len(free)))
    regions = tuple(Region(region_names[k], frozenset(c for c, lab in zip(free, labels) if lab == k))
                    for k in range(3) if k in labels)
    cap = draw(st.one_of(st.none(), st.integers(1, 50))) if refinement is Refinement.MULTI_STEP else None
    comparison = draw(st.sampled_from(Comparison))
    threshold = None if comparison is Comparison.QUERY else draw(st.floats(0.0, 1.0))
    constants = tuple((name, draw(st.integers(-10**12, 10**12))) for name in const_names[: draw(st.integers(0, 3))])
    name = draw(st.one_of(st.none(), st.text(st.characters(exclude_characters="\n\r", exclude_categories=("Cs",)),
                                              max_size=12)))
    return Scenario(width=width, height=height, obstacles=frozenset(obstacles),
                    robot=Robot(start, draw(st.sampled_from(Heading)), goals, robot_name, movement, slip),
                    movers=movers, view_range=draw(st.integers(0, 10)),
                    view_shape=draw(st.sampled_from(ViewShape)), fov=fov,
                    cameras=cameras, regions=regions, refinement=refinement,
                    history_cap=cap, spec=Specification(comparison, threshold), name=name, constants=constants)


@st.composite
def graph_worlds(draw: st.DrawFn, max_nodes: int = 6, movers: int = 2, regions: int = 0) -> Scenario:
    """Draw a solvable graph-world scenario (docs/semantics.md section 10.4).

    2 .. ``max_nodes`` nodes at small integer coordinates, random mover edges, 1 .. 3 labels
    with random R edges between distinct nodes (every node gets at least one outgoing edge, so
    R always has an action), start node 0 and a goal reachable from it, up to ``movers``
    movers with drawn movement models (one on graphs of more than 5 nodes), explicit
    visibility or a range and shape on the coordinates, up to two cameras, optional regions.
    """
    n = draw(st.integers(2, max_nodes))
    coords = tuple((draw(st.integers(0, 4)), draw(st.integers(0, 4))) for _ in range(n))
    links = tuple((i, j) for i in range(n) for j in range(i + 1, n) if draw(st.integers(0, 2)) == 0)
    labels = ("a", "b", "c")[:draw(st.integers(1, 3))]
    steps: dict[tuple[int, int], int] = {}
    for i in range(n):
        for k in range(len(labels)):
            dst = draw(st.one_of(st.none(), st.integers(0, n - 2)))
            if dst is not None:
                steps[(i, k)] = dst + (dst >= i)  # any other node
        if not any((i, k) in steps for k in range(len(labels))):
            steps[(i, 0)] = (i + 1) % n
    succ: dict[int, set[int]] = {}
    for (i, _), j in steps.items():
        succ.setdefault(i, set()).add(j)
    seen, todo = {0}, [0]
    while todo:
        for j in succ.get(todo.pop(), ()):
            if j not in seen:
                seen.add(j)
                todo.append(j)
    if seen == {0}:
        steps[(0, 0)] = 1
        seen = {0, 1}
        todo = [1]
        while todo:
            for j in succ.get(todo.pop(), ()):
                if j not in seen:
                    seen.add(j)
                    todo.append(j)
    goal = draw(st.sampled_from(sorted(seen - {0})))
    used = sorted({k for _, k in steps})  # a label is declared by its edges: keep the used ones, in order
    labels = tuple(labels[k] for k in used)
    steps = {(i, used.index(k)): j for (i, k), j in steps.items()}
    explicit = draw(st.booleans())
    sees = tuple(frozenset(draw(st.sets(st.integers(0, n - 1)))) | {i} for i in range(n)) if explicit else None
    graph = WorldGraph(tuple(f"n{i}" for i in range(n)), coords, links, labels,
                       tuple((i, k, j) for (i, k), j in sorted(steps.items())), sees)
    cells = [(i, 0) for i in range(n)]
    n_movers = draw(st.integers(1, movers)) if n <= 5 else 1
    mover_list = tuple(_mover_model(draw, f"M{m}", draw(st.sampled_from(cells[1:])), cells) for m in range(n_movers))
    region_list: tuple[Region, ...] = ()
    if regions:
        labs = [draw(st.integers(-1, regions - 1)) for _ in cells]
        region_list = tuple(Region(f"r{k}", frozenset(c for c, lab in zip(cells, labs) if lab == k))
                            for k in range(regions) if k in labs)
    return Scenario(width=n, height=1, obstacles=frozenset(),
                    robot=Robot((0, 0), Heading.E, frozenset({(goal, 0)}), movement=Movement.GRAPH,
                                slip=draw(st.sampled_from([Fraction(0), Fraction(1, 4)]))),
                    movers=mover_list, view_range=3 if explicit else draw(st.integers(0, 3)),
                    view_shape=ViewShape.SQUARE if explicit else draw(st.sampled_from(list(ViewShape))),
                    cameras=frozenset(draw(st.sets(st.sampled_from(cells), max_size=2))), regions=region_list,
                    graph=graph)
