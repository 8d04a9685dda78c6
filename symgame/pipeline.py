"""One solve, phase by phase: world, game, solve, strategy, lifted chain, MDP, naive chain.

docs/semantics.md section 8 (the numbers of the paper's Fig. 1). The layering is that of a
model checker such as Storm: a *builder* turns the world into models (the explicit sparse
matrices of `symgame.explicit`, or the BDDs/ADDs of `symgame.symbolic`), a *checker* solves
them (the sparse numeric solvers of `symgame.solving`, or MTBDD value iteration), and this
module drives the phases once, times each phase itself and assembles the `SolveResult` in
one place. An engine is a builder plus a checker (`PipelineEngine`); the hybrid engine is
the symbolic builder with the sparse checker, the checker converting each symbolic model
to sparse matrices first (`Checker.convert`).

The world of a scenario is built once per engine object and reused by every solve of that
scenario (`WorldCache`): the refinement loop of `symgame.synthesis` solves one scenario up
to eight times.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from symgame.model import Scenario
from symgame.progress import Progress
from symgame.results import ModelResult, ModelTooLarge, SolveOptions, SolveResult, check_bounds
from symgame.strategy import Strategy
from symgame.world import World, build_world


def release_memory() -> None:
    """Give freed heap memory back to the operating system (glibc's ``malloc_trim``; elsewhere nothing).

    Arrays below glibc's (dynamic, up to 32 MB) mmap threshold live on the heap, and a heap
    freed in the middle keeps its pages resident: after the game's BFS layers and the lifted
    chain's per-layer chunks this was measured at over a gigabyte on SC1 100 x 100
    (docs/performance.md). ``malloc_trim(0)`` returns every free page; it changes no value.
    """
    global _TRIM
    if _TRIM is None:
        try:
            import ctypes

            _TRIM = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _TRIM = False
    if _TRIM:
        _TRIM(0)


_TRIM: Any = None


class Clock:
    """The phases of one solve: announced through a `Progress`, timed here, per solve."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self.times: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time the enclosed block as phase ``name`` of this solve (and announce it)."""
        start = time.perf_counter()
        try:
            with self.progress.phase(name):
                yield
        finally:
            self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - start


class WorldCache:
    """The world of the last scenario solved, so that repeated solves build it once.

    Keyed by the scenario object itself (identity, not equality: a scenario is immutable
    and its world is a pure function of it). One entry: a world can be large.
    """

    def __init__(self, build: Callable[[Scenario], World] | None = None) -> None:
        self._build = build
        self._scenario: Scenario | None = None
        self._world: World | None = None

    def world(self, scenario: Scenario) -> World:
        """Return the world of ``scenario``, built on first use."""
        if self._scenario is not scenario or self._world is None:
            self._world = (self._build or build_world)(scenario)
            self._scenario = scenario
        return self._world


@dataclass(eq=False)
class Built:
    """A model as a builder made it: the model, its sizes (docs/counting.md) and details.

    A checker that needs another form (sparse matrices of a symbolic model) stores it in
    ``sparse`` (and ``block_actions``, which maps a sparse Player-1 strategy to one action
    per block) and adds what it reports about the conversion to ``details`` and ``nodes``.
    """

    model: Any
    states: int
    choices: int | None
    transitions: int
    details: dict[str, Any] = field(default_factory=dict)
    """Sizes the builder reports (Player-1/Player-2 states, stored choices, ...)."""
    nodes: dict[str, int] = field(default_factory=dict)
    """Decision-diagram sizes, reported after the checker's details."""
    counts: Any = None
    """The builder's own count object (symbolic: `SymbolicCounts`)."""
    sparse: Any = None
    """The `symgame.solving.SparseGame` of the model, when there is one."""
    block_actions: Callable[[np.ndarray], np.ndarray] | None = None
    """Games in sparse form: Player-1 choice rows -> action per block."""
    view: Any = None
    """The conversion's record of states (symbolic -> sparse: a `SparseView`)."""


@dataclass(eq=False)
class Checked:
    """A model's value at its initial state, as a checker found it.

    ``lower``/``upper`` is the certified interval (None: the checker has no bound);
    ``value`` the guaranteed side; ``strategy`` (games) the Player-1 strategy in the
    checker's form: actions per block (sparse) or a BDD over (block, action) (MTBDD).
    """

    value: float
    lower: float | None
    upper: float | None
    details: dict[str, Any]
    stopping_rule: str = ""
    strategy: Any = None
    values: Any = None
    """Games: the lower values of every state in the checker's form: an array over the sparse
    game's states (sparse), or an ADD over the state bits (MTBDD)."""


class Builder(Protocol):
    """Builds the models of one scenario (explicit: sparse matrices; symbolic: BDDs/ADDs)."""

    def context(self, world: World, options: SolveOptions) -> Any:
        """Return what every model of ``world`` under ``options`` shares (phase "world")."""
        ...

    def game(self, context: Any, options: SolveOptions) -> Built:
        """Return the abstract game (docs/semantics.md sections 6-7)."""
        ...

    def strategy(self, context: Any, game: Built, raw: Any) -> Strategy:
        """Return the game's Player-1 strategy from the checker's form ``raw``."""
        ...

    def lifted(self, context: Any, strategy: Strategy) -> Built:
        """Return the lifted chain of ``strategy`` (section 8)."""
        ...

    def mdp(self, context: Any) -> Built:
        """Return the fully observable world MDP (section 5)."""
        ...

    def naive(self, context: Any) -> Built:
        """Return the chain of the naive shortest-route strategy."""
        ...

    def far_values(self, context: Any, game: Built, values: Any) -> np.ndarray:
        """Return per R position the game's lower value at its far block (see `SolveResult.far_values`).

        ``values`` are the checker's lower values of the game (`Checked.values`).
        """
        ...


class Checker(Protocol):
    """Solves built models: games, Markov chains and MDPs."""

    certified: bool
    """Whether games and MDPs get a certified interval (else `check_bounds` compares values)."""
    converts: bool
    """Whether models need `convert` before they are solved."""

    def convert(self, kind: str, built: Built) -> str | None:
        """Prepare ``built`` (``kind``: game, lifted, mdp, naive); a message means: skip it."""
        ...

    def game(self, built: Built, precision: float) -> Checked:
        """Return the value interval and Player-1 strategy of a game."""
        ...

    def chain(self, built: Built, precision: float) -> Checked:
        """Return the value interval of a Markov chain."""
        ...

    def mdp(self, built: Built, precision: float) -> Checked:
        """Return the value interval of an MDP (``value``: the upper bound)."""
        ...


def _model_result(built: Built, checked: Checked, build_seconds: float, solve_seconds: float) -> ModelResult:
    """Return the `ModelResult` of a built and checked model (the one place they are assembled)."""
    return ModelResult(states=built.states, choices=built.choices, transitions=built.transitions,
                       value=checked.value, lower=checked.lower, upper=checked.upper,
                       build_seconds=build_seconds, solve_seconds=solve_seconds,
                       details={**built.details, **checked.details, **built.nodes})


def run(scenario: Scenario, options: SolveOptions, progress: Progress, *, name: str, builder: Builder,
        checker: Checker, worlds: WorldCache | None = None) -> SolveResult:
    """Return game, lifted, MDP and naive results of ``scenario`` under ``options``.

    Phases (each timed here, for this solve only): ``world``, ``build game``, ``convert
    game`` (a converting checker), ``solve game``, then ``build``/``solve`` of ``lifted``,
    ``mdp`` and ``naive`` as ``options`` asks. Raises `ModelTooLarge` above
    ``options.max_states``; `check_bounds` enforces ``game <= lifted <= MDP``.
    """
    clock = Clock(progress)
    result = SolveResult(engine=name, engine_reason="", refinement=options.refinement)
    with clock.phase("world"):
        world = (worlds or WorldCache()).world(scenario)
        context = builder.context(world, options)
    with clock.phase("build game"):
        game = builder.game(context, options)
    if options.max_states is not None and game.states > options.max_states:
        raise ModelTooLarge(f"the {options.refinement.value} game has {game.states:,} states, "
                            f"more than the limit of {options.max_states:,}")
    if checker.converts:
        with clock.phase("convert game"):
            checker.convert("game", game)
    with clock.phase("solve game"):
        solved = checker.game(game, options.precision)
    t = clock.times
    result.stopping_rule = solved.stopping_rule
    result.game = _model_result(game, solved, t["build game"] + t.get("convert game", 0.0), t["solve game"])
    strategy = builder.strategy(context, game, solved.strategy)
    result.strategy = strategy
    if options.far_values:
        result.far_values = builder.far_values(context, game, solved.values)
    # the game and its solution are reported by their counts from here on: dropping them
    # frees the game's matrices (and a converted sparse copy) before the lifted chain is
    # built, when the strategy keeps only the blocks it needs (docs/performance.md)
    del game, solved
    release_memory()

    def model(kind: str, build: Callable[[], Built], solve: Callable[[Built, float], Checked]) -> ModelResult | None:
        with clock.phase(f"build {kind}"):
            built = build()
            skipped = checker.convert(kind, built) if checker.converts else None
            release_memory()  # the construction's per-layer chunks
        if skipped:
            result.checks.append(skipped)
            return None
        with clock.phase(f"solve {kind}"):
            checked = solve(built, options.precision)
            release_memory()
        return _model_result(built, checked, t[f"build {kind}"], t[f"solve {kind}"])

    if options.lift:
        result.lifted = model("lifted", lambda: builder.lifted(context, strategy), checker.chain)
    if options.mdp:
        result.mdp = model("mdp", lambda: builder.mdp(context), checker.mdp)
    if options.naive:
        result.naive = model("naive", lambda: builder.naive(context), checker.chain)
    result.times = dict(clock.times)
    if checker.certified:
        check_bounds(result)
    else:
        # an MTBDD game or MDP value has no upper ADD: it is compared with the old slack
        # (docs/certified.md); the chains are certified
        check_bounds(result, uncertified_slack=max(1e-6, 100 * options.precision))
    return result


class PipelineEngine:
    """An engine: a builder and a checker driven by `run` (see `symgame.engines.Engine`)."""

    name = "pipeline"

    def __init__(self, builder: Builder, checker: Checker) -> None:
        self.builder = builder
        self.checker = checker
        self.worlds = WorldCache()

    def world(self, scenario: Scenario) -> World:
        """Return the world of ``scenario`` (built once, shared by this engine's solves)."""
        return self.worlds.world(scenario)

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return the bounds and values of ``scenario`` under ``options``."""
        return run(scenario, options, progress, name=self.name, builder=self.builder, checker=self.checker,
                   worlds=self.worlds)


# -- the sparse checker ------------------------------------------------------------------


def chain_details(solution: Any) -> dict[str, int]:
    """Return the sweep counts of a certified chain solution, for `ModelResult.details`."""
    return {"iterations": int(solution.iterations), "upper_iterations": int(solution.upper_iterations)}


class Converter(Protocol):
    """Turns a builder's model into sparse matrices for `SparseChecker` (the hybrid engine)."""

    def convert(self, kind: str, built: Built) -> str | None:
        """Set ``built.sparse`` (and for games ``built.block_actions``); a message means: skip it."""
        ...


class SparseChecker:
    """The sparse numeric checker of `symgame.solving`: interval iteration to the precision.

    Games by `certified_game` (the lower end guaranteed by the returned strategy), chains by
    `certify_chain`, MDPs by Gauss-Seidel interval iteration. Models come as ``built.sparse``;
    with a ``converter`` (the hybrid engine) they are converted to it first.
    """

    certified = True

    def __init__(self, converter: Converter | None = None) -> None:
        self.converter = converter
        self.converts = converter is not None

    def convert(self, kind: str, built: Built) -> str | None:
        """Convert ``built`` to sparse form with the converter (see `Converter.convert`)."""
        return None if self.converter is None else self.converter.convert(kind, built)

    def game(self, built: Built, precision: float) -> Checked:
        """Return the certified interval of the game and its strategy (one action per block)."""
        from symgame.solving.numeric import certified_game

        certified = certified_game(built.sparse, precision=precision)
        sol = certified.run
        actions = built.block_actions(certified.strategy)
        return Checked(value=certified.lower, lower=certified.lower, upper=certified.upper,
                       details={"iterations": int(sol.iterations), "upper_iterations": int(sol.upper_iterations)},
                       stopping_rule=certified.stopping_rule, strategy=actions, values=sol.values)

    def chain(self, built: Built, precision: float) -> Checked:
        """Return the certified interval of a Markov chain at its initial state."""
        from symgame.solving.markov import certify_chain

        solution = certify_chain(built.sparse, precision)
        lo, hi = solution.interval(built.sparse.initial)
        return Checked(value=lo, lower=lo, upper=hi, details=chain_details(solution))

    def mdp(self, built: Built, precision: float) -> Checked:
        """Return the certified interval of an MDP; its value is the upper end (a bound on every strategy)."""
        from symgame.solving import solve_game

        ms = solve_game(built.sparse, precision=precision, method="gauss-seidel", at_initial=True)
        lo, hi = ms.interval(built.sparse.initial)
        return Checked(value=hi, lower=lo, upper=hi,
                       details={"iterations": int(ms.iterations), "upper_iterations": int(ms.upper_iterations)})
