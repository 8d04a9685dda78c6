"""The world pieces shared by every exported PRISM model (docs/semantics.md sections 1-4).

`WorldText` turns a `symgame.world.World` into PRISM text: the goal and collision
predicates, R's forward-step guards per heading, the movers' uniform moves (one command per
neighbourhood shape, not per cell), and the visibility lookups ``vis_j`` (mover ``j``'s cell
seen from R's cell) and ``seen(c)`` (cell ``c`` seen from R's cell). Cell sets are written
compactly by `symgame.export.expr.cells_expr`.

Variables (every format): ``x``, ``y`` R's cell, ``h`` R's heading (N=0, E=1, S=2, W=3,
as `symgame.model.Heading`), ``mx{j}``, ``my{j}`` mover ``j``'s cell (``j`` from 1, in the
scenario's order), ``t`` the turn (0 = R, ``j`` = mover ``j``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from symgame.export.expr import cells_expr, disjoin, lookup_tree
from symgame.model import Heading, Scenario
from symgame.world import World
from symgame.world.graphs import COMPASS_ACTIONS
from symgame.world.grid import HEADING_DELTAS


def mover_vars(j: int) -> tuple[str, str]:
    """Return the PRISM names of mover ``j``'s cell variables (``j`` counts from 1)."""
    return f"mx{j}", f"my{j}"


def exact(num: int, den: int) -> str:
    """Return the exact PRISM probability ``num/den`` (``1`` when it is one)."""
    return str(num) if den == 1 else f"{num}/{den}"


def fraction(k: int) -> str:
    """Return the exact PRISM probability ``1/k``."""
    return "1" if k == 1 else f"1/{k}"


