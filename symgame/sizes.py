"""Cheap size estimates of a checked scenario, and the limits that refuse what cannot fit.

Every estimate is an analytic upper bound computed from the `Scenario` alone, before
anything per cell or per state is allocated, so that a scenario too large for this machine
is refused in milliseconds with a message that gives the estimate and what to change
(exit status 2), instead of exhausting memory after minutes. The world is that of
docs/semantics.md sections 1-4: R on a free cell with one of 4 headings, each of the ``m``
movers on a free cell, and whose turn it is (R or one of the movers). The limits are
documented in docs/limits.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from symgame.errors import ModelTooLarge
from symgame.model import Scenario

MAX_VISIBLE_PAIRS = 20_000_000
"""Largest bound on visible (R cell, mover cell) pairs for building the world (about 1 GB).

Building the visibility relation costs about 50 bytes per bounded pair (measured on SC1:
1000 x 1000 with view 3, 4.9e7 pairs, needed 2.9 GB).
"""

EXPLICIT_MAX_WORLD_STATES = 1_200_000_000
"""Largest world-state bound the explicit engine accepts (SC1 at about 110 x 110, one mover).

The explicit engine enumerates world states (fully observable MDP, lifted chain, controller
evaluation); at this bound SC1 already needs over 10 GB.
"""

SYMBOLIC_MAX_WORLD_STATES = 2**62
"""Largest world-state bound the symbolic and hybrid engines accept (their 62-bit state keys)."""


@dataclass(frozen=True)
class SizeEstimate:
    """Upper bounds on the sizes a scenario's world leads to."""

    free_cells: int
    view_range: int
    """The view range that matters: at most the grid's largest distance."""
    visible_pairs: int
    """Bound on pairs (R's cell, a mover's cell) with the mover visible: F * min(F, (2r+1)^2)."""
    world_states: int
    """Bound on world states: F (R's cell) * 4 (heading) * F^m (movers) * (m + 1) (turn)."""


def estimate(scenario: Scenario) -> SizeEstimate:
    """Return the size bounds of ``scenario`` (integer arithmetic only, no allocation)."""
    free = scenario.free_cell_count
    r = min(scenario.view_range, max(scenario.width, scenario.height) - 1)
    m = len(scenario.movers)
    return SizeEstimate(
        free_cells=free,
        view_range=r,
        visible_pairs=free * min(free, (2 * r + 1) ** 2),
        world_states=free * 4 * free**m * (m + 1),
    )


def check_world(scenario: Scenario) -> SizeEstimate:
    """Return the estimate; raise `ModelTooLarge` if building the world would not fit."""
    est = estimate(scenario)
    if est.visible_pairs > MAX_VISIBLE_PAIRS:
        raise ModelTooLarge(
            f"{est.free_cells:,} free cells with view range {est.view_range} give up to "
            f"{est.visible_pairs:,} visible cell pairs, more than the limit of {MAX_VISIBLE_PAIRS:,}; "
            f"use a smaller grid or a shorter view range")
    return est


def check_engine(scenario: Scenario, engine: str) -> SizeEstimate:
    """Return the estimate; raise `ModelTooLarge` if the world is too large for ``engine``.

    ``engine`` is an engine name (``explicit``, ``symbolic``, ``hybrid``).
    """
    est = check_world(scenario)
    limit = EXPLICIT_MAX_WORLD_STATES if engine == "explicit" else SYMBOLIC_MAX_WORLD_STATES
    if est.world_states > limit:
        movers = len(scenario.movers)
        hint = "fewer movers or a smaller grid"
        if engine == "explicit" and est.world_states <= SYMBOLIC_MAX_WORLD_STATES:
            hint += ", or --engine hybrid"
        raise ModelTooLarge(
            f"{est.free_cells:,} free cells and {movers} mover{'s' if movers != 1 else ''} give up to "
            f"{est.world_states:.3g} world states, more than the {engine} engine's limit of "
            f"{limit:.3g}; use {hint}")
    return est


def explicit_fits(scenario: Scenario) -> bool:
    """Return whether the world-state bound is within the explicit engine's limit."""
    return estimate(scenario).world_states <= EXPLICIT_MAX_WORLD_STATES


