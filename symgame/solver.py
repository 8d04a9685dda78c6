"""The one small interface every engine implements, and the results it returns.

An engine turns a checked `Scenario` into the numbers of the paper's Fig. 1
(docs/semantics.md section 8): the abstract game's value (a guaranteed lower bound for the
synthesised strategy), the lifted value (the exact safety of that strategy on the world
POMDP), the fully observable MDP value (an upper bound on every strategy) and the naive
baseline. `check_bounds` enforces ``game <= lifted <= MDP``; a violation is an internal
error, never a silently wrong answer.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

from symgame.errors import InternalError, ModelTooLarge, SymgameError, UnsupportedError
from symgame.model import Refinement, Scenario
from symgame.progress import Progress

__all__ = ["Engine", "InternalError", "ModelResult", "ModelTooLarge", "SolveOptions", "SolveResult",
           "SymgameError", "UnsupportedError", "check_bounds"]


@dataclass(frozen=True)
class SolveOptions:
    """What to compute: refinement, which models, and the numeric tolerance."""

    refinement: Refinement = Refinement.ONE_STEP
    history_cap: int | None = None
    """Multi-step history cap (``None``: the scenario's cap, else the mover graph's diameter)."""
    max_states: int | None = None
    """Refuse (`ModelTooLarge`) a game with more states than this."""
    lift: bool = True
    mdp: bool = True
    naive: bool = True
    tolerance: float = 1e-8


@dataclass
class ModelResult:
    """Size and value of one model (game, lifted chain, MDP or naive chain)."""

    states: int
    choices: int | None
    transitions: int
    value: float
    build_seconds: float = 0.0
    solve_seconds: float = 0.0
    details: dict[str, Any] = field(default_factory=dict)


@dataclass
class SolveResult:
    """Everything `symgame solve` reports for one scenario."""

    engine: str
    engine_reason: str
    refinement: Refinement
    game: ModelResult | None = None
    lifted: ModelResult | None = None
    mdp: ModelResult | None = None
    naive: ModelResult | None = None
    times: dict[str, float] = field(default_factory=dict)
    stopping_rule: str = ""
    checks: list[str] = field(default_factory=list)
    strategy: Any = None
    """Engine-specific strategy object (see `symgame.strategy`)."""

    def to_json(self) -> dict[str, Any]:
        """Return the machine-readable form (``null`` for models not computed)."""

        def model(m: ModelResult | None) -> dict[str, Any] | None:
            if m is None:
                return None
            d = asdict(m)
            details = d.pop("details")
            d.update(details)
            return d

        return {
            "engine": self.engine,
            "engine_reason": self.engine_reason,
            "refinement": self.refinement.value,
            "game": model(self.game),
            "lifted": model(self.lifted),
            "mdp": model(self.mdp),
            "naive": model(self.naive),
            "times": dict(self.times),
            "stopping_rule": self.stopping_rule,
            "checks": list(self.checks),
        }


class Engine(Protocol):
    """A way to build and solve the models of a scenario."""

    name: str

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return the bounds and values of ``scenario`` under ``options``."""
        ...


def check_bounds(result: SolveResult, tolerance: float) -> None:
    """Record and enforce ``game <= lifted <= MDP`` (and ``naive <= MDP``) within ``tolerance``.

    Raises `InternalError` on a violation: the abstraction would then be unsound.
    """
    chain = [("game", result.game), ("lifted", result.lifted), ("mdp", result.mdp)]
    present = [(name, m.value) for name, m in chain if m is not None]
    for (lo_name, lo), (hi_name, hi) in zip(present, present[1:]):
        if lo > hi + tolerance:
            raise InternalError(f"bound violated: {lo_name} value {lo:.10f} > {hi_name} value {hi:.10f}")
        result.checks.append(f"{lo_name} <= {hi_name}: {lo:.6f} <= {hi:.6f}")
    if result.naive is not None and result.mdp is not None:
        if result.naive.value > result.mdp.value + tolerance:
            raise InternalError(f"bound violated: naive value {result.naive.value:.10f} > MDP value {result.mdp.value:.10f}")
        result.checks.append(f"naive <= mdp: {result.naive.value:.6f} <= {result.mdp.value:.6f}")
