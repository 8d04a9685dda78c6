"""``symgame simulate``: Monte-Carlo runs of a controller in the real world POMDP.

docs/semantics.md sections 2-5 and 8. Each run starts in the scenario's initial state; at
R's turn the controller's action for its memory is applied to R's true position, then each
mover in turn moves to a uniformly drawn free 4-neighbour (section 2; it stays only when it
has none). After every move the controller gets only the observation of section 4 (R's
position, the turn, each mover's cell when visible, else "far") and updates its memory.
A run ends with success when R's cell is a goal cell (also when a mover is there, section
3), with a collision when a mover shares R's cell, and with a time-out after
``max_steps`` moves of R. A movement that is not enabled (a forward step into a wall or
off the grid) leaves R where it is and is counted as a blocked move; controllers
synthesised by symgame never do that.

All runs advance together, one turn at a time, as numpy arrays over the runs still going
(no per-run Python loop), so 100,000 runs of SC1 10 x 10 take seconds.

The success rate gets a Clopper-Pearson interval (`clopper_pearson`, exact binomial, via
``scipy.stats.beta``) and is compared with the controller's lifted value, its exact safety
(section 8). Within ``max_steps`` a run may time out that would still have succeeded later,
so the check uses the interval from "successes" to "successes or time-outs".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from symgame.controller import ControllerError, ControllerTables
from symgame.errors import UnsupportedError
from symgame.world import World
from symgame.world.cells import CellTables

RUNNING, SUCCESS, COLLISION, TIMEOUT = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class CompiledController:
    """A controller's tables as sorted arrays, for looking up many runs at once."""

    obs_keys: np.ndarray
    """Sorted observation keys (`symgame.explicit.controllers.observation_keys`)."""
    obs_ids: np.ndarray
    """``obs_ids[i]``: the controller's index of the observation with key ``obs_keys[i]``."""
    update_keys: np.ndarray
    """Sorted ``memory * n_obs + observation``."""
    update_values: np.ndarray
    action: np.ndarray
    """Movement index per memory state, -1 where the controller has none."""
    n_obs: int
    initial_memory: int
    initial_observation: int


def compile_controller(world: World, ctrl: ControllerTables) -> CompiledController:
    """Return ``ctrl``'s tables as sorted arrays over ``world``'s observation keys."""
    from symgame.explicit.controllers import _key_of_observation
    from symgame.world import WorldError

    try:
        keys = np.array([_key_of_observation(world, o) for o in ctrl.observations], dtype=np.int64)
    except (WorldError, KeyError, ValueError, IndexError, TypeError) as err:
        raise ControllerError(f"the controller's observations do not fit this scenario: {err}") from None
    order = np.argsort(keys, kind="stable")
    n_obs = len(ctrl.observations)
    u_keys = np.array([m * n_obs + o for (m, o) in ctrl.update], dtype=np.int64)
    u_vals = np.array(list(ctrl.update.values()), dtype=np.int64)
    u_order = np.argsort(u_keys, kind="stable")
    action = np.full(max(ctrl.memory_size, 1), -1, dtype=np.int64)
    for m, a in ctrl.action.items():  # one entry per memory state: reading the file
        action[m] = a
    return CompiledController(keys[order], order.astype(np.int64), u_keys[u_order], u_vals[u_order], action,
                              n_obs, ctrl.initial_memory, ctrl.initial_observation)