# ---------------------------------------------------------------------------------------
# Memory: an estimate of the states each model has and of the peak memory of a solve,
# compared against --max-memory before anything is built.

GIB = 1024**3

BYTES_PER_GAME_STATE = 280
"""Peak bytes per abstract-game state of the explicit engine while it builds and solves the game.

Measured on SC1 100 x 100 (one-step, `bench/phases.py --no-lift`, docs/performance.md):
2,998 MB at the peak of 'solve game' for 11,956,896 states (251 bytes over the base; build
game 2,218 MB). Before the narrow exploration of 2026-12-18: 4,107 MB (343 bytes).
"""

BYTES_KEPT_PER_GAME_STATE = 130
"""Bytes per game state that stay allocated once the game is solved (its solution, the strategy).

Measured on SC1 100 x 100: 1,355-1,421 MB resident at the end of 'solve game' (106 bytes per
state over the base; 168 before the int32 game matrix of 2026-12-18).
"""

BYTES_STRATEGY_PER_GAME_STATE = 16
"""Bytes per game state the explicit engine keeps once its strategy is read off (the blocks' keys and actions).

The strategy keeps the game's blocks, not its matrices (`symgame.explicit.engine.without_matrices`),
and the pipeline drops the game before the lifted chain is built: 16 bytes per block (a third
of the game's states) would be 6 per game state; 16 leaves room for the world's tables.
"""

BYTES_PER_CHAIN_STATE = 140
"""Extra peak bytes per state of a Markov chain (lifted chain, naive chain) with float64 probabilities.

Measured on SC1 100 x 100 before the coded chains: the lifted chain's phases rose from 2.0 GB
to a 7.7 GB peak for 42,114,362 states (136 bytes). Used for the hybrid engine, whose chains
are converted with float64 probabilities (and then multiplied by `HYBRID_FACTOR`). Chains and
the MDP are counted as if all stayed allocated together after the game (an over-estimate:
each is built after the previous one is solved).
"""

BYTES_PER_CODED_CHAIN_STATE = 70
"""Extra peak bytes per state of a chain built and solved by the explicit engine (`CodedChain`).

Its probabilities stay ``uint16`` codes and its construction frees the keys block by block
(docs/performance.md, 2026-12-18 "The lifted chain at 100 x 100"). Measured on SC1 80 x 80
(17,819,079 lifted states, the strategy loaded): 1,104 MB over the process at the peak of
the build, 1,133 MB at the peak of the solve (62 and 64 bytes per state); SC1 100 x 100
end to end: the lifted phases peak at 2,941 MB against 5,645 MB before.
"""

BYTES_PER_MDP_STATE = 500
"""Extra peak bytes per reachable state of the fully observable world MDP (explicit engine).

Measured on SC1 (one-step, no naive chain, peak resident set with and without the lifted
chain): 30 x 30, 3,237,239 MDP states, 419 MB -> 1,760 MB (414 bytes per state); 20 x 20,
638,759 states, 215 MB -> 429 MB (335 bytes). 500 leaves a margin over the larger figure.
"""

BYTES_PER_SPARSE_ENTRY = 24
"""Hybrid engine: peak bytes per sparse transition entry of a converted model while it is solved.

The CSR matrix stores 12 (an int32 column and a float64 probability); the rest is the
solvers' room (a transposed copy for the attractor, per-row temporaries). Calibrated on SC1
(docs/performance.md, 2026-12-18).
"""

BYTES_PER_SPARSE_ROW = 8
"""Hybrid engine: bytes per CSR row (its int32 row pointer, a choice label)."""

BYTES_PER_SPARSE_STATE = 80
"""Hybrid engine: bytes per state of a converted model (its int64 key, row start, value vectors, masks)."""

BYTES_PER_CHUNK_ENTRY = 120
"""Hybrid engine: working bytes per entry of the chunk being listed (keys, indices, sort orders)."""


def resident_memory() -> int:
    """Return this process's resident set size in bytes (``/proc/self/statm``; 0 where unknown)."""
    import os

    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        return 0


