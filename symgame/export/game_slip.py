"""The PRISM-games smg of a compass robot whose slip turns it (docs/semantics.md sections 6,
10.2 and 10.3).

A compass robot with a field of view below 360 degrees takes the chosen direction as its
heading in both outcomes of a move, so a slip changes what it sees like a turn. In the
abstract game Player 2 picks the concrete state of the block first (a cell per far mover),
and the action's distribution, slip included, applies to that state: one choice of the
adversary decides what *both* outcomes reveal. `symgame.export.game_steps` draws the slip
in R's module before the adversary's ``[reveal]``, which is right only when a slip keeps
every status; this module writes the order of the game instead:

* PRISM draws the outcomes of synchronised modules independently, so every variable that
  depends on the outcome lives in one module, ``world``: R's ``x``, ``y``, ``h``, the turn
  ``t``, the pending action ``pa`` and every mover's ``k{j}``, ``mx{j}``, ``my{j}``. Its
  commands give both outcomes with their exact probabilities ``1 - q`` and ``q``.
* Where a far mover has one outcome only (``!sel_L``: every hidden cell stays hidden in
  both outcomes, ``quiet_L``, or one hidden cell is left and the move or the slip shows it),
  ``[L]`` does everything in one command, as the stored game's single branch.
* Elsewhere ``[L]`` reaches the selector (``pa`` = ``L``'s index + 1, ``dr`` = 0), where one
  small module ``choose{j}`` per mover offers mover ``j``'s outcomes as ``[reveal]``
  commands (PRISM composes them into one choice per combination, the stored game's
  branches): a cell ``c`` that the move or the slip makes visible (``new_L_X_Y`` /
  ``snew_L_X_Y``), recorded in ``ox{j}``, ``oy{j}`` with ``cs{j}`` / ``cf{j}`` = "seen after
  the move" / "seen after the slip", or "hidden after both" (``both_L``), recorded as
  nothing. The state reached (``dr`` = 1) has one command, ``[draw]``: ``world`` applies
  the distribution to the recorded choice and the choosers forget it.

So the PRISM model is the game symgame solves with one more state per branch of a
selector (the recorded choice): one more state, choice and transition per such branch
(`symgame.export.game.predicted_counts`), and the same value. Only the refinements none and
one-step are encoded (their far movers carry no history).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from symgame.export.expr import disjoin, parenthesise
from symgame.export.game_steps import StepGameText, StepTables
from symgame.export.reveal import StepReveals, sparse_keys
from symgame.export.world import header, mover_vars
from symgame.model import Refinement, Scenario
from symgame.world import World
from symgame.world.history import FAR, KNOWN, VISIBLE


class _Outcomes(StepReveals):
    """A far mover's outcomes at R's action: the cells that the move *or* the slip makes
    visible, and "hidden after both" (`StepReveals` over the union of the two reveals)."""

    def __init__(self, tables: StepTables, newly: list[np.ndarray]) -> None:
        self.F, self.n_rows = tables.F, tables.n_rows
        self.enabled, self.n_hidden, self.visible_keys = tables.enabled, tables.n_hidden, tables.visible_keys
        self.newly = newly


class SlipTables(StepTables):
    """`StepTables` plus what the slip outcome of each action reveals (docs/semantics.md 10.2)."""

    def slip_after(self, m: int) -> np.ndarray:
        """Return per position the view row after action ``m`` slips (-1 where it is disabled)."""
        fail = self.world.robot.fail[:, m]
        return np.where(fail >= 0, self.world.view_of[np.maximum(fail, 0)], -1)

    @cached_property
    def slip_newly(self) -> list[np.ndarray]:
        """Return per action the sorted keys ``p * F + c``: ``c`` hidden from ``p`` and visible
        after the action slips (R on its cell, facing the chosen direction)."""
        F, out = self.F, []
        for m in range(self.n_actions):
            p = np.flatnonzero(self.ok[:, m])
            step = sp.csr_array((np.ones(p.size), (p, self.slip_after(m)[p])), shape=(self.n_positions, self.world.n_views))
            keys = sparse_keys(step @ self.world.visible, F)
            out.append(keys[~self.is_visible(self.world.view_of[keys // F], keys % F)])
        return out

    @cached_property
    def either(self) -> _Outcomes:
        """Return the outcomes of a far mover: the union of both outcomes' reveals."""
        return _Outcomes(self, [np.union1d(a, b) for a, b in zip(self.newly, self.slip_newly)])