def _lookup(sorted_keys: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Return the position of every ``query`` key in ``sorted_keys``, -1 where absent."""
    if sorted_keys.size == 0:
        return np.full(query.shape, -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(sorted_keys, query), sorted_keys.size - 1)
    return np.where(sorted_keys[pos] == query, pos, -1)


@dataclass
class Trace:
    """One run, turn by turn: R's position, the movers' cells and the controller's memory."""

    positions: list[int] = field(default_factory=list)
    cells: list[np.ndarray] = field(default_factory=list)
    memory: list[int] = field(default_factory=list)
    turn: list[int] = field(default_factory=list)
    outcome: int = RUNNING

    @property
    def reached_goal(self) -> bool:
        """Return whether the run ended at the goal (`SUCCESS`)."""
        return self.outcome == SUCCESS

    @property
    def collided(self) -> bool:
        """Return whether the run ended in a collision (`COLLISION`)."""
        return self.outcome == COLLISION


@dataclass
class Simulation:
    """The outcome of every run: code (`SUCCESS`, `COLLISION`, `TIMEOUT`) and R's moves."""

    outcome: np.ndarray
    steps: np.ndarray
    blocked_moves: int
    seconds: float
    trace: Trace | None = None

    @property
    def runs(self) -> int:
        """Return the number of runs."""
        return int(self.outcome.size)

    def count(self, code: int) -> int:
        """Return the number of runs that ended with ``code``."""
        return int(np.count_nonzero(self.outcome == code))


def simulate(world: World, tables: CellTables, ctrl: ControllerTables, runs: int, seed: int,
             max_steps: int, trace_run: int | None = None) -> Simulation:
    """Run ``ctrl`` ``runs`` times in ``world``'s POMDP with random generator seed ``seed``.

    The same seed (and the same number of runs) gives the same runs. ``trace_run``: record
    that run turn by turn (for an animation).
    """
    from symgame.explicit.controllers import observation_keys

    start = time.perf_counter()
    cc = compile_controller(world, ctrl)
    rng = np.random.default_rng(seed)
    n = len(world.mover.initial)
    nbr = world.mover.moves  # the VCs' move table
    succ, rcell_of, goal_of = world.robot.succ, world.robot.cell, world.robot.goal

    outcome = np.zeros(runs, dtype=np.int8)
    steps = np.zeros(runs, dtype=np.int64)
    p = np.full(runs, world.robot.initial, dtype=np.int64)
    cells = np.tile(np.array(world.mover.initial, dtype=np.int64), (runs, 1))
    mem = np.full(runs, cc.initial_memory, dtype=np.int64)
    alive = np.arange(runs, dtype=np.int64)  # the runs still going
    blocked = 0
    trace = Trace() if trace_run is not None else None

    def observe(idx: np.ndarray, t: int) -> np.ndarray:
        keys = observation_keys(world, tables, p[idx], np.full(idx.size, t, np.int64), cells[idx])
        pos = _lookup(cc.obs_keys, keys)
        if np.any(pos < 0):
            raise ControllerError(f"the controller has no entry for an observation met in {int((pos < 0).sum())} "
                                  f"run(s) (it was made for another scenario?)")
        return cc.obs_ids[pos]

    def update(idx: np.ndarray, t: int) -> None:
        o = observe(idx, t)
        pos = _lookup(cc.update_keys, mem[idx] * cc.n_obs + o)
        if np.any(pos < 0):
            raise ControllerError(f"the controller has no memory update for {int((pos < 0).sum())} "
                                  f"(memory, observation) pair(s) met in the runs")
        mem[idx] = cc.update_values[pos]

    def record(t: int) -> None:
        if trace is not None and outcome[trace_run] == RUNNING:
            trace.positions.append(int(p[trace_run]))
            trace.cells.append(cells[trace_run].copy())
            trace.memory.append(int(mem[trace_run]))
            trace.turn.append(t)

    def finish(t: int) -> None:
        nonlocal alive
        rc = rcell_of[p[alive]]
        goal = goal_of[p[alive]]
        hit = np.any(cells[alive] == rc[:, None], axis=1)
        outcome[alive[goal]] = SUCCESS  # a goal state counts as success even with a mover on it
        outcome[alive[~goal & hit]] = COLLISION
        if trace is not None and outcome[trace_run] != RUNNING and trace.outcome == RUNNING:
            trace.positions.append(int(p[trace_run]))
            trace.cells.append(cells[trace_run].copy())
            trace.memory.append(int(mem[trace_run]))
            trace.turn.append(t)
            trace.outcome = int(outcome[trace_run])
        alive = alive[outcome[alive] == RUNNING]

    if observe(np.array([0]), 0)[0] != cc.initial_observation:
        raise ControllerError("the controller's initial observation is not this scenario's initial observation")
    finish(0)
    record(0)
    for _ in range(max_steps):
        if alive.size == 0:
            break
        a = cc.action[mem[alive]]
        if np.any(a < 0):
            raise ControllerError("the controller has no action for a memory state met at R's turn")
        nxt = succ[p[alive], a]
        if world.robot.slip_exact != 0:
            # a moving action slips with probability q (docs/semantics.md section 10.2); no
            # draw without slip, so runs without slip stay those of the same seed before
            slipped = world.robot.moving[a] & (rng.random(alive.size) < world.robot.slip)
            nxt = np.where(slipped & (nxt >= 0), world.robot.fail[p[alive], a], nxt)
        stuck = nxt < 0
        blocked += int(stuck.sum())
        p[alive] = np.where(stuck, p[alive], nxt)  # a disabled movement leaves R in place
        steps[alive] += 1
        t = 1 % (n + 1)
        finish(t)
        update(alive, t)
        record(t)
        for j in range(n):
            if alive.size == 0:
                break
            table = world.move_table(j)
            if table.uniform is None:  # a movement model (docs/semantics.md section 10.1)
                cells[alive, j] = _sample_moves(table, cells[alive, j], rcell_of[p[alive]], rng)
                t = (j + 2) % (n + 1)
                finish(t)
                update(alive, t)
                record(t)
                continue
            nb = nbr[cells[alive, j]]  # (runs, 4): free neighbours, -1 elsewhere
            ok = nb >= 0
            deg = ok.sum(axis=1)
            pick = np.floor(rng.random(alive.size) * deg).astype(np.int64)  # uniform among the deg neighbours
            col = np.argmax(np.cumsum(ok, axis=1) > pick[:, None], axis=1)
            new = nb[np.arange(alive.size), col]
            cells[alive, j] = np.where(deg > 0, new, cells[alive, j])  # no free neighbour: it stays
            t = (j + 2) % (n + 1)
            finish(t)
            update(alive, t)
            record(t)
    outcome[alive] = TIMEOUT
    if trace is not None and trace.outcome == RUNNING:
        trace.outcome = TIMEOUT
    return Simulation(outcome.astype(np.int64), steps, blocked, time.perf_counter() - start, trace)


def clopper_pearson(successes: int, runs: int, level: float = 0.95) -> tuple[float, float]:
    """Return the exact (Clopper-Pearson) ``level`` interval of a binomial success probability.

    ``[B(a/2; k, n-k+1), B(1-a/2; k+1, n-k)]`` with ``B`` the beta quantile, ``a = 1 - level``;
    0 and 1 at the ends.
    """
    from scipy.stats import beta

    if runs <= 0:
        return (0.0, 1.0)
    alpha = 1.0 - level
    k = successes
    low = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, runs - k + 1))
    high = 1.0 if k == runs else float(beta.ppf(1 - alpha / 2, k + 1, runs - k))
    return (low, high)


