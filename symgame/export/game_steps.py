"""The compact PRISM-games smg for every robot: R's actions as view-changing steps
(docs/semantics.md sections 6, 7, 10.2, 10.3 and 10.4).

`symgame.export.game` writes the abstract game of a heading robot with ``fov 360``, whose
only action that changes what R sees is ``fwd``. This module writes the same encoding for
the other robots, where every action of R is such a *step*: a compass robot's ``N``,
``E``, ``S``, ``W`` (with a field of view it also turns to the direction it moved), a
heading robot's ``fwd``, ``left`` and ``right`` below 360 degrees (a turn changes R's view,
section 10.3), a graph world's labelled edges (section 10.4). Visibility is read by *view
row* (`symgame.world.World.view_of`): R's cell, or its pose ``(cell, heading)`` below 360
degrees.

Per action ``L`` and R position, as in the heading robot's file: ``new_L_X_Y`` (the step
makes ``(X, Y)`` visible), ``hides_L`` (some hidden cell stays hidden), ``split_L`` (a far
mover has two or more outcomes) and ``ahead_L{j}`` (mover ``j``'s cell is seen after the
step). Where ``sel_L`` holds, ``[L]`` only records the action in R's variable ``pa`` (the
*pending action*, ``L``'s index + 1); the selector state (``p2``) resolves the far movers
with ``[reveal]`` commands, one per outcome and mover, which PRISM composes into one choice
per combination, and R's step is done in the same transition. ``pa`` is 0 in every block,
so the PRISM model has the states of the game symgame solves: its blocks and one selector
per (block, action) with a real choice of the adversary (`symgame.explicit.game`).

Slip (section 10.2): PRISM draws the outcomes of synchronised modules independently, so R's
module (which also holds the turn ``t``) draws the slip alone: with ``q`` R stays and every
status is kept, with ``1 - q`` R succeeds, directly where that changes no status, else
through the selector (``sel_L``: the success changes a status). The value is the game's,
since the slip block does not depend on the adversary's choice; the size is the stored
game's plus the selectors of single outcomes (`symgame.export.game.predicted_counts`).
A compass robot with a field of view below 360 degrees turns when it slips, so its slip
can reveal a far mover; this encoding cannot express that, and `symgame.export.game_slip`
writes such a robot's game instead (docs/export.md).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from symgame.export.reveal import MoverUpdates, StepReveals, contains, mover_turn, rows_per_cell, sparse_keys as _keys
from symgame.export.expr import conjoin, disjoin, free_cells_expr, lookup_tree, parenthesise
from symgame.export.world import WorldText, header, mover_vars
from symgame.model import Refinement, Scenario
from symgame.world import World
from symgame.world.history import FAR, KNOWN, VISIBLE


class StepTables(StepReveals):
    """What R learns at each step and in each view row (docs/semantics.md sections 4, 6, 10.3).

    ``p`` is R's position (`symgame.world.RobotGraph`), ``m`` one of R's actions, ``v`` a
    view row and ``c`` a mover's free cell; "hidden" means not visible from the view row.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.F = world.grid.n_free
        robot = world.robot
        self.n_positions = robot.n_positions
        self.n_actions = robot.n_actions
        self.visible_keys = _keys(world.visible, self.F)
        self.n_hidden_view = self.F - np.bincount(self.visible_keys // self.F, minlength=world.n_views)

    def is_visible(self, views: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Return whether the cells are visible from the view rows (elementwise)."""
        return contains(self.visible_keys, np.asarray(views, dtype=np.int64) * self.F + np.asarray(cells, dtype=np.int64))

    @cached_property
    def ok(self) -> np.ndarray:
        """Return the bool ``(P, A)``: action ``m`` is enabled at position ``p``."""
        return self.world.robot.succ >= 0

    @property
    def enabled(self) -> np.ndarray:  # StepReveals' rows are R's positions, its steps R's actions
        return self.ok

    @property
    def n_rows(self) -> int:
        return self.n_positions

    def after(self, m: int) -> np.ndarray:
        """Return per position the view row after action ``m`` (-1 where it is disabled)."""
        succ = self.world.robot.succ[:, m]
        return np.where(succ >= 0, self.world.view_of[np.maximum(succ, 0)], -1)

    @cached_property
    def newly(self) -> list[np.ndarray]:
        """Return per action the sorted keys ``p * F + c``: ``c`` hidden before the step from
        ``p`` and visible after it."""
        F, out = self.F, []
        for m in range(self.n_actions):
            p = np.flatnonzero(self.ok[:, m])
            step = sp.csr_array((np.ones(p.size), (p, self.after(m)[p])), shape=(self.n_positions, self.world.n_views))
            keys = _keys(step @ self.world.visible, F)  # row p: cells visible after the step
            out.append(keys[~self.is_visible(self.world.view_of[keys // F], keys % F)])
        return out

    @cached_property
    def n_hidden(self) -> np.ndarray:
        """Return the number of hidden free cells per position (its view row's)."""
        return self.n_hidden_view[self.world.view_of]

    @cached_property
    def deep(self) -> np.ndarray:
        """Return per view row "some hidden cell has no visible free neighbour"."""
        return self.n_hidden_view > np.bincount(self.rim // self.F, minlength=self.world.n_views)


class StepGameText(MoverUpdates):
    """The formulas and commands of one scenario's smg with R's actions as steps."""

    def __init__(self, world: World, one_step: bool) -> None:
        self.wt = WorldText(world)
        self.world = world
        self.grid = world.grid
        self.robot = world.robot
        self.tables = StepTables(world)
        self.one_step = one_step
        self.labels = self.wt.action_labels()
        self.formulas: list[str] = []
        self._see: dict[int, str] = {}

    # --- R's positions as expressions ------------------------------------------------------

    def name(self, prefix: str, c: int) -> str:
        """Return the formula name ``prefix_X_Y`` of free cell ``c``."""
        cx, cy = self.grid.cell(c)
        return f"{prefix}_{cx}_{cy}"

    def _cells(self, cells: np.ndarray, care: np.ndarray) -> str:
        """Return an expression over ``x``, ``y`` true on the free cells ``cells``; ``care`` is
        the ``[y, x]`` mask of the cells that matter (only the box around ``cells`` is read)."""
        return free_cells_expr(self.grid, cells, care)

    def positions(self, want: np.ndarray, care: np.ndarray | None = None) -> str:
        """Return an expression over R's variables true on the positions of the bool mask
        ``want`` (``(P,)``); positions outside ``care`` are don't-care."""
        robot = self.robot
        care = np.ones(want.shape, dtype=bool) if care is None else care
        want = want & care
        if not robot.has_heading:
            return self._cells(robot.cell[want], self.wt.cell_mask(robot.cell[care]))
        parts = []
        for h in range(4):
            at = robot.heading == h
            cells = robot.cell[want & at]
            if cells.size:
                parts.append(conjoin(f"h={h}", self._cells(cells, self.wt.cell_mask(robot.cell[care & at]))))
        return disjoin(*parts) if parts else "false"

    def views(self, want: np.ndarray) -> str:
        """Return an expression over R's variables true where R's view row is in the bool mask
        ``want`` (``(n_views,)``)."""
        return self.positions(want[self.world.view_of])

    def see(self, c: int) -> str:
        """Return the name of "free cell ``c`` is visible from R's view row" (or true / false)."""
        if c not in self._see:
            col = self.world.visible[:, [c]].toarray()[:, 0] != 0
            if col.all():
                self._see[c] = "true"
            elif not col.any():
                self._see[c] = "false"
            else:
                self._see[c] = self.name("see", c)
                cx, cy = self.grid.cell(c)
                self.formulas.append(f"formula {self._see[c]} = {self.views(col)}; // ({cx}, {cy}) visible from R")
        return self._see[c]

    # --- R's actions -------------------------------------------------------------------

    def steps(self, m: int) -> list[tuple[str, str]]:
        """Return R's commands ``(guard, update)`` of action ``m`` (no slip)."""
        wt, label = self.wt, self.labels[m]
        if self.world.is_graph:  # docs/semantics.md 10.4: one command per labelled edge
            return [(f"x={a}", f"(x'={b})") for a, b in wt.graph_steps(m)]
        if wt.compass:
            ok = wt.fwd_expr(m)
            if ok == "false":
                return []
            look = f"&(h'={m})" if wt.has_heading else ""  # section 10.3: R looks the way it moved
            return [(ok, wt.fwd_update(m) + look)]
        if label == "fwd":
            return [(conjoin(f"h={h}", wt.fwd_expr(h)), wt.fwd_update(h)) for h in range(4) if wt.fwd_expr(h) != "false"]
        return [("true", wt.turn_updates()[label])]

    def after_vis(self, m: int, j: int) -> str:
        """Return "mover ``j``'s cell is visible after R's action ``m``" (a lookup on R's position)."""
        return self._vis_after(self.tables.after(m), j)

    def _vis_after(self, after: np.ndarray, j: int) -> str:
        """Return "mover ``j``'s cell is visible from view ``after[p]``" as a lookup on R's pose ``p``."""
        mx, my = mover_vars(j)
        robot, table = self.robot, {}
        for p in np.flatnonzero(after >= 0):  # output formatting: one expression per R position
            px, py = (int(v) for v in self.grid.free_cells[robot.cell[p]])
            key = (px, py, int(robot.heading[p])) if robot.has_heading else (px, py)
            table[key] = self.wt._window_expr(int(after[p]), mx, my, cameras_matter=False)
        if not table:
            return "false"
        names = ("x", "y", "h") if robot.has_heading else ("x", "y")
        return disjoin(self.wt.camera_expr(mx, my), lookup_tree(table, names))

    def new_cells(self, m: int) -> dict[int, str]:
        """Return the formula name ``new_L_X_Y`` per cell that action ``m`` makes visible somewhere."""
        label = self.labels[m]
        return self._cell_formulas(m, self.tables.newly[m], f"new_{label}", f"R's {label} makes")

    def _cell_formulas(self, m: int, keys: np.ndarray, prefix: str, what: str) -> dict[int, str]:
        """Write one formula ``PREFIX_X_Y`` per cell of ``keys`` (position * F + cell): the R
        positions, among those where action ``m`` is enabled, whose key holds that cell."""
        names: dict[int, str] = {}
        care = self.tables.ok[:, m]
        for cell, p in rows_per_cell(keys, self.tables.F):  # output formatting: one formula per cell
            names[cell] = self.name(prefix, cell)
            cx, cy = self.grid.cell(cell)
            want = np.zeros(self.tables.n_positions, dtype=bool)
            want[p] = True
            self.formulas.append(f"formula {names[cell]} = {self.positions(want, care)}; "
                                 f"// {what} ({cx}, {cy}) visible")
        return names

    def forced_cells(self, m: int) -> list[int]:
        """Return the cells where a far mover must appear at some step ``m`` (its only outcome)."""
        t = self.tables
        forced = t.ok[:, m] & (t.outcomes[:, m] == 1) & ~t.hides[:, m]
        keys = t.newly[m]
        return sorted(set((keys[forced[keys // t.F]] % t.F).tolist()))

    @cached_property
    def rim_cells(self) -> dict[int, str]:
        """Return the formula name ``rim_X_Y`` per cell that is a rim cell from some view row."""
        names: dict[int, str] = {}
        for cell, v in rows_per_cell(self.tables.rim, self.tables.F):  # output formatting: one formula per cell
            names[cell] = self.name("rim", cell)
            cx, cy = self.grid.cell(cell)
            want = np.zeros(self.world.n_views, dtype=bool)
            want[v] = True
            self.formulas.append(f"formula {names[cell]} = {self.views(want)}; "
                                 f"// R views from which ({cx}, {cy}) is hidden next to a visible cell")
        return names

    # --- the movers' updates ----------------------------------------------------------------

    def move_commands(self, j: int, c: int) -> list[tuple[str, str]]:
        """Return ``(R guard, distribution)`` of mover ``j``'s move from cell ``c`` (exact rationals)."""
        return self.model_move_commands(j, c)

    def appear(self, j: int, c: int) -> str:
        """Return mover ``j``'s update "is visible on cell ``c``"."""
        mx, my = mover_vars(j)
        cx, cy = self.grid.cell(c)
        return f"(k{j}'={VISIBLE})&({mx}'={cx})&({my}'={cy})"

    def lost_update(self, m: int, j: int) -> str:
        """Return visible mover ``j``'s update at R's action ``m``: still seen, or lost."""
        k, (mx, my) = f"k{j}", mover_vars(j)
        a = f"ahead_{self.labels[m]}{j}"
        if self.one_step:  # lost: known at its cell until it moves (docs/semantics.md section 7)
            return f"({k}'=({a}?{VISIBLE}:{KNOWN}))"
        return f"({k}'=({a}?{VISIBLE}:{FAR}))&({mx}'=({a}?{mx}:0))&({my}'=({a}?{my}:0))"


def step_game(scenario: Scenario, world: World, refinement: Refinement, property_text: str) -> str:
    """Return the abstract game (refinement none or one-step) of a robot whose every action is a step."""
    g = StepGameText(world, refinement is Refinement.ONE_STEP)
    wt, t = g.wt, g.tables
    n = wt.n_movers
    movers = range(1, n + 1)
    labels = g.labels
    acts = [m for m in range(t.n_actions) if g.steps(m)]
    q = world.robot.slip_exact
    slips = {m: bool(world.robot.moving[m]) and q != 0 for m in acts}
    """Actions whose outcome is drawn by R's module alone (slip): the movers wait for ``[reveal]``."""

    notes = [
        f"The abstract game of docs/semantics.md section 6, refinement {refinement.value}: one PRISM",
        "state per block of the game symgame solves, and one selector state per (block, action)",
        "of R on which the adversary has a choice; every action of R is a step that can change",
        "what R sees. Player p1 = R (maximises), player p2 = the adversary (minimises), who also",
        "owns the movers' turns. Mover status k_j: 0 visible, 1 known but invisible, 2 far.",
        "pa: R's pending action + 1 in a selector state (p2 resolves the far movers), else 0.",
    ]
    if q != 0:
        notes += [f"Slip {q}: a moving action leaves R in place with probability {q}, every mover's status",
                  "kept; where its success changes a status, it reaches the selector state with 1 - q."]
    notes.append(f"Check with: {property_text}")
    lines = ["smg", "", *header(scenario, "prism-smg", notes), ""]
    lines += ["player p1", "  " + ", ".join([f"[{labels[m]}]" for m in acts] + ["[stay]"]), "endplayer",
              "player p2", "  " + ", ".join(["[reveal]"] + [f"[move{j}]" for j in movers]), "endplayer", ""]

    body: list[str] = [f"formula at_goal = {wt.goal_expr()}; // R's cell is a goal cell",
                       "formula pending = pa>0; // a selector state",
                       "formula crash = !pending & (" + wt.collision_expr(extra={j: f"k{j}={VISIBLE}" for j in movers})
                       + "); // a visible mover on R's cell",
                       "formula done = !pending & (at_goal | crash); // goal and collision blocks are absorbing",
                       "formula any_far = " + " | ".join(f"k{j}={FAR}" for j in movers) + ";"]
    new_cells, forced = {}, {}
    for m in acts:
        L = labels[m]
        care = t.ok[:, m]
        body.append(f"formula en_{L} = {disjoin(*(guard for guard, _ in g.steps(m)))}; // R can take {L}")
        body.append(f"formula hides_{L} = {g.positions(t.hides[:, m], care)}; // some hidden cell stays hidden after {L}")
        for j in movers:
            body.append(f"formula ahead_{L}{j} = {g.after_vis(m, j)}; // mover {j}'s cell seen after R's {L}")
        if slips[m]:
            body.append(f"formula quiet_{L} = {g.positions(t.n_new[:, m] == 0, care)}; // R's {L} reveals no cell")
            keep = " & ".join(f"(k{j}={VISIBLE} & ahead_{L}{j} | k{j}={FAR} & quiet_{L})" for j in movers)
            body.append(f"formula sel_{L} = !({keep}); // R's {L} changes a status: its success goes to a selector state")
        else:
            body.append(f"formula split_{L} = {g.positions(t.outcomes[:, m] >= 2, care)}; "
                        f"// R's {L} gives a far mover two or more outcomes")
            body.append(f"formula sel_{L} = any_far & split_{L}; // [{L}] goes to a selector state")
        new_cells[m] = g.new_cells(m)
        forced[m] = [] if slips[m] else g.forced_cells(m)
    body.append(f"formula deep = {g.views(t.deep)}; // some hidden cell has no visible neighbour: a far mover there stays far")
    rim_cells = g.rim_cells

    robot = ["module robot", f"  t : [0..{n}] init 0; // whose turn: 0 = R, j = mover j", *wt.robot_decl(),
             f"  pa : [0..{t.n_actions}] init 0; // R's pending action + 1 (selector states)"]
    for m in acts:
        L = labels[m]
        ready = "t=0 & !done & !pending"
        for guard, update in g.steps(m):
            if slips[m]:
                stay = f"{q}:(t'=1)"  # a slip: R stays where it is, every status is kept
                robot.append(f"  [{L}] {ready} & !sel_{L} & {parenthesise(guard)} -> {1 - q}:{update}&(t'=1) + {stay};")
                robot.append(f"  [{L}] {ready} & sel_{L} & {parenthesise(guard)} -> {1 - q}:(pa'={m + 1}) + {stay};")
            else:
                robot.append(f"  [{L}] {ready} & !sel_{L} & {parenthesise(guard)} -> {update}&(t'=1);")
            robot.append(f"  [reveal] {conjoin(f'pa={m + 1}', guard)} -> {update}&(pa'=0)&(t'=1);")
        if not slips[m]:
            robot.append(f"  [{L}] {ready} & sel_{L} & en_{L} -> (pa'={m + 1});")
    for j in movers:
        robot.append(f"  [move{j}] t={j} & !done -> (t'={(j + 1) % (n + 1)});")
    robot += ["  [stay] done -> true;", "endmodule"]

    mover_lines: list[str] = []
    grid = world.grid
    v0 = int(world.view_of[world.robot.initial])
    for j in movers:
        mover = scenario.movers[j - 1]
        mx, my = mover_vars(j)
        k = f"k{j}"
        start_visible = bool(t.is_visible(np.array([v0]), np.array([grid.index(mover.start)]))[0])
        out = ["", f"module mover{j} // {mover.name}", *wt.mover_decl(j, mover.start if start_visible else (0, 0))]
        out.append(f"  {k} : [0..2] init {VISIBLE if start_visible else FAR}; // 0 visible, 1 known but invisible, 2 far")
        for m in acts:
            L = labels[m]
            if not slips[m]:
                out.append(f"  // R's {L} without a choice for p2 (with one, the selector's [reveal] resolves it)")
                out.append(f"  [{L}] !sel_{L} & {k}={VISIBLE} -> {g.lost_update(m, j)};")
                out.append(f"  [{L}] !sel_{L} & {k}={FAR} & hides_{L} -> true;")
                for c in forced[m]:
                    out.append(f"  [{L}] !sel_{L} & {k}={FAR} & {new_cells[m][c]} -> {g.appear(j, c)};")
                out.append(f"  [{L}] sel_{L} -> true;")
            else:
                out.append(f"  // R's {L} (slip): the selector's [reveal] says where a far mover turns out to be")
            out.append(f"  [reveal] pa={m + 1} & {k}={VISIBLE} -> {g.lost_update(m, j)};")
            out.append(f"  [reveal] pa={m + 1} & {k}={FAR} & hides_{L} -> true;")
            for c, name in new_cells[m].items():
                out.append(f"  [reveal] pa={m + 1} & {k}={FAR} & {name} -> {g.appear(j, c)};")
        out += mover_turn(j, grid, rim_cells, g.move_commands)
        out.append("endmodule")
        mover_lines += out

    lines += g.formulas + body + [""] + robot + mover_lines
    lines += ["", 'label "goal" = !pending & at_goal;', 'label "collision" = crash;',
              'label "selector" = pending; // p2 resolves far movers after R\'s action']
    return "\n".join(lines) + "\n"


__all__ = ["StepTables", "StepGameText", "step_game"]