class SlipGameText(StepGameText):
    """The formulas and commands of the smg of a compass robot whose slip turns it."""

    def __init__(self, world: World, one_step: bool) -> None:
        super().__init__(world, one_step)
        self.tables = SlipTables(world)

    def slip_vis(self, m: int, j: int) -> str:
        """Return "mover ``j``'s cell is visible after R's action ``m`` slips" (a lookup on R's pose)."""
        return self._vis_after(self.tables.slip_after(m), j)

    def slip_cells(self, m: int) -> dict[int, str]:
        """Return the formula name ``snew_L_X_Y`` per cell that action ``m``'s slip makes visible somewhere."""
        label = self.labels[m]
        return self._cell_formulas(m, self.tables.slip_newly[m], f"snew_{label}", f"R's {label}, slipping, makes")

    def outcome(self, j: int, ahead: str, seen: str, cx: str, cy: str) -> str:
        """Return mover ``j``'s update in one outcome of R's action.

        A visible mover stays visible where ``ahead`` holds, else it is lost (known at its
        cell with one-step, else far); a far mover appears on ``(cx, cy)`` where ``seen``
        holds, else stays far (``seen`` = ``"false"``: it stays far).
        """
        k, (mx, my) = f"k{j}", mover_vars(j)
        lost = KNOWN if self.one_step else FAR

        def pick(cond: str, yes: str, no: str) -> str:
            return yes if yes == no else f"({cond}?{yes}:{no})"

        if seen == "false":
            far_k, far_x, far_y = k, mx, my  # a far mover's cell is (0, 0): kept
        else:
            far_k, far_x, far_y = f"({seen}?{VISIBLE}:{FAR})", pick(seen, cx, "0"), pick(seen, cy, "0")
        vis_x = mx if self.one_step else pick(ahead, mx, "0")
        vis_y = my if self.one_step else pick(ahead, my, "0")
        parts = [f"({k}'=({k}={VISIBLE}?({ahead}?{VISIBLE}:{lost}):{far_k}))"]
        for var, vis, far in ((mx, vis_x, far_x), (my, vis_y, far_y)):
            value = pick(f"{k}={VISIBLE}", vis, far)
            if value != var:
                parts.append(f"({var}'={value})")
        return "&".join(parts)

    def draw(self, m: int, update: str, done: str, seen: list[tuple[str, str, str, str]]) -> str:
        """Return R's action ``m``'s distribution: ``1 - q`` the move ``update``, ``q`` the slip.

        ``done`` is appended to both outcomes; ``seen[j - 1]`` = (seen after the move, seen
        after the slip, column, row) of far mover ``j``'s cell, as for `outcome`.
        """
        q = self.world.robot.slip_exact
        L = self.labels[m]
        moved = [update, *(self.outcome(j, f"ahead_{L}{j}", s, x, y) for j, (s, _, x, y) in enumerate(seen, 1))]
        slipped = [f"(h'={m})", *(self.outcome(j, f"sahead_{L}{j}", f, x, y) for j, (_, f, x, y) in enumerate(seen, 1))]
        return f"{1 - q}:{'&'.join(moved)}{done} + {q}:{'&'.join(slipped)}{done}"


