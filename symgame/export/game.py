"""The abstract game as a PRISM-games ``smg`` (docs/semantics.md sections 6 and 7).

Paper Definition "Abstract PG" (section 4.2 "Toolchain": one process for R, one for the
movers, a far-away value), encoded literally: the adversary picks a concrete hidden cell
for every far mover, then the action runs on that concrete state, then the outcome is
abstracted again. Variables, besides R's ``x``, ``y``, ``h``:

* ``t`` the turn (0 = R, ``j`` = mover ``j``), ``ph`` the phase of a round (below), ``a``
  R's chosen movement while it is pending (0 fwd, 1 left, 2 right);
* per mover ``j``: ``k{j}`` its status, 0 = visible, 1 = known but invisible (one-step
  refinement: lost from view by R's own move), 2 = far, 3 = far but resolved to a concrete
  cell by the adversary (only inside a round); ``mx{j}``, ``my{j}`` its cell, reset to
  (0, 0) when far so that equal blocks are equal states.

A round (phases ``ph``):

0. a block (Player 1, player ``p1``): at R's turn R picks ``[fwd]``, ``[left]`` or
   ``[right]``; at mover ``j``'s turn the single action ``[move{j}]``; goal and collision
   blocks only have ``[stay]``;
1. resolution (Player 2, ``p2``): ``[pick{j}]`` sets a far mover's cell to any free cell
   that is invisible from R's cell (one command per cell); at R's turn every far mover is
   resolved in order, and only for ``fwd`` (a turn keeps R's cell, so a far mover stays
   far whatever its cell); at mover ``j``'s turn only mover ``j``, if it is far;
2. execution (deterministic or random, ``p2``): ``[exec_r]`` R's movement, ``[exec{j}]``
   mover ``j``'s uniform move from its (now concrete) cell;
3. abstraction (deterministic, ``p2``): ``[norm_r]`` / ``[norm{j}]`` recompute the statuses
   from the new positions (visible iff seen from R's cell; a visible mover that R loses by
   its own move becomes known (one-step) or far) and pass the turn.

The game value for ``<<p1>> Pmax=? [ !"collision" U "goal" ]`` equals the value of
`symgame.explicit.game.build_abstract_game`: phase-0 states are exactly its blocks, the
adversary's picks are exactly the concrete states of a far block, and phases 1-3 only
add states with one choice or with choices of the minimiser that the explicit engine
merges when they have equal outcomes. Labels hold in phase 0 only.
"""

from __future__ import annotations

from symgame.export import ExportError
from symgame.export.expr import conjoin, disjoin
from symgame.export.world import WorldText, header, mover_vars
from symgame.model import Refinement, Scenario
from symgame.world import build_world

PROPERTY = '<<p1>> Pmax=? [ !"collision" U "goal" ]'
"""The game property (PRISM-games rPATL); Player 2 minimises."""

VISIBLE, KNOWN, FAR, RESOLVED = 0, 1, 2, 3


