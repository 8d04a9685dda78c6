"""PRISM export of symgame's models, for cross-checking with PRISM(-games) and Storm.

Formats (docs/export.md describes each one and how to check it):

* ``prism-mdp``: the world MDP of docs/semantics.md section 5 (paper Definition "World MDP");
* ``prism-pomdp``: the same with the observation function of section 4 as named
  observables (paper Definition "World POMDP");
* ``prism-dtmc``: the lifted chain of section 8, the world POMDP under a synthesised
  strategy (any engine's `symgame.strategy.Strategy`, given by the caller), R's move
  chosen by a lookup on its observation;
* ``prism-smg``: the abstract game of section 6 (with the one-step refinement of section 7
  when asked), see `symgame.export.game`.

All files are symbolic: one module per agent, guarded commands per movement and per
neighbourhood shape, cell sets as compact formulas; never one command per state. Goal and
collision states are absorbing (a single ``[stay]`` self-loop), as in symgame's own
models, so state and choice counts agree with `symgame.explicit.mdp.build_world_mdp`.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable

import numpy as np

from symgame.export import ExportError
from symgame.export.expr import conjoin, disjoin, lookup_tree, negate, parenthesise
from symgame.export.game import abstract_game
from symgame.export.world import WorldText, header, mover_vars
from symgame.model import Heading, Refinement, Scenario
from symgame.results import SolveOptions
from symgame.strategy import ObservationStrategy, Strategy
from symgame.world import build_world
from symgame.world.graphs import MOVEMENTS

FORMATS: tuple[str, ...] = ("prism-mdp", "prism-pomdp", "prism-dtmc", "prism-smg")
"""The export formats, as named on the command line."""

STRATEGY_REFINEMENTS: tuple[Refinement, ...] = tuple(r for r in Refinement if r.memoryless)
"""Refinements whose strategy is keyed by the observation alone (`symgame.strategy`)."""

PROPERTY = 'Pmax=? [ !"collision" U "goal" ]'
"""The specification of docs/semantics.md section 3 as a PRISM/Storm property (MDP, POMDP)."""


def export(scenario: Scenario, fmt: str, options: SolveOptions, strategy: Strategy | None = None,
           game_value: float | None = None) -> str:
    """Return ``scenario``'s model in PRISM syntax; ``fmt`` is one of `FORMATS`.

    ``options.refinement`` selects the abstraction for ``prism-smg``; ``prism-dtmc`` needs
    the ``strategy`` of a solve of ``scenario`` (refinement none or one-step) and notes its
    ``game_value``. The other formats ignore ``options``. No engine runs here.
    """
    if fmt == "prism-mdp":
        return world_mdp(scenario)  # fully observable: the view plays no part
    if fmt == "prism-pomdp":
        return world_mdp(scenario, pomdp=True)
    if fmt == "prism-dtmc":
        check_refinement(options.refinement if strategy is None else strategy.refinement, fmt)
        if strategy is None:
            raise ExportError("prism-dtmc exports the lifted chain of a strategy: solve the scenario first and "
                              "pass its strategy")
        return lifted_dtmc(scenario, strategy, game_value=game_value)
    if fmt == "prism-smg":
        check_refinement(options.refinement, fmt)
        return abstract_game(scenario, options.refinement)
    raise ExportError(f"unknown export format {fmt!r}; allowed: {', '.join(FORMATS)}")


def check_refinement(refinement: Refinement, fmt: str) -> None:
    """Raise `ExportError` unless ``refinement`` can be exported as ``fmt``."""
    if refinement not in STRATEGY_REFINEMENTS:
        raise ExportError(
            f"{fmt} export supports the refinements "
            f"{', '.join(r.value for r in STRATEGY_REFINEMENTS)}, not {refinement.value!r}"
        )


# --- the world MDP and POMDP -------------------------------------------------------------


def _turn_module(n: int, labels: tuple[str, ...] = MOVEMENTS) -> list[str]:
    """Return the module holding the turn ``t`` that every move synchronises with."""
    lines = ["module turn", f"  t : [0..{n}] init 0; // whose turn: 0 = R, j = mover j"]
    for m in labels:
        lines.append(f"  [{m}] t=0 & !done -> (t'={1 % (n + 1)});")
    for j in range(1, n + 1):
        lines.append(f"  [move{j}] t={j} & !done -> (t'={(j + 1) % (n + 1)});")
    lines.append("  // goal and collision states are absorbing: a single self-loop")
    lines.append("  [stay] done -> true;")
    lines.append("endmodule")
    return lines


def _robot_module(wt: WorldText, guards: dict[str, str] | None = None) -> list[str]:
    """Return R's module: a forward step per heading and the two turns, or the four compass moves.

    ``guards`` adds a condition per movement (the lifted chain's strategy lookup). With slip
    (docs/semantics.md section 10.2) a move keeps R in place with the exact probability ``q``.
    """
    guards = guards or {}
    lines = ["module robot", *wt.robot_decl()]
    if wt.world.is_graph:  # docs/semantics.md section 10.4: one command per labelled edge
        for d, label in enumerate(wt.action_labels()):
            for a, b in wt.graph_steps(d):
                g = conjoin(guards.get(label, "true"), f"x={a}")
                lines.append(f"  [{label}] {g} -> {wt.slipped(f'(x{chr(39)}={b})')}; // {wt.scenario.graph.names[a]} -> "
                             f"{wt.scenario.graph.names[b]}")
        lines.append("endmodule")
        return lines
    if wt.compass:
        for d, label in enumerate(wt.action_labels()):
            ok = wt.fwd_expr(d)
            if ok == "false":
                continue
            g = conjoin(guards.get(label, "true"), ok)
            if wt.has_heading:  # with a field of view R then looks the way it moved (section 10.3)
                look = f"(h'={d})"
                lines.append(f"  [{label}] {g} -> {wt.slipped(wt.fwd_update(d) + '&' + look, look)};")
            else:
                lines.append(f"  [{label}] {g} -> {wt.slipped(wt.fwd_update(d))};")
        lines.append("endmodule")
        return lines
    for h in range(4):
        ok = wt.fwd_expr(h)
        if ok == "false":
            continue  # no free cell has a free neighbour this way
        g = conjoin(guards.get("fwd", "true"), f"h={h}", ok)
        lines.append(f"  [fwd] {g} -> {wt.slipped(wt.fwd_update(h))}; // {Heading(h).name}")
    for m, upd in wt.turn_updates().items():
        lines.append(f"  [{m}] {guards.get(m, 'true')} -> {upd};")
    lines.append("endmodule")
    return lines


def _mover_module(wt: WorldText, j: int) -> list[str]:
    """Return mover ``j``'s module: one command per neighbourhood shape of its cell."""
    name = wt.scenario.movers[j - 1].name
    how = "to each free 4-neighbour with equal probability" if wt.world.move_table(j - 1).uniform is not None else "its movement model (exact rationals)"
    lines = [f"module mover{j} // {name}: {how}",
             *wt.mover_decl(j)]
    for guard, dist in wt.mover_moves(j):
        lines.append(f"  [move{j}] {guard} -> {dist};")
    lines.append("endmodule")
    return lines


def _common_formulas(wt: WorldText) -> list[str]:
    """Return the goal, collision and absorption formulas."""
    return [
        f"formula at_goal = {wt.goal_expr()}; // R's cell is a goal cell",
        f"formula crash = {wt.collision_expr()}; // R shares its cell with a mover",
        "formula done = at_goal | crash; // absorbing",
    ]


def _modules(wt: WorldText, n: int, robot_guards: dict[str, str] | None = None) -> list[str]:
    """Return the turn, robot and mover modules and the labels, shared by the MDP/POMDP and DTMC files."""
    lines = _turn_module(n, wt.action_labels()) + [""] + _robot_module(wt, robot_guards)
    for j in range(1, n + 1):
        lines += [""] + _mover_module(wt, j)
    return lines + [""] + _labels()


def _labels() -> list[str]:
    """Return the labels of the specification."""
    return ['label "goal" = at_goal;', 'label "collision" = crash;']


def world_mdp(scenario: Scenario, *, pomdp: bool = False) -> str:
    """Return the world MDP (or, with ``pomdp``, the world POMDP) as a PRISM model."""
    wt = WorldText(build_world(scenario))
    n = wt.n_movers
    kind = "pomdp" if pomdp else "mdp"
    notes = [
        "The world " + ("POMDP" if pomdp else "MDP") + " of docs/semantics.md section 5: R moves (fwd, left, right), then",
        "each mover in turn moves to a uniformly chosen free 4-neighbour. Goal and collision",
        "states are absorbing.",
        f"Check with: {PROPERTY}",
    ]
    if pomdp:
        notes += [
            "Observation: R's cell and heading, the turn, and per mover j the number",
            f"mx_j + {scenario.width}*my_j of its cell when visible from R's "
            + ("cell" if scenario.fov == 360 else f"position (field of view {scenario.fov} degrees)") + ", else -1 (far).",
        ]
    lines = [kind, "", *header(scenario, f"prism-{kind}", notes), ""]
    if pomdp:
        lines.append(f"observables {', '.join(wt.robot_vars)}, t endobservables")
        for j in range(1, n + 1):
            where = "cell" if scenario.fov == 360 else "position"
            lines.append(f"formula vis{j} = {wt.vis_expr(j)}; // mover {j} visible from R's {where}")
        for j in range(1, n + 1):
            mx, my = mover_vars(j)
            lines.append(f'observable "seen{j}" = vis{j} ? {mx}+{scenario.width}*{my} : -1;')
        lines.append("")
    lines += _common_formulas(wt)
    lines.append("")
    lines += _modules(wt, n)
    return "\n".join(lines) + "\n"


# --- the lifted chain ----------------------------------------------------------------------


def _values_expr(wt: WorldText, j: int, rcell: int, values: Iterable) -> str:
    """Return "mover ``j``'s observation is one of ``values``" for R at view row ``rcell``.

    A value is ``"far"`` (the mover's cell is not visible from ``rcell``) or a cell visible
    from ``rcell``. Visibility is written for this R cell alone (`WorldText.local_vis`), so
    the expression stays small and needs no global lookup.
    """
    values = set(values)
    far = "far" in values
    cells = [v for v in values if v != "far"]
    mx, my = mover_vars(j)
    vis = wt.local_vis(rcell, j)
    if not cells:
        return negate(vis)
    mask = np.zeros_like(wt.free)
    for cx, cy in cells:
        mask[cy, cx] = True
    exact = wt.near_cells(rcell, mask, wt.free, mx, my)  # exact on every free cell
    # exact on the visible cells only: hidden cells may be covered, the visibility test decides
    loose = wt.near_cells(rcell, mask, wt.visible_mask(rcell), mx, my)
    if far:
        return disjoin(negate(vis), min(loose, exact, key=len))
    return min(exact, conjoin(vis, loose), key=len)


def _obs_set_expr(wt: WorldText, rcell: int, obs: set[tuple], j: int = 1) -> str:
    """Return "the movers' observations (from mover ``j`` on) are a tuple in ``obs``"."""
    if not obs:
        return "false"
    by_value: dict = defaultdict(set)
    for o in obs:
        by_value[o[0]].add(o[1:])
    if all(rest == {()} for rest in by_value.values()):
        return _values_expr(wt, j, rcell, by_value)
    # movers after j: group the values of mover j by the set of continuations they allow
    by_rest: dict[frozenset, list] = defaultdict(list)
    for v, rest in by_value.items():
        by_rest[frozenset(rest)].append(v)
    terms = [conjoin(_values_expr(wt, j, rcell, vs), _obs_set_expr(wt, rcell, set(rest), j + 1))
             for rest, vs in by_rest.items()]
    return disjoin(*terms)


def strategy_lookup(wt: WorldText, strategy: ObservationStrategy) -> str:
    """Return the integer expression ``act`` (0 fwd, 1 left, 2 right) of the strategy.

    A lookup on R's position (`lookup_tree` over ``x``, ``y``, ``h``); per position the most
    frequent movement is the default and the other movements list their observations.
    Positions and observations the table does not contain are don't-care: they are
    unreachable under the strategy (the table covers every block of the game at R's turn).
    """
    MOVEMENTS = wt.world.robot.actions  # noqa: N806 (the world's action names, in its order)
    per_position: dict[tuple[int, ...], dict[tuple, str]] = defaultdict(dict)
    for ((x, y, hname), movers), act in strategy.table.items():
        if act not in MOVEMENTS:
            raise ExportError(f"strategy movement {act!r} is not one of {', '.join(MOVEMENTS)}")
        if len(movers) != wt.n_movers:
            raise ExportError(f"strategy observation {movers!r} has {len(movers)} movers, "
                              f"the scenario has {wt.n_movers}")
        key = (x, y, int(Heading[hname])) if wt.has_heading else (x, y)
        per_position[key][tuple(movers)] = act
    if not per_position:
        return str(MOVEMENTS.index("left") if "left" in MOVEMENTS else 0)
    grid = wt.world.grid
    leaves: dict[tuple[int, ...], str] = {}
    for key, table in per_position.items():  # output formatting: one leaf per position
        robot = wt.world.robot
        position = robot.position_of(grid.index(key[:2]), key[2] if len(key) > 2 else 0)
        rcell = int(wt.world.view_of[position])  # R's view row (docs/semantics.md 10.3)
        counts = Counter(table.values())
        default = max(MOVEMENTS, key=lambda m: (counts.get(m, 0), -MOVEMENTS.index(m)))
        leaf = str(MOVEMENTS.index(default))
        for m in reversed(MOVEMENTS):
            mine = {o for o, a in table.items() if a == m}
            if m != default and mine:
                leaf = f"({parenthesise(_obs_set_expr(wt, rcell, mine))} ? {MOVEMENTS.index(m)} : {leaf})"
        leaves[key] = leaf
    return lookup_tree(leaves, wt.robot_vars)


def lifted_dtmc(scenario: Scenario, strategy: ObservationStrategy | Strategy, *,
                game_value: float | None = None) -> str:
    """Return the world POMDP under ``strategy`` (a lookup on R's observation) as a PRISM dtmc.

    ``strategy`` is a table or any engine's `Strategy` (whose `observation_table` is used).
    """
    if not isinstance(strategy, ObservationStrategy):
        strategy = strategy.observation_table(scenario.name)
    wt = WorldText(build_world(scenario))
    n = wt.n_movers
    notes = [
        "The lifted chain of docs/semantics.md section 8: the world POMDP under the strategy",
        f"synthesised on the abstract game (refinement {strategy.refinement}). At R's turn",
        "the strategy is a function of R's observation (its cell and heading, and per mover",
        "the mover's cell when visible, else far): the lookup formula act.",
        'Check with: P=? [ !"collision" U "goal" ]',
    ]
    if game_value is not None:
        notes.append(f"Game value (guaranteed lower bound of this strategy): {game_value:.10f}")
    lines = ["dtmc", "", *header(scenario, "prism-dtmc", notes), ""]
    names = ", ".join(f"{i} {a}" for i, a in enumerate(wt.world.robot.actions))
    lines.append(f"formula act = {strategy_lookup(wt, strategy)}; // R's movement: {names}")
    lines += _common_formulas(wt)
    lines.append("")
    lines += _modules(wt, n, {m: f"act={i}" for i, m in enumerate(wt.action_labels())})
    return "\n".join(lines) + "\n"
