"""Gymnasium environments: the world POMDP of a scenario, and the same behind a shield.

`ScenarioEnv` simulates the true world POMDP of docs/semantics.md section 5: R moves
(section 2), then each mover in turn moves by its movement model from its true cell; the
episode ends on goal or collision (section 3: reaching the goal counts even on a mover's
cell, and R's move is judged before any mover moves). R observes its pose and, per mover,
the cell where it sees it or "far" (section 4). `ShieldedEnv` wraps it with a
`symgame.shield.Shield`: a movement the shield does not allow is replaced by the best
allowed one.

Spaces (``W x H`` grid, ``n`` movers)::

    action_space      = Discrete(3)                       # 0 fwd, 1 left, 2 right
                                                          # (compass robot: Discrete(4), 0 N .. 3 W)
    observation_space = Dict(robot=MultiDiscrete([W, H, 4]),       # x, y, heading (0 N .. 3 W; 0 without)
                             movers=MultiDiscrete([W*H + 1] * n))  # y*W + x, or W*H = far

Reward 1 on reaching the goal, else 0. A ``fwd`` into a wall or off the grid leaves R in
place (the game never offers it; ``info["action_mask"]`` marks the enabled movements).
``info`` holds the true positions (``robot``, ``movers``), ``is_success``,
``action_mask`` and ``trace``, the observations (`symgame.controller.Observation`) after
R's move and after each mover's move, which a shield with a history refinement needs.

``render_mode="rgb_array"``: `render` returns the frame of `symgame.viz.frame.draw_frame`
(numpy only, no matplotlib), the picture `symgame render --view` and `simulate --gif`
draw: the true world, R with its heading, the cells R sees from there lightened (section
4, the world's visibility relation) and each mover where it really is.

Registered as ``symgame/Scenario-v0``: ``gymnasium.make("symgame/Scenario-v0",
path_or_scenario="examples/tiny_3x3.sg")`` after ``import symgame.env``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError("symgame.env needs gymnasium: pip install 'symgame[gym]'") from None

from symgame.controller import Observation
from symgame.model import Scenario
from symgame.shield import Shield, ShieldError
from symgame.viz import frame as fr

ENV_ID = "symgame/Scenario-v0"

MAX_CELL_PX = 32
"""Default pixels per cell of the frames (MiniGrid's tile size), fewer on grids of more than 25 rows or columns."""

DENSE_VISIBILITY_CELLS = 4096
"""Up to this many free cells the environment keeps visibility as a dense (F, F) table (16 MB)."""


def _load(path_or_scenario: str | Path | Scenario, constants: Mapping[str, int | str] | None) -> Scenario:
    if isinstance(path_or_scenario, Scenario):
        return path_or_scenario
    import lang

    return lang.load_file(path_or_scenario, constants)


class ScenarioEnv(gymnasium.Env):
    """The world POMDP of a scenario as a Gymnasium environment (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, path_or_scenario: str | Path | Scenario, constants: Mapping[str, int | str] | None = None,
                 max_steps: int = 1000, render_mode: str | None = None, cell_px: int | None = None) -> None:
        from symgame.world import build_world
        from symgame.world.cells import cell_tables

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: expected None or one of {self.metadata['render_modes']}")
        if max_steps < 1:
            raise ValueError(f"max_steps {max_steps}: expected a positive number of steps")
        if cell_px is not None and (isinstance(cell_px, bool) or not isinstance(cell_px, (int, np.integer)) or cell_px < 2):
            raise ValueError(f"cell_px {cell_px!r}: expected a whole number of pixels per cell, at least 2")
        self.scenario = _load(path_or_scenario, constants)
        self.world = build_world(self.scenario)
        self.tables = cell_tables(self.world)
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        W, H, n = self.scenario.width, self.scenario.height, len(self.scenario.movers)
        # a frame stays near 800 pixels wide on large grids (the default of `symgame render`)
        self.cell_px = int(cell_px) if cell_px is not None else min(MAX_CELL_PX, fr.default_cell_px(W, H))
        self.action_space = spaces.Discrete(self.world.robot.n_actions)  # world.robot.actions
        self.observation_space = spaces.Dict({
            "robot": spaces.MultiDiscrete(np.array([W, H, 4], dtype=np.int64)),
            "movers": spaces.MultiDiscrete(np.full(n, W * H + 1, dtype=np.int64)),
        })
        grid = self.world.grid
        self._xy = grid.free_cells.astype(np.int64)
        trans = self.world.mover.transition
        self._m_ptr, self._m_idx, self._m_cdf = trans.indptr, trans.indices, np.zeros(trans.data.size)
        for c in range(grid.n_free):  # cumulative move probabilities per cell, for sampling by searchsorted
            lo, hi = trans.indptr[c], trans.indptr[c + 1]
            self._m_cdf[lo:hi] = np.cumsum(trans.data[lo:hi])
        # a dense visibility table for small worlds: one lookup per step instead of a search
        F = grid.n_free
        self._vis = self.world.visible.toarray().astype(bool) if F <= DENSE_VISIBILITY_CELLS else None
        # per-step look-ups as Python lists: a step touches a handful of scalars
        self._cell_xy = [(int(x), int(y)) for x, y in self._xy]
        self._pos_cell = self.world.robot.cell.tolist()
        self._pos_head = [self.world.robot.heading_name(p) for p in range(self.world.robot.n_positions)]
        self._pos_goal = self.world.robot.goal.tolist()
        self._succ = self.world.robot.succ.tolist()
        self._pos = self.world.robot.initial
        self._cells = np.array(self.world.mover.initial, dtype=np.int64)
        self._steps = 0
        self._done = False

    # --- state and observations ---------------------------------------------------------
    def _rcell(self) -> int:
        return self._pos_cell[self._pos]

    def _view(self) -> int:
        """Return R's view row (its cell, or its pose with fov < 360; docs/semantics.md section 10.3)."""
        return int(self.world.view_of[self._pos])

    def _visible(self) -> np.ndarray:
        if self._vis is not None:
            return self._vis[self._view(), self._cells]
        return self.tables.visible(np.full(self._cells.size, self._view()), self._cells)

    def _obs(self) -> dict[str, np.ndarray]:
        W, H = self.scenario.width, self.scenario.height
        xy = self._xy[self._cells]
        codes = np.where(self._visible(), xy[:, 1] * W + xy[:, 0], W * H)
        x, y = self._xy[self._rcell()]
        return {"robot": np.array([x, y, max(int(self.world.robot.heading[self._pos]), 0)], dtype=np.int64),
                "movers": codes.astype(np.int64)}

    def observation(self, turn: int = 0) -> Observation:
        """Return R's current observation as a `symgame.controller.Observation` (``turn``: whose move is next)."""
        x, y = self._cell_xy[self._rcell()]
        movers = tuple(self._cell_xy[c] if v else "far" for c, v in zip(self._cells.tolist(), self._visible().tolist()))
        return Observation(robot=(x, y, self._pos_head[self._pos]), turn=turn, movers=movers)

    def action_mask(self) -> np.ndarray:
        """Return which of R's actions (``world.robot.actions``) are enabled in its current position."""
        return np.array([s >= 0 for s in self._succ[self._pos]], dtype=np.int8)

    def _info(self, trace: list[Observation], success: bool) -> dict[str, Any]:
        return {"robot": self._cell_xy[self._rcell()] + (self._pos_head[self._pos],),
                "movers": [self._cell_xy[c] for c in self._cells.tolist()],
                "is_success": success, "action_mask": self.action_mask(), "trace": trace}

    def _absorbing(self) -> tuple[bool, bool]:
        rcell = self._rcell()
        return self._pos_goal[self._pos], rcell in self._cells.tolist()

    # --- the Gymnasium interface ----------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode at the scenario's initial state; return ``(observation, info)``."""
        super().reset(seed=seed)
        self._pos = self.world.robot.initial
        self._cells = np.array(self.world.mover.initial, dtype=np.int64)
        self._steps = 0
        self._done = False
        return self._obs(), self._info([self.observation()], False)

    def step(self, action: int):
        """Let R take ``action``, then every mover move; return the Gymnasium 5-tuple."""
        actions = self.world.robot.actions
        if not isinstance(action, (int, np.integer)) or not 0 <= action < len(actions):
            names = ", ".join(f"{i} ({a})" for i, a in enumerate(actions))
            raise ValueError(f"action {action!r}: expected one of {names}")
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        nxt = self._succ[self._pos][int(action)]
        robot = self.world.robot
        if nxt >= 0 and robot.slip_exact != 0 and robot.moving[int(action)] and self.np_random.random() < robot.slip:
            nxt = int(robot.fail[self._pos, int(action)])  # the move slipped (docs/semantics.md 10.2)
        if nxt >= 0:
            self._pos = nxt
        n = self._cells.size
        trace = [self.observation(turn=1 % (n + 1))]
        goal, collision = self._absorbing()
        if not (goal or collision):
            for i in range(n):  # each mover in turn, from its true cell (section 2)
                c = int(self._cells[i])
                table = self.world.move_table(i)
                if table.uniform is None:  # a movement model (docs/semantics.md section 10.1)
                    _, new, prob = table.steps(np.array([c]), np.array([self._rcell()]))
                    k = min(int(np.searchsorted(np.cumsum(prob), self.np_random.random(), side="right")), new.size - 1)
                    self._cells[i] = new[k]
                    trace.append(self.observation(turn=(i + 2) % (n + 1)))
                    goal, collision = self._absorbing()
                    if collision:
                        break
                    continue
                lo, hi = self._m_ptr[c], self._m_ptr[c + 1]
                u = self.np_random.random()
                k = min(int(np.searchsorted(self._m_cdf[lo:hi], u, side="right")), hi - lo - 1)
                self._cells[i] = self._m_idx[lo + k]
                trace.append(self.observation(turn=(i + 2) % (n + 1)))
                goal, collision = self._absorbing()
                if collision:
                    break
        self._steps += 1
        terminated = goal or collision
        truncated = not terminated and self._steps >= self.max_steps
        self._done = terminated or truncated
        return self._obs(), float(goal), terminated, truncated, self._info(trace, goal)

    def render(self) -> np.ndarray | None:
        """Return the current frame, an ``(H * cell_px, W * cell_px, 3)`` uint8 array, with
        ``render_mode="rgb_array"``; else None (module docstring: what it shows)."""
        if self.render_mode != "rgb_array":
            return None
        x, y = self._cell_xy[self._rcell()]
        pose = fr.Pose(x, y, max(int(self.world.robot.heading[self._pos]), 0))
        movers = tuple(self._cell_xy[c] for c in self._cells.tolist())
        return fr.draw_frame(self.world, cell_px=self.cell_px, view=pose, robot=pose, movers=movers,
                             mover_starts=False)


class ShieldedEnv(gymnasium.Wrapper):
    """A `ScenarioEnv` behind a `symgame.shield.Shield`: disallowed movements are replaced.

    ``info["shield"]`` tells, each step, the ``requested`` and the executed ``action``,
    whether it was ``replaced``, the ``allowed`` set it was checked against and whether
    that set was a ``fallback`` (no movement reached the threshold there);
    ``info["action_mask"]`` is the allowed set at the next step. Every agent in this
    environment reaches the goal with probability at least ``shield.guaranteed``.
    """

    def __init__(self, env: ScenarioEnv, shield: Shield) -> None:
        super().__init__(env)
        import lang

        base = env.unwrapped
        if not isinstance(base, ScenarioEnv):
            raise TypeError(f"ShieldedEnv wraps a ScenarioEnv, not {type(base).__name__}")
        if shield.tables.scenario and lang.format_scenario(base.scenario) != shield.tables.scenario:
            raise ShieldError("the shield was built for another scenario than the environment's")
        self.shield = shield
        self._last: Observation | None = None  # R's observation now, as the shield reads it
        self._allowed: frozenset[int] = frozenset()
        self._fallback = False

    @staticmethod
    def from_scenario(path_or_scenario: str | Path | Scenario, threshold: float,
                      constants: Mapping[str, int | str] | None = None, refinement: str | None = None,
                      max_steps: int = 1000, render_mode: str | None = None, rule: str = "route") -> "ShieldedEnv":
        """Return a `ScenarioEnv` of the scenario behind a freshly built shield for ``threshold``."""
        env = ScenarioEnv(path_or_scenario, constants=constants, max_steps=max_steps, render_mode=render_mode)
        shield = Shield.from_scenario(env.scenario, threshold, refinement=refinement, rule=rule)
        return ShieldedEnv(env, shield)

    def _mask(self, obs: Observation) -> np.ndarray:
        # the allowed set of the next step, kept for it: one shield look-up per step
        self._allowed = self.shield.allowed(obs)
        self._fallback = self.shield.fallback
        mask = np.zeros(3, dtype=np.int8)
        mask[sorted(self._allowed)] = 1
        return mask

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the environment and the shield."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.shield.reset()
        self._last = info["trace"][-1]
        info["action_mask"] = self._mask(self._last)
        return obs, info

    def step(self, action: int):
        """Replace ``action`` by the best allowed movement if the shield forbids it, then step."""
        if self._last is None:
            raise RuntimeError("call reset() first")
        allowed, fallback = self._allowed, self._fallback
        chosen = int(action) if int(action) in allowed else self.shield.best(self._last)
        obs, reward, terminated, truncated, info = self.env.step(chosen)
        info["shield"] = {"requested": int(action), "action": chosen, "replaced": chosen != int(action),
                          "allowed": sorted(allowed), "fallback": fallback}
        self._last = info["trace"][-1]
        if not terminated:
            self.shield.update(self._last, chosen, trace=info["trace"])
            info["action_mask"] = self._mask(self._last)
        return obs, reward, terminated, truncated, info


gymnasium.register(id=ENV_ID, entry_point="symgame.env:ScenarioEnv")