def abstract_game(scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP) -> str:
    """Return the abstract game of ``scenario`` (refinement none or one-step) as a PRISM smg."""
    if refinement not in (Refinement.NONE, Refinement.ONE_STEP):
        raise ExportError(f"prism-smg export supports the refinements none, one-step, not {refinement.value!r}")
    world = build_world(scenario)
    wt = WorldText(world)
    n = wt.n_movers
    grid = world.grid
    one_step = refinement is Refinement.ONE_STEP
    lost = KNOWN if one_step else FAR

    notes = [
        f"The abstract game of docs/semantics.md section 6, refinement {refinement.value}.",
        "Player p1 = R (maximises), player p2 = the adversary resolving hidden movers (minimises).",
        "Phases ph: 0 block (p1 decides), 1 p2 picks concrete cells of far movers,",
        "2 the action runs, 3 statuses are recomputed. Mover status k_j: 0 visible,",
        "1 known but invisible, 2 far, 3 far but resolved by p2 (within a round).",
        f"Check with: {PROPERTY}",
    ]
    lines = ["smg", "", *header(scenario, "prism-smg", notes), ""]
    p1_actions = ["fwd", "left", "right", "stay"] + [f"move{j}" for j in range(1, n + 1)]
    p2_actions = ["exec_r", "norm_r"] + [f"{a}{j}" for j in range(1, n + 1) for a in ("pick", "exec", "norm")]
    lines.append("player p1")
    lines.append("  " + ", ".join(f"[{a}]" for a in p1_actions))
    lines.append("endplayer")
    lines.append("player p2")
    lines.append("  " + ", ".join(f"[{a}]" for a in p2_actions))
    lines.append("endplayer")
    lines.append("")

    for j in range(1, n + 1):
        lines.append(f"formula vis{j} = {wt.vis_expr(j)}; // mover {j}'s cell visible from R's cell")
    lines.append(f"formula at_goal = {wt.goal_expr()};")
    lines.append(f"formula crash = {wt.collision_expr(extra={j: f'k{j}={VISIBLE}' for j in range(1, n + 1)})};"
                 " // a visible mover on R's cell")
    lines.append("formula done = at_goal | crash;")
    fwd_ok = disjoin(*(conjoin(f"h={h}", wt.fwd_expr(h)) for h in range(4)))
    lines.append(f"formula fwd_ok = {fwd_ok};")
    far_any = " | ".join(f"k{j}={FAR}" for j in range(1, n + 1))
    lines.append(f"formula any_far = {far_any};")
    lines.append("")

    # --- control: turn, phase, pending movement ---
    lines += [
        "module control",
        f"  t : [0..{n}] init 0; // whose turn: 0 = R, j = mover j",
        "  ph : [0..3] init 0; // 0 block, 1 resolve, 2 execute, 3 abstract",
        "  a : [0..2] init 0; // R's pending movement: 0 fwd, 1 left, 2 right",
        "  [fwd] ph=0 & t=0 & !done & fwd_ok -> (a'=0) & (ph'=(any_far ? 1 : 2));",
        "  [left] ph=0 & t=0 & !done -> (a'=1) & (ph'=2);",
        "  [right] ph=0 & t=0 & !done -> (a'=2) & (ph'=2);",
        "  [stay] ph=0 & done -> true;",
    ]
    for j in range(1, n + 1):
        lines.append(f"  [move{j}] ph=0 & t={j} & !done -> (ph'=(k{j}={FAR} ? 1 : 2));")
    for j in range(1, n + 1):
        later = " | ".join(f"k{i}={FAR}" for i in range(j + 1, n + 1)) or "false"
        lines.append(f"  [pick{j}] ph=1 -> (ph'=((t=0 & ({later})) ? 1 : 2));")
    lines.append("  [exec_r] ph=2 & t=0 -> (ph'=3);")
    for j in range(1, n + 1):
        lines.append(f"  [exec{j}] ph=2 & t={j} -> (ph'=3);")
    lines.append("  [norm_r] ph=3 & t=0 -> (ph'=0) & (t'=1) & (a'=0);")
    for j in range(1, n + 1):
        lines.append(f"  [norm{j}] ph=3 & t={j} -> (ph'=0) & (t'={(j + 1) % (n + 1)});")
    lines.append("endmodule")
    lines.append("")

    # --- R ---
    lines += ["module robot", *wt.robot_decl()]
    for h in range(4):
        if wt.fwd_expr(h) != "false":
            lines.append(f"  [exec_r] a=0 & h={h} -> {wt.fwd_update(h)};")
    lines.append(f"  [exec_r] a=1 -> {wt.turn_updates()['left']};")
    lines.append(f"  [exec_r] a=2 -> {wt.turn_updates()['right']};")
    lines.append("endmodule")

    # --- movers ---
    s = scenario
    r_cell = s.robot.start
    for j in range(1, n + 1):
        mover = s.movers[j - 1]
        mx, my = mover_vars(j)
        k = f"k{j}"
        start_visible = bool(world.visible[[grid.index(r_cell)], [grid.index(mover.start)]][0])
        init = mover.start if start_visible else (0, 0)
        lines.append("")
        lines.append(f"module mover{j} // {mover.name}")
        lines += wt.mover_decl(j, init)
        lines.append(f"  {k} : [0..3] init {VISIBLE if start_visible else FAR}; "
                     "// 0 visible, 1 known but invisible, 2 far, 3 far resolved by p2")
        earlier = "".join(f" & k{i}!={FAR}" for i in range(1, j))
        turn_pick = f"(t={j} | (t=0 & a=0{earlier}))"
        # keeps [pick{j}] in this module's alphabet even if no cell is ever hidden
        lines.append(f"  [pick{j}] false -> true;")
        for c in range(grid.n_free):  # one adversary choice per cell: the paper's Player-2 states
            seen = wt.seen_expr(c)
            if seen == "true":
                continue  # a camera cell is never hidden
            cx, cy = grid.cell(c)
            hidden = "true" if seen == "false" else f"!({seen})"
            lines.append(f"  [pick{j}] {k}={FAR} & {turn_pick} & {hidden} -> "
                         f"({mx}'={cx}) & ({my}'={cy}) & ({k}'={RESOLVED});")
        for guard, dist in wt.mover_moves(j):
            lines.append(f"  [exec{j}] {guard} -> {dist};")
        # after R's move: seen -> visible; a visible mover lost from view -> known (one-step) or far
        new_k = f"{k}={FAR} ? {FAR} : (vis{j} ? {VISIBLE} : ({k}={VISIBLE} ? {lost} : {FAR}))"
        keep = f"{k}!={FAR} & (vis{j} | {k}={VISIBLE})" if one_step else f"{k}!={FAR} & vis{j}"
        lines.append(f"  [norm_r] true -> ({k}'=({new_k})) & ({mx}'=(({keep}) ? {mx} : 0)) & ({my}'=(({keep}) ? {my} : 0));")
        lines.append(f"  [norm{j}] true -> ({k}'=(vis{j} ? {VISIBLE} : {FAR})) & ({mx}'=(vis{j} ? {mx} : 0)) & ({my}'=(vis{j} ? {my} : 0));")
        lines.append("endmodule")

    lines.append("")
    lines.append('label "goal" = ph=0 & at_goal;')
    lines.append('label "collision" = ph=0 & crash;')
    return "\n".join(lines) + "\n"