HYBRID_FACTOR = 0.7
"""The hybrid engine's peak estimate as a fraction of the explicit engine's, over the base.

Since its chunked conversion (2026-12-18, docs/performance.md) the hybrid engine measured on
SC1 (one-step, ``--no-mdp --no-naive``): 50 x 50 834 MB against an explicit estimate of
1.4 GB, 100 x 100 5.1 GB against 9.6 GB (0.56-0.6); 0.7 leaves a margin. (Before, with the
whole listing: 1.5.) Its exact-count check before each conversion (`symgame.symbolic.hybrid`)
is the second line of defence.
"""

BASE_BYTES = 150 * 1024**2
"""The interpreter, numpy/scipy and the scenario (measured: about 100 MB at 10 x 10)."""

BYTES_PER_VISIBLE_PAIR = 50
"""The world's visibility relation and cell tables, per bounded visible pair (see `MAX_VISIBLE_PAIRS`)."""

LIFTED_POSE_EXPONENT = 1.7
"""The lifted chain visits about ``side ** 1.7`` poses of R (SC1: 62 at 10 x 10, 273 at 30 x 30, 2,100 at 100 x 100).

The strategy confines R to the poses it uses; the movers are anywhere. Measured on SC1
(one-step): 12,352 / 22,367 / 492,389 / 42,114,362 lifted states at 10 / 12 / 30 / 100, i.e.
that many poses times F cells times 2 turns. The estimate takes ``side ** 1.7 + 4 side``
poses: 39 % above the 100 x 100 figure, 49 % above the 12 x 12 one.
"""


@dataclass(frozen=True)
class MemoryEstimate:
    """Estimated states of each model a solve builds and the peak memory of the whole solve.

    The state counts are estimates from the scenario alone (analytic bounds on the blocks
    per pose of R, calibrated on SC1; see docs/limits.md), not exact counts: they err on
    the high side for the grids measured, but a model can be smaller or, for refinements with
    long histories, larger.
    """

    engine: str
    game_states: int
    """Player-1 plus Player-2 states of the abstract game."""
    lifted_states: int
    """States of the lifted chain (0 when it is not built)."""
    mdp_states: int
    """States of the fully observable world MDP (0 when it is not built)."""
    naive_states: int
    """States of the naive baseline's chain (0 when it is not evaluated)."""
    peak_bytes: int
    """Estimated peak resident memory of the solve, in bytes."""

    def describe(self) -> str:
        """Return one line with the estimate, e.g. for the progress output."""
        parts = [f"game ~{self.game_states:,} states"]
        if self.lifted_states:
            parts.append(f"lifted chain ~{self.lifted_states:,}")
        if self.mdp_states:
            parts.append(f"MDP ~{self.mdp_states:,}")
        if self.naive_states:
            parts.append(f"naive chain ~{self.naive_states:,}")
        return f"{', '.join(parts)}; peak memory ~{format_bytes(self.peak_bytes)} ({self.engine} engine)"


def format_bytes(n: int | float) -> str:
    """Return ``n`` bytes in MB below 1 GiB, else in GB (binary units, as ``free`` prints them)."""
    return f"{n / 1024**2:,.0f} MB" if n < GIB else f"{n / GIB:,.1f} GB"