@dataclass(frozen=True, eq=False)
class WorldText:
    """PRISM text fragments of one world, computed on demand."""

    world: World

    @property
    def scenario(self) -> Scenario:
        """Return the scenario of the world."""
        return self.world.scenario

    @property
    def n_movers(self) -> int:
        """Return the number of movers."""
        return len(self.scenario.movers)

    @cached_property
    def free(self) -> np.ndarray:
        """Return the bool ``[y, x]`` mask of free cells."""
        return self.world.grid.index_of >= 0

    @cached_property
    def cameras(self) -> np.ndarray:
        """Return the bool ``[y, x]`` mask of camera cells."""
        mask = np.zeros_like(self.free)
        for cx, cy in self.scenario.cameras:
            mask[cy, cx] = True
        return mask

    def cell_mask(self, indices: np.ndarray) -> np.ndarray:
        """Return the ``[y, x]`` mask of the free cells with the given indices."""
        mask = np.zeros_like(self.free)
        xy = self.world.grid.free_cells[np.asarray(indices, dtype=np.int64)]
        mask[xy[:, 1], xy[:, 0]] = True
        return mask

    def cells(self, mask: np.ndarray, xv: str = "x", yv: str = "y") -> str:
        """Return an expression over ``xv``, ``yv`` true on the free cells of ``mask``."""
        return cells_expr(mask & self.free, self.free, xv, yv)

    # --- declarations -----------------------------------------------------------------

    @property
    def has_heading(self) -> bool:
        """Return whether R's state has a heading variable ``h`` (not a compass robot, section 10.2)."""
        return self.world.robot.has_heading

    @property
    def compass(self) -> bool:
        """Return whether R moves ``N``, ``E``, ``S``, ``W`` (section 10.2); with a field of view it also has ``h``."""
        return self.world.robot.actions == COMPASS_ACTIONS

    @property
    def robot_vars(self) -> tuple[str, ...]:
        """Return R's PRISM variables: ``x``, ``y`` and, with a heading, ``h``."""
        return ("x", "y", "h") if self.has_heading else ("x", "y")

    def action_labels(self) -> tuple[str, ...]:
        """Return the PRISM action label of each of R's actions (``world.robot.actions`` order).

        ``fwd``, ``left``, ``right``; a compass robot's ``N``, ``E``, ``S``, ``W`` become
        ``goN`` .. ``goW`` (one-letter names read like PRISM's own words).
        """
        actions = self.world.robot.actions
        return tuple(f"go{a}" for a in actions) if self.compass else actions

    def slipped(self, update: str, kept: str = "true") -> str:
        """Return the distribution of a moving action with update ``update``: exact ``1-q : update + q : kept``.

        ``kept`` is the update of a slip (``true``: R stays as it is; a compass robot with a
        heading takes the chosen direction, ``(h'=d)``).
        """
        q = self.world.robot.slip_exact
        if q == 0:
            return update
        return f"{1 - q}:{update} + {q}:{kept}"  # str(Fraction): exact rationals, e.g. 3/4

    def robot_decl(self) -> list[str]:
        """Return the declarations of R's variables with their initial values."""
        s = self.scenario
        (sx, sy), h0 = s.robot.start, int(s.robot.heading)
        if s.graph is not None:  # docs/semantics.md section 10.4: x is the node, in declaration order
            return [f"  x : [0..{s.width - 1}] init {sx}; // R's node ({s.graph.name_of(s.robot.start)})",
                    "  y : [0..0] init 0; // always 0 on a graph world"]
        out = [
            f"  x : [0..{s.width - 1}] init {sx}; // R's column",
            f"  y : [0..{s.height - 1}] init {sy}; // R's row (0 = top)",
        ]
        if self.has_heading:
            out.append(f"  h : [0..3] init {h0}; // R's heading: N=0, E=1, S=2, W=3")
        return out

    def mover_decl(self, j: int, init: tuple[int, int] | None = None) -> list[str]:
        """Return the declarations of mover ``j``'s cell (initially its start or ``init``)."""
        s = self.scenario
        mover = s.movers[j - 1]
        ix, iy = init if init is not None else mover.start
        mx, my = mover_vars(j)
        return [
            f"  {mx} : [0..{s.width - 1}] init {ix}; // mover {mover.name}: column",
            f"  {my} : [0..{s.height - 1}] init {iy}; // mover {mover.name}: row",
        ]

    # --- predicates ---------------------------------------------------------------------

    def goal_expr(self) -> str:
        """Return "R's cell is a goal cell" over ``x``, ``y``."""
        mask = np.zeros_like(self.free)
        for gx, gy in self.scenario.robot.goals:
            mask[gy, gx] = True
        return self.cells(mask)

    def fwd_expr(self, heading: int) -> str:
        """Return "the cell ahead of R is free" for R facing ``heading`` (or moving that way), over ``x``, ``y``."""
        ok = np.flatnonzero(self.world.robot.ahead.reshape(-1, 4)[:, heading] >= 0)
        return self.cells(self.cell_mask(ok))

    def graph_steps(self, label: int) -> list[tuple[int, int]]:
        """Return R's edges ``(src, dst)`` (node numbers) labelled ``label`` on a graph world (section 10.4)."""
        succ = self.world.robot.succ[:, label]
        return [(int(a), int(succ[a])) for a in np.flatnonzero(succ >= 0)]

    def fwd_update(self, heading: int) -> str:
        """Return the update of R's cell for one forward step along ``heading``."""
        dx, dy = (int(v) for v in HEADING_DELTAS[heading])
        if dx:
            return f"(x'=x{dx:+d})"
        return f"(y'=y{dy:+d})"

    @staticmethod
    def turn_updates() -> dict[str, str]:
        """Return the updates of R's ``left`` and ``right`` turns (heading -1 / +1 mod 4)."""
        return {"left": "(h'=(h=0?3:h-1))", "right": "(h'=(h=3?0:h+1))"}

    def model_moves(self, j: int, c: int) -> list[tuple[str, list[tuple[str, int]]]]:
        """Return ``(R guard, [(probability, new cell), ...])`` of mover ``j`` (from 1) on cell ``c``.

        Exact rationals from the mover's move table (docs/semantics.md section 10.1); the R
        guard is ``"true"``, or ``x=..&y=..`` per R cell for a ``chase``/``avoid`` mover.
        """
        table = self.world.move_table(j - 1)
        F = self.world.grid.n_free
        r_cells = np.arange(F) if table.robot_dependent else np.zeros(1, dtype=np.int64)
        row, new, num, den = table.exact_steps(np.full(r_cells.size, c, dtype=np.int64), r_cells)
        out = []
        for k, r in enumerate(r_cells):
            sel = row == k
            dist = [(exact(int(a), int(b)), int(n)) for a, b, n in zip(num[sel], den[sel], new[sel])]
            if table.robot_dependent:
                rx, ry = (int(v) for v in self.world.grid.free_cells[r])
                out.append((f"x={rx}&y={ry}", dist))
            else:
                out.append(("true", dist))
        return out

    def mover_moves(self, j: int) -> list[tuple[str, str]]:
        """Return ``(guard, distribution)`` per neighbourhood shape of mover ``j``'s cell.

        The guard says which free 4-neighbours mover ``j``'s cell has; the distribution
        moves it to each with equal probability, or keeps it put when it has none
        (docs/semantics.md section 2). A mover with a movement model (section 10.1) gets one
        command per cell (and per R cell for ``chase``/``avoid``) with exact rationals.
        """
        mx, my = mover_vars(j)
        if self.world.move_table(j - 1).uniform is None or self.world.is_graph:
            # a movement model, or any mover on a graph world (docs/semantics.md 10.4): one
            # command per cell with its exact distribution
            out_m: list[tuple[str, str]] = []
            for c in range(self.world.grid.n_free):
                cx, cy = (int(v) for v in self.world.grid.free_cells[c])
                for rguard, dist in self.model_moves(j, c):
                    guard = f"{mx}={cx}&{my}={cy}" + ("" if rguard == "true" else f"&{rguard}")
                    branches = []
                    for prob, n in dist:
                        nx, ny = (int(v) for v in self.world.grid.free_cells[n])
                        branches.append(f"{prob}:({mx}'={nx})&({my}'={ny})")
                    out_m.append((guard, " + ".join(branches)))
            return out_m
        nb = self.world.mover.moves >= 0  # (F, 4) in heading order N, E, S, W
        shape = nb @ (1 << np.arange(4))
        out: list[tuple[str, str]] = []
        for code in np.unique(shape):
            guard = self.cells(self.cell_mask(np.flatnonzero(shape == code)), mx, my)
            dirs = [h for h in range(4) if code >> h & 1]
            if not dirs:
                out.append((guard, "true"))
                continue
            p = fraction(len(dirs))
            branches = []
            for h in dirs:
                dx, dy = (int(v) for v in HEADING_DELTAS[h])
                upd = f"({mx}'={mx}{dx:+d})" if dx else f"({my}'={my}{dy:+d})"
                branches.append(f"{p}:{upd}")
            out.append((guard, " + ".join(branches)))
        return out

    def camera_expr(self, xv: str, yv: str) -> str:
        """Return "the cell (xv, yv) is a camera cell"."""
        if not self.cameras.any():
            return "false"
        return cells_expr(self.cameras, self.free, xv, yv)

    def _window(self, cx: int, cy: int) -> tuple[int, int, int, int]:
        """Return the view window ``(x0, y0, x1, y1)`` around a cell, clipped to the grid.

        On a graph world (docs/semantics.md section 10.4) visibility has no window: the whole
        strip of nodes.
        """
        s, r = self.scenario, self.scenario.view_range
        if s.graph is not None:
            return 0, 0, s.width - 1, 0
        return max(0, cx - r), max(0, cy - r), min(s.width - 1, cx + r), min(s.height - 1, cy + r)

    def _window_expr(self, p: int, xv: str, yv: str, *, cameras_matter: bool) -> str:
        """Return "cell (xv, yv) is visible from R's free cell ``p``".

        Only the view window of ``p`` is examined. With ``cameras_matter`` false, camera
        cells are don't-care (the caller adds them); obstacles are always don't-care.
        Memoised: the smg asks for the window of every cell ahead of R, once per heading.
        """
        key = ("window", p, xv, yv, cameras_matter)
        if key not in self._memo:
            self._memo[key] = self._window_text(p, xv, yv, cameras_matter=cameras_matter)
        return self._memo[key]

    def _view_cell(self, p: int) -> int:
        """Return R's free cell of view row ``p`` (`World.view_of`: the cell itself with ``fov 360``)."""
        return p // 4 if self.world.heading_view else p

    def _window_text(self, p: int, xv: str, yv: str, *, cameras_matter: bool) -> str:
        """Return `_window_expr` (not memoised); ``p`` is a view row (R's cell with ``fov 360``)."""
        grid = self.world.grid
        px, py = (int(v) for v in grid.free_cells[self._view_cell(p)])
        x0, y0, x1, y1 = self._window(px, py)
        rel = self.world.visible
        row = rel.indices[rel.indptr[p]:rel.indptr[p + 1]]
        want = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=bool)
        xy = grid.free_cells[row]
        inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        want[xy[inside, 1] - y0, xy[inside, 0] - x0] = True
        care = self.free[y0:y1 + 1, x0:x1 + 1]
        if not cameras_matter:
            care = care & ~self.cameras[y0:y1 + 1, x0:x1 + 1]
        text = cells_expr(want & care, care, xv, yv, origin=(x0, y0), grid=(grid.width, grid.height))
        if cameras_matter:
            outside = self.cameras.copy()
            outside[y0:y1 + 1, x0:x1 + 1] = False
            if outside.any():
                text = disjoin(cells_expr(outside, self.free, xv, yv), text)
        return text

    @cached_property
    def _memo(self) -> dict:
        """Return the memo of per-cell expressions and masks (asked for once per heading)."""
        return {}

    def near_cells(self, p: int, want: np.ndarray, care: np.ndarray, xv: str, yv: str) -> str:
        """Return `cells_expr` of ``want``/``care`` (``[y, x]`` masks), examined only in the
        view window of R's view row ``p`` when every wanted cell lies in it (faster)."""
        px, py = (int(v) for v in self.world.grid.free_cells[self._view_cell(p)])
        x0, y0, x1, y1 = self._window(px, py)
        box = np.zeros_like(want)
        box[y0:y1 + 1, x0:x1 + 1] = True
        if (want & ~box).any():
            return cells_expr(want, care, xv, yv)
        return cells_expr(want[y0:y1 + 1, x0:x1 + 1], care[y0:y1 + 1, x0:x1 + 1], xv, yv,
                          origin=(x0, y0), grid=(self.scenario.width, self.scenario.height))

    def local_vis(self, p: int, j: int) -> str:
        """Return "mover ``j``'s cell is visible from R's free cell ``p``" (cameras included)."""
        key = ("vis", p, j)
        if key not in self._memo:
            mx, my = mover_vars(j)
            self._memo[key] = self._window_expr(p, mx, my, cameras_matter=True)
        return self._memo[key]

    def visible_mask(self, p: int) -> np.ndarray:
        """Return the ``[y, x]`` mask of the cells visible from R's free cell ``p``."""
        key = ("mask", p)
        if key not in self._memo:
            rel = self.world.visible
            self._memo[key] = self.cell_mask(rel.indices[rel.indptr[p]:rel.indptr[p + 1]])
        return self._memo[key]

    def vis_expr(self, j: int) -> str:
        """Return "mover ``j``'s cell is visible from R's cell" (docs/semantics.md section 4).

        A lookup on R's cell (`lookup_tree`) of the visible part of its view window, or a
        camera cell; with a field of view below 360 degrees a lookup on R's position
        ``x``, ``y``, ``h`` (docs/semantics.md section 10.3).
        """
        mx, my = mover_vars(j)
        grid = self.world.grid
        table = {}
        if self.world.heading_view:
            for p in range(self.world.n_views):  # output formatting: one expression per R position
                px, py = (int(v) for v in grid.free_cells[p // 4])
                table[(px, py, p % 4)] = self._window_expr(p, mx, my, cameras_matter=False)
            return disjoin(self.camera_expr(mx, my), lookup_tree(table, ("x", "y", "h")))
        for p in range(grid.n_free):  # output formatting: one expression per R cell
            px, py = (int(v) for v in grid.free_cells[p])
            table[(px, py)] = self._window_expr(p, mx, my, cameras_matter=False)
        return disjoin(self.camera_expr(mx, my), lookup_tree(table, ("x", "y")))

    def ahead_vis_expr(self, j: int) -> str:
        """Return "mover ``j``'s cell is visible from the cell ahead of R" (before R's step).

        A lookup on R's position ``x``, ``y``, ``h`` like `vis_expr`, defined where R can step
        forward (elsewhere don't-care), or a camera cell.
        """
        mx, my = mover_vars(j)
        grid = self.world.grid
        table = {}
        ahead = self.world.robot.ahead.reshape(-1, 4)
        for p in range(grid.n_free):  # output formatting: one expression per R position
            px, py = (int(v) for v in grid.free_cells[p])
            for h in range(4):
                q = int(ahead[p, h])
                if q >= 0:
                    table[(px, py, h)] = self._window_expr(q, mx, my, cameras_matter=False)
        if not table:
            return "false"
        return disjoin(self.camera_expr(mx, my), lookup_tree(table, ("x", "y", "h")))

    @cached_property
    def _seen_by(self):
        """Return the transposed visibility relation: ``[cell c, R cell p]``."""
        return self.world.visible.T.tocsr()

    def seen_expr(self, cell: int) -> str:
        """Return "free cell ``cell`` is visible from R's cell", over ``x``, ``y``."""
        cx, cy = self.world.grid.cell(cell)
        if self.cameras[cy, cx]:
            return "true"
        rel = self._seen_by
        row = rel.indices[rel.indptr[cell]:rel.indptr[cell + 1]]
        # without cameras visibility needs L-infinity distance <= r, so R is in c's window
        x0, y0, x1, y1 = self._window(cx, cy)
        mask = self.cell_mask(row)[y0:y1 + 1, x0:x1 + 1]
        free = self.free[y0:y1 + 1, x0:x1 + 1]
        return cells_expr(mask & free, free, "x", "y", origin=(x0, y0), grid=(self.scenario.width, self.scenario.height))

    def collision_expr(self, movers: list[int] | None = None, extra: dict[int, str] | None = None) -> str:
        """Return "R shares its cell with some mover" (optionally only where ``extra[j]`` holds)."""
        terms = []
        for j in movers if movers is not None else range(1, self.n_movers + 1):
            mx, my = mover_vars(j)
            cond = f"{mx}=x&{my}=y"
            if extra and j in extra:
                cond = f"{extra[j]}&{cond}"
            terms.append(f"({cond})")
        return "|".join(terms) if terms else "false"


def header(scenario: Scenario, fmt: str, lines: list[str]) -> list[str]:
    """Return the comment block that opens every exported file."""
    name = " ".join((scenario.name or "(unnamed scenario)").split())  # one comment line
    out = [
        f"// symgame export --format {fmt}: {name}",
        f"// grid {scenario.width}x{scenario.height}, {len(scenario.obstacles)} obstacles, "
        f"view range {scenario.view_range}, {len(scenario.cameras)} cameras, "
        f"movers: {', '.join(m.name for m in scenario.movers)}",
        "// cells (x, y): x = column from the left, y = row from the top; "
        f"headings {', '.join(f'{h.name}={h.value}' for h in Heading)}",
    ]
    out += [f"// {line}" if line else "//" for line in lines]
    return out
