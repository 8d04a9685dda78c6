"""The abstract game as a compact PRISM-games ``smg`` (docs/semantics.md sections 6 and 7).

Paper Definition "Abstract PG" with the refinement none or one-step, encoded so that the
PRISM model has exactly the states of the game symgame solves (`symgame.explicit.game`):
its blocks, plus one selector state per forward step of R on which the adversary has a real
choice. Player 2's choices are commands of that state, not states of their own, and
concrete states that lead to the same blocks are one command, as in the solved game.

Variables, besides R's ``x``, ``y``, ``h`` and the turn ``t`` (0 = R, ``j`` = mover ``j``):
per mover ``j`` its status ``k{j}`` (0 visible, 1 known but invisible: one-step, R lost
sight of it by its own move; 2 far; 3 pending: far, R has just chosen ``fwd`` and the
adversary has not yet said where the mover turns out to be) and its cell ``mx{j}``,
``my{j}`` (reset to (0, 0) when far or pending, so that equal blocks are equal states).

Per round:

* R's turn, a block owned by ``p1``: ``[left]``, ``[right]`` (nothing is revealed: the
  statuses stay) and ``[fwd]``. A forward step decides, for each far mover, between
  "appears at a cell that the step makes visible" (``new_X_Y``) and "stays hidden"
  (``fwd_hides``); each visible mover stays visible or is lost (``ahead{j}``: seen from the
  cell ahead). Where some far mover has two or more outcomes (``fwd_split``), ``[fwd]`` marks
  every far mover pending and the selector state (``p2``) resolves them with ``[reveal]``:
  one command per outcome and mover, which PRISM composes into one choice per combination,
  and R moves then. Otherwise ``[fwd]`` does it all in one step.
* mover ``j``'s turn, a block owned by ``p2`` with action ``[move{j}]``: a visible or known
  mover moves from its cell; for a far mover the adversary picks a hidden cell next to a
  visible one (``rim_X_Y``, one command per cell, the mover moves from there) or "stays far"
  (``deep``: some hidden cell has no visible neighbour, every move from it stays hidden).
  Every landing cell is classified at once (``see_X_Y``: visible from R's cell).

Goal and collision blocks (a visible mover on R's cell) only have ``[stay]``. The value of
``<<p1>> Pmax=? [ !"collision" U "goal" ]`` is the game value; `predicted_counts` gives the
model's size from the explicit game, which Storm's build of the file reproduces (tested).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from symgame.export import ExportError
from symgame.export.expr import conjoin, disjoin, free_cells_expr
from symgame.export.reveal import MoverUpdates, StepReveals, contains, mover_turn, rows_per_cell, sparse_keys as _sparse_keys
from symgame.export.world import WorldText, header, mover_vars
from symgame.model import Movement, Refinement, Scenario
from symgame.world.history import FAR, KNOWN, VISIBLE
from symgame.world import World, build_world

if TYPE_CHECKING:
    from symgame.explicit.game import AbstractGame

PROPERTY = '<<p1>> Pmax=? [ !"collision" U "goal" ]'
"""The game property (PRISM-games rPATL); Player 2 minimises."""

PENDING = 3
"""The value of a mover's status variable ``k{j}`` between R's step and the reveal; the
others are the observation kinds `VISIBLE`, `KNOWN`, `FAR` of `symgame.world.history`."""

REFINEMENTS = tuple(r for r in Refinement if r.memoryless)
"""The refinements the smg export encodes (their far blocks carry no history)."""


@dataclass(frozen=True, eq=False)
class RevealTables(StepReveals):
    """What R learns per position, over free cells (docs/semantics.md sections 4 and 6).

    ``q`` is R's cell, ``c`` a mover's cell; "hidden" means not visible from ``q``.
    """

    world: World

    @property
    def n_cells(self) -> int:
        """Return the number of free cells."""
        return self.world.grid.n_free

    F = n_cells  # StepReveals' rows are R's cells, its steps the four headings' forward steps
    n_rows = n_cells

    @property
    def enabled(self) -> np.ndarray:
        return self.fwd_ok

    @cached_property
    def visible_keys(self) -> np.ndarray:
        """Return the sorted keys ``q * F + c`` of the visible pairs."""
        return _sparse_keys(self.world.visible, self.n_cells)

    @cached_property
    def n_hidden(self) -> np.ndarray:
        """Return the number of hidden free cells per R cell."""
        return self.n_cells - np.bincount(self.visible_keys // self.n_cells, minlength=self.n_cells)

    @cached_property
    def fwd_ok(self) -> np.ndarray:
        """Return the bool ``(F, 4)``: R at cell ``q`` facing ``h`` can step forward."""
        return self.world.robot.ahead.reshape(-1, 4) >= 0

    def _is_visible(self, keys: np.ndarray) -> np.ndarray:
        """Return whether the pairs ``q * F + c`` are visible."""
        return contains(self.visible_keys, keys)

    @cached_property
    def newly(self) -> list[np.ndarray]:
        """Return per heading ``h`` the sorted keys ``q * F + c``: ``c`` is hidden from ``q``
        and visible from the cell ahead of ``q`` (``vis(q') \\ vis(q)``)."""
        F = self.n_cells
        out = []
        for h in range(4):
            ahead = self.world.robot.ahead.reshape(-1, 4)[:, h]
            q = np.flatnonzero(ahead >= 0)
            step = sp.csr_array((np.ones(q.size), (q, ahead[q])), shape=(F, F))
            keys = _sparse_keys(step @ self.world.visible, F)  # row q: vis(q')
            out.append(keys[~self._is_visible(keys)])
        return out

    @cached_property
    def deep(self) -> np.ndarray:
        """Return per R cell "some hidden cell has no visible free neighbour"."""
        return self.n_hidden > np.bincount(self.rim // self.n_cells, minlength=self.n_cells)


@dataclass(frozen=True)
class SmgCounts:
    """Sizes of the PRISM model that `abstract_game` writes (as Storm or PRISM-games build it)."""

    states: int
    choices: int
    transitions: int
    blocks: int
    """The game's Player-1 states (symgame's blocks)."""
    selectors: int
    """States where the adversary resolves far movers after R's forward step."""
    player1: int
    """States owned by ``p1``: blocks at R's turn, and goal and collision blocks."""
    player2: int
    """States owned by ``p2``: selectors and the other blocks at a mover's turn."""


def predicted_counts(scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP) -> SmgCounts:
    """Return the size of ``scenario``'s smg export: that of the game symgame solves.

    The explicit engine's stored game (`symgame.explicit.game.build_abstract_game`) has the
    blocks plus a Player-2 state per (block, movement) with several outcomes; the file
    encodes each of them as one PRISM state, each stored row as one choice and each
    successor of a row as one transition.
    """
    from symgame.explicit.game import build_abstract_game
    from symgame.world.cells import cell_tables

    _check(refinement)
    world = build_world(scenario)
    return game_counts(world, build_abstract_game(world, cell_tables(world), refinement))


def game_counts(world: World, abstract: AbstractGame) -> SmgCounts:
    """Return `predicted_counts` of an abstract game already built for ``world``."""
    from symgame.explicit.game import is_absorbing

    game = abstract.game
    p, t, status = abstract.space.decode(abstract.block_keys)
    goal, collision = is_absorbing(world, abstract.space, p, status)
    mover_turn = int(((t > 0) & ~(goal | collision)).sum())  # owned by p2 ([move{j}])
    selectors = game.n_states - abstract.n_blocks
    if world.slip_turns:
        extra = extra_transitions = _recorded_choices(abstract)
    elif world.robot.slip_exact != 0:
        extra, extra_transitions = _slip_difference(world, abstract)
    else:
        extra = extra_transitions = 0
    return SmgCounts(
        states=game.n_states + extra, choices=game.n_choices + extra,
        transitions=game.n_transitions + extra_transitions,
        blocks=abstract.n_blocks, selectors=selectors + extra,
        player1=abstract.n_blocks - mover_turn, player2=selectors + extra + mover_turn,
    )


def _recorded_choices(abstract: AbstractGame) -> int:
    """Return the states (and transitions) that the smg of a robot whose slip turns it has
    beyond the stored game: one per branch of a Player-2 state after R's action.

    The file (`symgame.export.game_slip`) records the adversary's choice in a state of its
    own before it draws the slip: a Player-2 state with ``b`` branches of two entries each
    (moved, slipped) becomes a selector with ``b`` one-entry choices and ``b`` states with
    one two-entry choice, so ``b`` more states, choices and transitions, and the same value.
    """
    game, nb = abstract.game, abstract.n_blocks
    rows = np.arange(game.row_start[nb], game.row_start[game.n_states])
    nnz = np.diff(game.matrix.tocsr().indptr)[rows]
    if np.any(nnz != 2):
        raise AssertionError("a branch of a turning slip has no success or no slip entry")
    return int(rows.size)


def _slip_difference(world: World, abstract: AbstractGame) -> tuple[int, int]:
    """Return ``(states, transitions)`` that the smg of a slipping robot has beyond the stored game.

    The file draws a slip in R's module before the adversary resolves anything
    (`symgame.export.game_steps`): a moving action whose success changes some mover's status
    reaches, with ``1 - q``, a selector state whose choices are the outcomes (one transition
    each), and with ``q`` the slip block. The stored game instead puts both outcomes in every
    branch, with a Player-2 state only where there are several branches. So a single branch
    that changes a status is one more state, choice and transition in the file, and a
    Player-2 state with ``b`` branches and ``e`` entries has ``2 + b - (1 + e)`` more
    transitions (its relay row becomes the two-way draw). The value is the same: the slip
    block is the same for every branch (docs/semantics.md section 10.2).
    """
    from symgame.explicit.game import is_absorbing

    game, nb = abstract.game, abstract.n_blocks
    p, t, status = abstract.space.decode(abstract.block_keys)
    goal, collision = is_absorbing(world, abstract.space, p, status)
    owner = np.repeat(np.arange(game.n_states), np.diff(game.row_start))
    label = game.choice_label
    m = game.matrix.tocsr()
    nnz = np.diff(m.indptr)
    own = owner < nb
    r_turn = np.zeros(owner.size, dtype=bool)
    r_turn[own] = (t[owner[own]] == 0) & ~(goal | collision)[owner[own]]
    is_action = (label >= 0) & (label < world.robot.n_actions)
    moving = r_turn & is_action & world.robot.moving[np.where(is_action, label, 0)]
    rows = np.flatnonzero(moving)
    first = m.indices[m.indptr[rows]]
    relay = rows[(nnz[rows] == 1) & (first >= nb)]
    # a Player-2 state of a slipping move: b rows, e entries
    p2 = m.indices[m.indptr[relay]]
    n_rows = np.bincount(owner, minlength=game.n_states)
    n_entries = np.bincount(owner, weights=nnz, minlength=game.n_states).astype(np.int64)
    transitions = int((2 + n_rows[p2] - 1 - n_entries[p2]).sum())
    # a single branch: its success entry (R moved) and the slip entry (R stays)
    single = rows[~np.isin(rows, relay)]
    changed = 0
    if single.size:
        starts, ends = m.indptr[single], m.indptr[single + 1]
        if np.any(ends - starts != 2):
            raise AssertionError("a slipping move's row has no success or no slip entry")
        src = owner[single]
        for off in (0, 1):  # the success entry is the one that leaves R's position
            dst = m.indices[starts + off]
            dp, _, dstatus = abstract.space.decode(abstract.block_keys[dst])
            moved = dp != world.robot.fail[p[src], label[single]]
            changed += int((moved & np.any(dstatus != status[src], axis=1)).sum())
    return changed, transitions + changed


def _check(refinement: Refinement) -> None:
    """Raise `ExportError` unless the smg export encodes ``refinement``."""
    if refinement not in REFINEMENTS:
        raise ExportError(f"prism-smg export supports the refinements "
                          f"{', '.join(r.value for r in REFINEMENTS)}, not {refinement.value!r}")


class _GameText(MoverUpdates):
    """The formulas and commands of one scenario's smg (output formatting, per cell)."""

    def __init__(self, world: World, one_step: bool) -> None:
        self.wt = WorldText(world)
        self.world = world
        self.grid = world.grid
        self.rt = RevealTables(world)
        self.one_step = one_step
        self.formulas: list[str] = []
        self._see: dict[int, str] = {}

    def name(self, prefix: str, c: int) -> str:
        """Return the formula name ``prefix_X_Y`` of free cell ``c``."""
        cx, cy = self.grid.cell(c)
        return f"{prefix}_{cx}_{cy}"

    @cached_property
    def step_care(self) -> list[np.ndarray]:
        """Return per heading the ``[y, x]`` mask of R cells that can step forward."""
        return [self.wt.cell_mask(np.flatnonzero(self.rt.fwd_ok[:, h])) for h in range(4)]

    def r_cells(self, cells: np.ndarray, care: np.ndarray) -> str:
        """Return an expression over R's ``x``, ``y``: true on the free cells ``cells`` (indices).

        ``care`` is the ``[y, x]`` mask of the cells that matter; only the box around
        ``cells`` is examined (cells outside it are not wanted).
        """
        return free_cells_expr(self.grid, cells, care)

    def r_positions(self, cells: list[np.ndarray]) -> str:
        """Return an expression over ``x``, ``y``, ``h`` true where R is on ``cells[h]`` facing
        ``h`` (positions where R cannot step forward are don't-care)."""
        return disjoin(*(conjoin(f"h={h}", self.r_cells(c, self.step_care[h])) for h, c in enumerate(cells) if c.size))

    def r_where(self, want: np.ndarray) -> str:
        """Return `r_positions` of the ``(F, 4)`` bool mask ``want``."""
        return self.r_positions([np.flatnonzero(want[:, h] & self.rt.fwd_ok[:, h]) for h in range(4)])

    def see(self, c: int) -> str:
        """Return the name of "free cell ``c`` is visible from R's cell" (or true / false)."""
        if c not in self._see:
            expr = self.wt.seen_expr(c)
            if expr in ("true", "false"):
                self._see[c] = expr
            else:
                self._see[c] = self.name("see", c)
                cx, cy = self.grid.cell(c)
                self.formulas.append(f"formula {self._see[c]} = {expr}; // ({cx}, {cy}) visible from R's cell")
        return self._see[c]

    def move_commands(self, j: int, c: int) -> list[tuple[str, str]]:
        """Return ``(R guard, distribution)`` of mover ``j``'s move from cell ``c``.

        One entry with guard ``"true"``, or one per R cell for a ``chase``/``avoid`` mover
        (docs/semantics.md section 10.1); probabilities are exact rationals.
        """
        if self.world.move_table(j - 1).uniform is not None:
            return [("true", self.move_from(j, c))]
        return self.model_move_commands(j, c)

    def move_from(self, j: int, c: int) -> str:
        """Return mover ``j``'s uniform move from cell ``c`` (docs/semantics.md section 2)."""
        nb = self.world.mover.moves[c]
        nb = nb[nb >= 0]
        if nb.size == 0:
            return self.land(j, c)  # no free neighbour: it stays put
        p = "1" if nb.size == 1 else f"1/{nb.size}"
        return " + ".join(f"{p}:{self.land(j, int(n))}" for n in nb)

    def appear(self, j: int, c: int) -> str:
        """Return mover ``j``'s update "is visible on cell ``c``"."""
        mx, my = mover_vars(j)
        cx, cy = self.grid.cell(c)
        return f"(k{j}'={VISIBLE})&({mx}'={cx})&({my}'={cy})"

    def lost_update(self, j: int) -> str:
        """Return visible mover ``j``'s update at R's step: still seen from the cell ahead, or lost."""
        k = f"k{j}"
        mx, my = mover_vars(j)
        if self.one_step:  # lost: known at its cell until it moves (docs/semantics.md section 7)
            return f"({k}'=(ahead{j}?{VISIBLE}:{KNOWN}))"
        return f"({k}'=(ahead{j}?{VISIBLE}:{FAR}))&({mx}'=(ahead{j}?{mx}:0))&({my}'=(ahead{j}?{my}:0))"

    @cached_property
    def new_cells(self) -> dict[int, str]:
        """Return the formula name ``new_X_Y`` per cell that some forward step makes visible."""
        F = self.rt.n_cells
        q = np.concatenate([k // F for k in self.rt.newly])
        c = np.concatenate([k % F for k in self.rt.newly])
        h = np.concatenate([np.full(k.size, d) for d, k in enumerate(self.rt.newly)])
        order = np.lexsort((q, h, c))
        q, c, h = q[order], c[order], h[order]
        names: dict[int, str] = {}
        bounds = np.flatnonzero(np.r_[True, c[1:] != c[:-1], True]) if c.size else np.array([0])
        for s, e in zip(bounds[:-1], bounds[1:]):  # output formatting: one formula per cell
            cell = int(c[s])
            names[cell] = self.name("new", cell)
            cx, cy = self.grid.cell(cell)
            per_heading = [q[s:e][h[s:e] == d] for d in range(4)]
            self.formulas.append(f"formula {names[cell]} = {self.r_positions(per_heading)}; "
                                 f"// R's step ahead makes ({cx}, {cy}) visible")
        return names

    @cached_property
    def forced_cells(self) -> list[int]:
        """Return the cells where a far mover must appear at some step: the step makes
        exactly one cell visible and no hidden cell stays hidden (its only outcome)."""
        F = self.rt.n_cells
        forced = self.rt.fwd_ok & (self.rt.outcomes == 1) & ~self.rt.hides
        cells = [keys[forced[keys // F, h]] % F for h, keys in enumerate(self.rt.newly)]
        return sorted(set(np.concatenate(cells).tolist()))

    @cached_property
    def rim_cells(self) -> dict[int, str]:
        """Return the formula name ``rim_X_Y`` per cell that is a rim cell for some R cell."""
        names: dict[int, str] = {}
        for cell, q in rows_per_cell(self.rt.rim, self.rt.n_cells):  # output formatting: one formula per cell
            names[cell] = self.name("rim", cell)
            cx, cy = self.grid.cell(cell)
            self.formulas.append(f"formula {names[cell]} = {self.r_cells(q, self.wt.free)}; "
                                 f"// R cells from which ({cx}, {cy}) is hidden next to a visible cell")
        return names


def abstract_game(scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP) -> str:
    """Return the abstract game of ``scenario`` (refinement none or one-step) as a PRISM smg."""
    _check(refinement)
    world = build_world(scenario)
    if world.is_graph or scenario.robot.movement is not Movement.HEADING or world.heading_view or world.robot.slip_exact:
        # a compass robot, a graph world's robot, a field of view below 360 degrees: every
        # action of R may change its view; slip: R's module draws the outcome (docs/semantics.md
        # sections 10.2-10.4)
        from symgame.export.game_steps import step_game

        if world.slip_turns:
            # a compass robot whose slip turns it: the adversary's choice comes before the
            # draw and decides both outcomes' reveals (docs/semantics.md section 10.2)
            from symgame.export.game_slip import slip_game

            return slip_game(scenario, world, refinement, PROPERTY)
        return step_game(scenario, world, refinement, PROPERTY)
    g = _GameText(world, refinement is Refinement.ONE_STEP)
    wt, rt = g.wt, g.rt
    n = wt.n_movers
    movers = range(1, n + 1)

    notes = [
        f"The abstract game of docs/semantics.md section 6, refinement {refinement.value}: one PRISM",
        "state per block of the game symgame solves, and one selector state per forward step",
        "of R on which the adversary has a choice. Player p1 = R (maximises), player p2 = the",
        "adversary (minimises), who also owns the movers' turns. Mover status k_j: 0 visible,",
        "1 known but invisible, 2 far, 3 pending (far, R has chosen fwd, p2 resolves it).",
        f"Check with: {PROPERTY}",
    ]
    lines = ["smg", "", *header(scenario, "prism-smg", notes), ""]
    lines += ["player p1", "  [fwd], [left], [right], [stay]", "endplayer",
              "player p2", "  " + ", ".join(["[reveal]"] + [f"[move{j}]" for j in movers]), "endplayer", ""]

    # --- formulas: R's position ---
    body: list[str] = []
    body.append(f"formula at_goal = {wt.goal_expr()}; // R's cell is a goal cell")
    body.append("formula pending = " + " | ".join(f"k{j}={PENDING}" for j in movers) + "; // a selector state")
    body.append("formula crash = !pending & (" + wt.collision_expr(extra={j: f"k{j}={VISIBLE}" for j in movers})
                + "); // a visible mover on R's cell")
    body.append("formula done = !pending & (at_goal | crash); // goal and collision blocks are absorbing")
    body.append("formula fwd_ok = " + disjoin(*(conjoin(f"h={h}", wt.fwd_expr(h)) for h in range(4)))
                + "; // the cell ahead of R is free")
    body.append("formula any_far = " + " | ".join(f"k{j}={FAR}" for j in movers) + ";")
    body.append(f"formula fwd_split = {g.r_where(rt.outcomes >= 2)}; "
                "// R's step ahead gives a far mover two or more outcomes")
    body.append("formula sel = any_far & fwd_split; // [fwd] goes to a selector state")
    body.append(f"formula fwd_hides = {g.r_where(rt.hides)}; // some hidden cell stays hidden after the step")
    body.append(f"formula deep = {g.r_cells(np.flatnonzero(rt.deep), wt.free)}; "
                "// some hidden cell has no visible neighbour: a far mover there stays far")
    for j in movers:
        body.append(f"formula ahead{j} = {wt.ahead_vis_expr(j)}; // mover {j}'s cell seen from the cell ahead of R")
    new_cells = g.new_cells
    rim_cells = g.rim_cells
    forced_cells = g.forced_cells

    # --- control: the turn ---
    control = [
        "module control",
        f"  t : [0..{n}] init 0; // whose turn: 0 = R, j = mover j",
        "  [fwd] t=0 & !done & !pending & fwd_ok -> (t'=(sel ? 0 : 1));",
        "  [left] t=0 & !done & !pending -> (t'=1);",
        "  [right] t=0 & !done & !pending -> (t'=1);",
        "  [reveal] pending -> (t'=1);",
    ]
    for j in movers:
        control.append(f"  [move{j}] t={j} & !done -> (t'={(j + 1) % (n + 1)});")
    control += ["  [stay] done -> true;", "endmodule"]

    # --- R: it moves at [fwd], or at [reveal] once p2 has resolved the far movers ---
    robot = ["module robot", *wt.robot_decl()]
    for h in range(4):
        if wt.fwd_expr(h) != "false":
            robot.append(f"  [fwd] !sel & h={h} -> {wt.fwd_update(h)};")
    robot.append("  [fwd] sel -> true;")
    for h in range(4):
        if wt.fwd_expr(h) != "false":
            robot.append(f"  [reveal] h={h} -> {wt.fwd_update(h)};")
    robot.append(f"  [left] true -> {wt.turn_updates()['left']};")
    robot.append(f"  [right] true -> {wt.turn_updates()['right']};")
    robot.append("endmodule")

    mover_lines: list[str] = []
    s = scenario
    grid = world.grid
    r_cell = s.robot.start
    for j in movers:
        mover = s.movers[j - 1]
        mx, my = mover_vars(j)
        k = f"k{j}"
        start_visible = bool(world.visible[[grid.index(r_cell)], [grid.index(mover.start)]][0])
        out = ["", f"module mover{j} // {mover.name}", *wt.mover_decl(j, mover.start if start_visible else (0, 0))]
        out.append(f"  {k} : [0..3] init {VISIBLE if start_visible else FAR}; "
                   "// 0 visible, 1 known but invisible, 2 far, 3 pending")
        out.append("  // R's step ahead without a choice for p2")
        out.append(f"  [fwd] !sel & {k}={VISIBLE} -> {g.lost_update(j)};")
        out.append(f"  [fwd] !sel & {k}={FAR} & fwd_hides -> true;")
        if forced_cells:
            out.append("  // ... where the step reveals the only hidden cell, the far mover is there")
        for c in forced_cells:
            out.append(f"  [fwd] !sel & {k}={FAR} & {new_cells[c]} -> {g.appear(j, c)};")
        out.append("  // ... with a choice: far movers become pending, p2 resolves them")
        out.append(f"  [fwd] sel & {k}={VISIBLE} -> true;")
        out.append(f"  [fwd] sel & {k}={FAR} -> ({k}'={PENDING});")
        out.append(f"  [reveal] {k}={VISIBLE} -> {g.lost_update(j)};")
        out.append(f"  [reveal] {k}={PENDING} & fwd_hides -> ({k}'={FAR});")
        for c, name in new_cells.items():
            out.append(f"  [reveal] {k}={PENDING} & {name} -> {g.appear(j, c)};")
        out += mover_turn(j, grid, rim_cells, g.move_commands)
        out.append("endmodule")
        mover_lines += out

    # the per-cell formulas were collected while writing the commands; they go first
    lines += g.formulas + body + [""] + control + [""] + robot + mover_lines
    lines += ["", 'label "goal" = !pending & at_goal;', 'label "collision" = crash;',
              'label "selector" = pending; // p2 resolves far movers after R\'s step']
    return "\n".join(lines) + "\n"