def consistency(sim: Simulation, lifted: float | None, level: float) -> tuple[bool | None, tuple[float, float]]:
    """Return whether ``lifted`` fits the runs at ``level``, and the interval it is checked against.

    The interval runs from the lower end for "successes" to the upper end for "successes
    or time-outs" (a timed-out run may still have succeeded).
    """
    s, t = sim.count(SUCCESS), sim.count(TIMEOUT)
    low = clopper_pearson(s, sim.runs, level)[0]
    high = clopper_pearson(s + t, sim.runs, level)[1]
    if lifted is None:
        return None, (low, high)
    return bool(low <= lifted <= high), (low, high)


def add_parser(sub) -> None:
    """Register ``symgame simulate`` on the CLI's subparsers."""
    from symgame.cli import _add_scenario_args, add_engine_arg, add_precision_args
    from symgame.model import Refinement

    p = sub.add_parser("simulate", help="Monte-Carlo runs of the synthesised (or a given) controller in the POMDP",
                       description="Run the controller synthesised for the scenario (with --engine), or the one "
                                   "given with --controller, in the real world POMDP: true mover positions drawn "
                                   "from the movement model, the controller sees only its observations. Reports "
                                   "successes, collisions, time-outs, mean steps to the goal and the success rate "
                                   "with a Clopper-Pearson interval, and warns when that interval does not contain "
                                   "the controller's lifted value (its exact safety).")
    _add_scenario_args(p)
    p.add_argument("--runs", type=int, default=10_000, help="number of runs (default 10,000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0); the same seed gives the same runs")
    p.add_argument("--controller", default=None, metavar="C.json",
                   help="a controller file (symgame-controller/1) instead of synthesising one")
    p.add_argument("--max-steps", type=int, default=None,
                   help="R's moves before a run times out (default: 20 per free cell, at least 1000)")
    p.add_argument("--level", type=float, default=0.95, help="confidence level of the interval (default 0.95)")
    p.add_argument("--refine", choices=[r.value for r in Refinement], default=None,
                   help="refinement of the game the controller is synthesised from (default: the scenario's, "
                        "else one-step)")
    p.add_argument("--cap", type=int, default=None, help="multi-step history cap")
    add_engine_arg(p)
    add_precision_args(p)
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--gif", default=None, metavar="OUT.gif", help="write an animation of one run (needs the viz extra)")
    p.add_argument("--frames-of", type=int, default=0, metavar="RUN", help="the run to animate (default 0)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def run(args: argparse.Namespace) -> int:
    """Run ``symgame simulate``."""
    import lang
    from symgame.cli import _load
    from symgame.world import build_world
    from symgame.world.cells import cell_tables

    if args.runs < 1:
        raise UnsupportedError(f"--runs {args.runs}: expected at least 1 run")
    if args.gif:
        from symgame.files import check_output

        check_output(args.gif, [args.file])  # before the runs, as every command that writes
    if not 0 < args.level < 1:
        raise UnsupportedError(f"--level {args.level}: expected a confidence level strictly between 0 and 1")
    if args.gif is not None:
        if not args.gif.lower().endswith(".gif"):
            raise UnsupportedError(f"--gif {args.gif}: expected a file name ending in .gif")
        if not 0 <= args.frames_of < args.runs:
            raise UnsupportedError(f"--frames-of {args.frames_of}: expected a run number 0 .. {args.runs - 1}")
        from symgame.viz import require

        require("PIL.Image")
    scenario = _load(args)
    max_steps = args.max_steps if args.max_steps is not None else max(1000, 20 * scenario.free_cell_count)
    if max_steps < 1:
        raise UnsupportedError(f"--max-steps {max_steps}: expected at least 1")
    if args.controller:
        from symgame.controller import Controller

        ctrl = Controller.load(args.controller).tables
        world = build_world(scenario)
        tables = cell_tables(world)
        source = f"controller {args.controller} ({ctrl.refinement or 'refinement not recorded'})"
        lifted = ctrl.lifted_value if ctrl.scenario == lang.format_scenario(scenario) else None
        if lifted is None:
            from symgame.explicit.controllers import evaluate_controller

            try:
                lifted = evaluate_controller(world, tables, ctrl)
            except ControllerError:
                lifted = None  # e.g. it takes disabled movements: no exact value to compare with
        game_value = ctrl.game_value
    else:
        world, ctrl, lifted, game_value, engine = _synthesise(args, scenario)
        tables = cell_tables(world)
        source = f"synthesised, {ctrl.refinement} refinement, {engine} engine"
    sim = simulate(world, tables, ctrl, args.runs, args.seed, max_steps,
                   trace_run=args.frames_of if args.gif else None)
    doc = summary(sim, lifted, args.level)
    doc.update({"seed": args.seed, "max_steps": max_steps, "controller": source, "game_value": game_value})
    if args.gif:
        from symgame.viz.animate import write_gif

        frames = write_gif(args.gif, world, tables, sim.trace)
        doc["gif"] = {"path": args.gif, "run": args.frames_of, "frames": frames}
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        print(format_summary(doc))
    if doc["consistent"] is False:
        lo, hi = doc["check_interval"]
        print(f"symgame: warning: the lifted value {lifted:.6f} lies outside the {100 * args.level:g} % interval "
              f"[{lo:.6f}, {hi:.6f}] of the simulated success rate {doc['success_rate']:.6f} "
              f"({args.runs} runs; by chance this happens with probability up to {1 - args.level:g})",
              file=sys.stderr)
    return 0


def _synthesise(args: argparse.Namespace, scenario):
    """Return the world, the controller tables, lifted value, game value and engine name of a solve.

    Any engine (``--engine``): the controller comes through the `symgame.strategy.Strategy`
    protocol of the solve's strategy.
    """
    from symgame.cli import _options, _solve
    from symgame.results import SolveOptions

    base = _options(args, scenario)
    options = SolveOptions(refinement=base.refinement, history_cap=base.history_cap, lift=True, mdp=False,
                           naive=False, precision=base.precision)
    result = _solve(args, scenario, options)
    tables = result.strategy.controller()
    tables.refinement = result.refinement.value
    tables.game_value = result.game.value
    tables.lifted_value = result.lifted.value
    return result.strategy.world, tables, result.lifted.value, result.game.value, result.engine


def summary(sim: Simulation, lifted: float | None, level: float) -> dict:
    """Return the machine-readable results of a simulation."""
    s = sim.count(SUCCESS)
    ok, check = consistency(sim, lifted, level)
    reached = sim.steps[sim.outcome == SUCCESS]
    return {
        "runs": sim.runs, "successes": s, "collisions": sim.count(COLLISION), "timeouts": sim.count(TIMEOUT),
        "blocked_moves": sim.blocked_moves,
        "success_rate": s / sim.runs, "ci95": list(clopper_pearson(s, sim.runs, 0.95)),
        "level": level, "ci": list(clopper_pearson(s, sim.runs, level)),
        "lifted_value": lifted, "consistent": ok, "check_interval": list(check),
        "mean_steps": float(reached.mean()) if reached.size else None,
        "seconds": sim.seconds,
    }


def format_summary(doc: dict) -> str:
    """Return the text report of `summary`'s document."""
    runs = doc["runs"]
    ci = doc["ci"]
    lines = [f"controller: {doc['controller']}",
             f"runs: {runs:,} (seed {doc['seed']}, at most {doc['max_steps']:,} moves of R each), {doc['seconds']:.2f} s",
             f"  successes   {doc['successes']:>10,}  ({100 * doc['successes'] / runs:.2f} %)",
             f"  collisions  {doc['collisions']:>10,}  ({100 * doc['collisions'] / runs:.2f} %)",
             f"  time-outs   {doc['timeouts']:>10,}  ({100 * doc['timeouts'] / runs:.2f} %)"]
    if doc["blocked_moves"]:
        lines.append(f"  blocked moves (movement not enabled, R stayed): {doc['blocked_moves']:,}")
    ms = doc["mean_steps"]
    lines.append(f"mean moves of R to the goal: {'-' if ms is None else f'{ms:.2f}'}")
    lines.append(f"success rate {doc['success_rate']:.6f}, {100 * doc['level']:g} % Clopper-Pearson interval "
                 f"[{ci[0]:.6f}, {ci[1]:.6f}]")
    if doc["lifted_value"] is None:
        lines.append("lifted value: not available (no exact value to compare with)")
    else:
        verdict = "consistent with" if doc["consistent"] else "NOT consistent with"
        lines.append(f"{verdict} the lifted value {doc['lifted_value']:.6f} (exact safety of the controller)")
    if doc.get("gif"):
        lines.append(f"wrote {doc['gif']['path']}: run {doc['gif']['run']}, {doc['gif']['frames']} frames")
    return "\n".join(lines)


def _sample_moves(table, cells: np.ndarray, rcells: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Return one sampled move of a mover model from each of ``cells`` (R on ``rcells``), by its table."""
    row, new, prob = table.steps(cells, rcells)
    n = cells.size
    first = np.searchsorted(row, np.arange(n))
    cum = np.cumsum(prob)
    local = cum - (cum[first] - prob[first])[row]
    u = rng.random(n)
    count = np.bincount(row, weights=(local <= u[row]), minlength=n).astype(np.int64)
    size = np.bincount(row, minlength=n)
    return new[first + np.minimum(count, size - 1)]