def parse_memory(text: str) -> int:
    """Return the number of bytes in ``text``: ``4G``, ``512M``, ``2.5GB``, ``1e9`` (bytes) or ``50%``.

    A percentage is of the memory available (`available_memory`). ``ValueError`` names the
    expected forms otherwise.
    """
    s = text.strip().upper().removesuffix("B").removesuffix("I")
    units = {"K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}
    try:
        if s.endswith("%"):
            value = float(s[:-1]) / 100 * available_memory()
        elif s and s[-1] in units:
            value = float(s[:-1]) * units[s[-1]]
        else:
            value = float(s)
    except ValueError:
        value = float("nan")
    if not (value == value and 0 < value < 2**63):
        raise ValueError(f"--max-memory {text}: expected a positive size such as 4G, 512M or 50%")
    return int(value)


def _read_int(path: str) -> int | None:
    """Return the integer in the file at ``path``, or None if it is missing, 'max' or unreadable."""
    try:
        with open(path) as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def available_memory() -> int:
    """Return the bytes of memory this process can still use: the OS's and the cgroup's limits.

    The smallest of the kernel's ``MemAvailable`` (/proc/meminfo) and the room left under
    the cgroup's limit (v2 ``memory.max - memory.current``, v1 ``memory.limit_in_bytes -
    memory.usage_in_bytes``). Without /proc (not Linux) the physical memory from ``sysconf``.
    """
    import os

    candidates: list[int] = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    candidates.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        limit, usage = _read_int(limit_file), _read_int(usage_file)
        if limit is not None and limit < 2**60:
            candidates.append(max(limit - (usage or 0), 0))
    if not candidates:
        try:
            candidates.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (ValueError, OSError, AttributeError):
            candidates.append(4 * GIB)
    return min(candidates)


DEFAULT_MEMORY_FRACTION = 0.8
"""``--max-memory`` defaults to this fraction of `available_memory`."""


def default_max_memory() -> int:
    """Return the default ``--max-memory``: 80 % of the memory available to this process."""
    return int(DEFAULT_MEMORY_FRACTION * available_memory())


def far_statuses(scenario: Scenario, refinement: str, history_cap: int | None, view: int) -> int:
    """Return a bound (an estimate for regions and components) on a far mover's statuses per pose of R.

    ``none``/``one-step``: 1 (plain far). ``multi-step`` (docs/semantics.md 7.3): a last cell
    ``l`` and a count ``1 <= m < cap``; R moved at most ``m`` times since it saw ``l``, so ``l``
    lies within ``view + 1 + m`` of R: at most ``sum_m min(F, (2 (view + m) + 3)^2)`` plus
    plain far. ``regions``: the subsets of the k regions, at most ``2^k`` (capped at F).
    ``components``: estimated as 8 (a hidden area rarely splits into more than 3 components).
    """
    free = scenario.free_cell_count
    if refinement in ("none", "one-step"):
        return 1
    if refinement == "multi-step":
        diameter = scenario.width + scenario.height  # bounds the diameter of the mover graph
        cap = min(history_cap or diameter, diameter + 1, free)
        return 1 + sum(min(free, (2 * (view + m) + 3) ** 2) for m in range(1, cap))
    if refinement == "regions":
        return 1 + min(2 ** min(len(scenario.regions) + 1, 62), free)
    return 8


def estimate_memory(scenario: Scenario, engine: str, *, refinement: str = "one-step",
                    history_cap: int | None = None, lift: bool = True, mdp: bool = True,
                    naive: bool = True) -> MemoryEstimate:
    """Return the estimated model sizes and peak memory of solving ``scenario`` with ``engine``.

    Integer arithmetic on the scenario only (no allocation). Per pose of R (4 F poses) and
    turn, each of the m movers is visible on one of V = min(F, (2r + 1)^2) cells, known on one
    of the cells R just lost sight of (at most 4 (2r + 1), only at its own turn) or far with
    one of `far_statuses`; Player-2 states are counted as twice the blocks (SC1: 1.9). The
    lifted chain has the world states of the poses its strategy visits (`LIFTED_POSE_EXPONENT`),
    the MDP half the world-state bound (SC1: 0.50 of it at 10 x 10 and 30 x 30). ``engine`` is ``explicit``, ``hybrid`` or ``symbolic``.
    """
    est = estimate(scenario)
    free, m, r = est.free_cells, len(scenario.movers), est.view_range
    visible = min(free, (2 * r + 1) ** 2)
    known = min(free, 4 * (2 * r + 1))
    far = far_statuses(scenario, refinement, history_cap, r)
    poses = 4 * free
    statuses = visible + far
    # R's turn: every mover visible or far; each mover's turn: that mover may also be known
    blocks = poses * (statuses**m + m * (statuses + known) * statuses ** (m - 1))
    game = 3 * blocks
    side = max(scenario.width, scenario.height)
    lifted_poses = min(poses, int(side**LIFTED_POSE_EXPONENT) + 4 * side)
    memory = 1 if refinement in ("none", "one-step") else min(far, 8)  # blocks per world state
    lifted = lifted_poses * free**m * (m + 1) * memory if lift else 0
    mdp_states = est.world_states // 2 if mdp else 0
    route = min(poses, 2 * (scenario.width + scenario.height))  # R's poses along its route
    naive_states = min(est.world_states, route * free**m * (m + 1)) if naive else 0
    # the game's build is one peak; what its solution keeps is the floor of the later models
    # (the explicit engine keeps only its strategy's blocks: the game is freed before lifting)
    kept = BYTES_STRATEGY_PER_GAME_STATE if engine == "explicit" else BYTES_KEPT_PER_GAME_STATE
    per_chain_state = BYTES_PER_CODED_CHAIN_STATE if engine == "explicit" else BYTES_PER_CHAIN_STATE
    after_game = (kept * game + per_chain_state * (lifted + naive_states)
                  + BYTES_PER_MDP_STATE * mdp_states)
    peak = (BASE_BYTES + BYTES_PER_VISIBLE_PAIR * est.visible_pairs
            + max(BYTES_PER_GAME_STATE * game, after_game))
    if engine == "hybrid":
        peak = int(BASE_BYTES + HYBRID_FACTOR * (peak - BASE_BYTES))
    elif engine == "symbolic":
        # decision diagrams: no per-state cost that an estimate from the scenario could bound
        peak = BASE_BYTES + BYTES_PER_VISIBLE_PAIR * est.visible_pairs
    return MemoryEstimate(engine=engine, game_states=game, lifted_states=lifted, mdp_states=mdp_states,
                          naive_states=naive_states, peak_bytes=int(peak))


def check_memory(estimate_: MemoryEstimate, max_memory: int, *, from_default: bool = True) -> None:
    """Raise `ModelTooLarge` (exit status 2) if ``estimate_`` needs more than ``max_memory`` bytes.

    The message gives the estimate, the limit and what to change.
    """
    if estimate_.peak_bytes <= max_memory:
        return
    hints = ["a smaller grid", "a coarser refinement"]
    if estimate_.mdp_states:
        hints.insert(0, "--no-mdp")
    if estimate_.lifted_states:
        hints.insert(1 if estimate_.mdp_states else 0, "--no-lift")
    if estimate_.naive_states and estimate_.naive_states > estimate_.lifted_states:
        hints.insert(0, "--no-naive")
    source = (f"80 % of the {format_bytes(max_memory / DEFAULT_MEMORY_FRACTION)} available"
              if from_default else "--max-memory")
    raise ModelTooLarge(f"the estimate is {estimate_.describe()}, more than the limit of "
                        f"{format_bytes(max_memory)} ({source}); use {', '.join(hints)}, "
                        f"or raise --max-memory if the estimate is too pessimistic")


def size_summary(scenario: Scenario) -> dict[str, int | str]:
    """Return the size facts `symgame check` reports before it builds anything per cell.

    The bounds of `estimate` and the explicit engine's estimates for the scenario's refinement
    (default one-step): the whole default solve, and the game with its lifted chain only.
    """
    est = estimate(scenario)
    refinement = scenario.refinement.value if scenario.refinement else "one-step"
    full = estimate_memory(scenario, "explicit", refinement=refinement, history_cap=scenario.history_cap)
    lifted = estimate_memory(scenario, "explicit", refinement=refinement, history_cap=scenario.history_cap,
                             mdp=False, naive=False)
    return {"world_states_bound": est.world_states, "visible_pairs_bound": est.visible_pairs,
            "refinement": refinement, "game_states": full.game_states, "lifted_states": full.lifted_states,
            "mdp_states": full.mdp_states, "peak_bytes": full.peak_bytes,
            "peak_bytes_no_mdp": lifted.peak_bytes}


def format_size_summary(summary: dict[str, int | str]) -> str:
    """Return `size_summary` as one line of text."""
    return (f"up to {summary['world_states_bound']:,} world states; estimate: {summary['refinement']} game "
            f"~{summary['game_states']:,} states, lifted chain ~{summary['lifted_states']:,}, MDP "
            f"~{summary['mdp_states']:,}; explicit solve ~{format_bytes(summary['peak_bytes'])} "
            f"(~{format_bytes(summary['peak_bytes_no_mdp'])} with --no-mdp --no-naive)")