def slip_game(scenario: Scenario, world: World, refinement: Refinement, property_text: str) -> str:
    """Return the abstract game (refinement none or one-step) of a compass robot whose slip turns it."""
    g = SlipGameText(world, refinement is Refinement.ONE_STEP)
    wt, t = g.wt, g.tables
    n = wt.n_movers
    movers = range(1, n + 1)
    labels = g.labels
    acts = [m for m in range(t.n_actions) if g.steps(m)]
    q = world.robot.slip_exact
    either = t.either

    notes = [
        f"The abstract game of docs/semantics.md section 6, refinement {refinement.value}, of a compass",
        f"robot with a field of view that slips (probability {q}) and then faces the chosen direction",
        "too (section 10, robot slip): the adversary picks the far movers' cells before the outcome is drawn,",
        "and that one choice decides what both outcomes reveal. Player p1 = R (maximises), player p2",
        "= the adversary (minimises), who also owns the movers' turns. Mover status k_j: 0 visible,",
        "1 known but invisible, 2 far. pa: R's pending action + 1 (0 in every block); dr = 0: the",
        "selector, p2 picks the outcomes; dr = 1: p2's choice is recorded (ox_j, oy_j, cs_j = seen",
        "after the move, cf_j = seen after the slip) and [draw] applies the action to it.",
        f"Check with: {property_text}",
    ]
    lines = ["smg", "", *header(scenario, "prism-smg", notes), ""]
    lines += ["player p1", "  " + ", ".join([f"[{labels[m]}]" for m in acts] + ["[stay]"]), "endplayer",
              "player p2", "  " + ", ".join(["[reveal]", "[draw]"] + [f"[move{j}]" for j in movers]), "endplayer", ""]

    body: list[str] = [f"formula at_goal = {wt.goal_expr()}; // R's cell is a goal cell",
                       "formula pending = pa>0; // a selector state, or p2's recorded choice",
                       "formula crash = !pending & (" + wt.collision_expr(extra={j: f"k{j}={VISIBLE}" for j in movers})
                       + "); // a visible mover on R's cell",
                       "formula done = !pending & (at_goal | crash); // goal and collision blocks are absorbing",
                       "formula any_far = " + " | ".join(f"k{j}={FAR}" for j in movers) + ";"]
    new_cells, slip_cells, classes = {}, {}, {}
    for m in acts:
        L = labels[m]
        care = t.ok[:, m]
        body.append(f"formula en_{L} = {disjoin(*(guard for guard, _ in g.steps(m)))}; // R can take {L}")
        body.append(f"formula both_{L} = {g.positions(either.hides[:, m], care)}; "
                    f"// some hidden cell stays hidden after {L}, moved or slipped")
        body.append(f"formula quiet_{L} = {g.positions(either.n_new[:, m] == 0, care)}; "
                    f"// neither outcome of R's {L} reveals a cell")
        body.append(f"formula split_{L} = {g.positions(either.outcomes[:, m] >= 2, care)}; "
                    f"// R's {L} gives a far mover two or more outcomes")
        body.append(f"formula sel_{L} = any_far & split_{L}; // [{L}] goes to a selector state")
        for j in movers:
            body.append(f"formula ahead_{L}{j} = {g.after_vis(m, j)}; // mover {j}'s cell seen after R's {L}")
            body.append(f"formula sahead_{L}{j} = {g.slip_vis(m, j)}; // mover {j}'s cell seen after R's {L} slips")
        new_cells[m], slip_cells[m] = g.new_cells(m), g.slip_cells(m)
        classes[m] = sorted(set(new_cells[m]) | set(slip_cells[m]))
    body.append(f"formula deep = {g.views(t.deep)}; // some hidden cell has no visible neighbour: a far mover there stays far")
    rim_cells = g.rim_cells

    def shown(m: int, c: int) -> tuple[str, str]:
        """Return (move shows ``c``, slip shows ``c``) as formula names or ``"false"``."""
        return new_cells[m].get(c, "false"), slip_cells[m].get(c, "false")

    grid = world.grid
    v0 = int(world.view_of[world.robot.initial])
    world_module = ["module world", f"  t : [0..{n}] init 0; // whose turn: 0 = R, j = mover j", *wt.robot_decl(),
                    f"  pa : [0..{t.n_actions}] init 0; // R's pending action + 1 (selector states)",
                    "  dr : [0..1] init 0; // 1: p2's choice is recorded, [draw] applies R's action"]
    for j in movers:
        mover = scenario.movers[j - 1]
        start_visible = bool(t.is_visible(np.array([v0]), np.array([grid.index(mover.start)]))[0])
        world_module += wt.mover_decl(j, mover.start if start_visible else (0, 0))
        world_module.append(f"  k{j} : [0..2] init {VISIBLE if start_visible else FAR}; "
                            "// 0 visible, 1 known but invisible, 2 far")
    next_turn, after_draw = "&(t'=1)", "&(pa'=0)&(dr'=0)&(t'=1)"
    keep = [("false", "false", "0", "0")] * n  # far movers stay far
    chosen = [(f"cs{j}=1", f"cf{j}=1", f"ox{j}", f"oy{j}") for j in movers]
    for m in acts:
        L = labels[m]
        ready = "t=0 & !done & !pending"
        for guard, update in g.steps(m):
            where = parenthesise(guard)
            world_module.append(f"  [{L}] {ready} & !sel_{L} & (!any_far | quiet_{L}) & {where} -> "
                                f"{g.draw(m, update, next_turn, keep)};")
            for c in classes[m]:  # the only hidden cell: a far mover is there, one outcome shows it
                cx, cy = grid.cell(c)
                s, f = shown(m, c)
                world_module.append(f"  [{L}] {ready} & !sel_{L} & any_far & {parenthesise(disjoin(s, f))} & {where} -> "
                                    f"{g.draw(m, update, next_turn, [(s, f, str(cx), str(cy))] * n)};")
            world_module.append(f"  [{L}] {ready} & sel_{L} & {where} -> (pa'={m + 1});")
            world_module.append(f"  [draw] pa={m + 1} & dr=1 & {where} -> {g.draw(m, update, after_draw, chosen)};")
        world_module.append(f"  [reveal] pa={m + 1} & dr=0 -> (dr'=1);")
    for j in movers:
        world_module += _mover_turn(g, j, rim_cells, (j + 1) % (n + 1))
    world_module += ["  [stay] done -> true;", "endmodule"]

    choosers: list[str] = []
    for j in movers:
        mover = scenario.movers[j - 1]
        k = f"k{j}"
        out = ["", f"module choose{j} // p2's choice of where mover {mover.name} turns out to be",
               f"  ox{j} : [0..{scenario.width - 1}] init 0; // the chosen cell: column",
               f"  oy{j} : [0..{scenario.height - 1}] init 0; // the chosen cell: row",
               f"  cs{j} : [0..1] init 0; // 1: the chosen cell is seen after R's move",
               f"  cf{j} : [0..1] init 0; // 1: the chosen cell is seen after R's slip",
               f"  [reveal] {k}!={FAR} -> true;"]
        for m in acts:
            L = labels[m]
            out.append(f"  [reveal] pa={m + 1} & {k}={FAR} & both_{L} -> true; // hidden after both outcomes")
            for c in classes[m]:
                cx, cy = grid.cell(c)
                s, f = shown(m, c)
                rec = [f"(ox{j}'={cx})", f"(oy{j}'={cy})"]
                rec += [f"(cs{j}'=({s}?1:0))" if s != "false" else f"(cs{j}'=0)",
                        f"(cf{j}'=({f}?1:0))" if f != "false" else f"(cf{j}'=0)"]
                out.append(f"  [reveal] pa={m + 1} & {k}={FAR} & {parenthesise(disjoin(s, f))} -> {'&'.join(rec)};")
        out += [f"  [draw] true -> (ox{j}'=0)&(oy{j}'=0)&(cs{j}'=0)&(cf{j}'=0);", "endmodule"]
        choosers += out

    lines += g.formulas + body + [""] + world_module + choosers
    lines += ["", 'label "goal" = !pending & at_goal;', 'label "collision" = crash;',
              'label "selector" = pending; // p2 resolves far movers after R\'s action']
    return "\n".join(lines) + "\n"


def _mover_turn(g: SlipGameText, j: int, rim_cells: dict[int, str], after: int) -> list[str]:
    """Return mover ``j``'s own turn in the ``world`` module: it moves from its cell, or, when
    far, from a rim cell Player 2 picks (a far mover in a ``deep`` view stays far); the turn
    passes to ``after`` in every outcome."""
    k, (mx, my) = f"k{j}", mover_vars(j)
    turn = f"(t'={after})"
    ready = f"t={j} & !done"
    out = ["  // mover's own turn: it moves from its cell; if far, from a cell p2 picks",
           f"  [move{j}] {ready} & {k}={FAR} & deep -> {turn};"]
    for c in range(g.grid.n_free):
        cx, cy = g.grid.cell(c)
        guard = f"{k}!={FAR} & {mx}={cx} & {my}={cy}"
        if c in rim_cells:
            guard = f"({guard}) | ({k}={FAR} & {rim_cells[c]})"
        for rguard, dist in g.wt.model_moves(j, c):
            where = f"({guard})" if rguard == "true" else f"({guard}) & {rguard}"
            moves = " + ".join(f"{p}:{g.land(j, cell)}&{turn}" for p, cell in dist)
            out.append(f"  [move{j}] {ready} & {where} -> {moves};")
    return out


__all__ = ["SlipTables", "SlipGameText", "slip_game"]
