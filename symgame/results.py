"""What a solve returns: the options, the per-model results and the bounds check.

An engine (`symgame.engines.Engine`, driven by `symgame.pipeline`) turns a checked
`Scenario` into the numbers of the paper's Fig. 1 (docs/semantics.md section 8): the abstract game's value (a guaranteed lower bound for the
synthesised strategy), the lifted value (the exact safety of that strategy on the world
POMDP), the fully observable MDP value (an upper bound on every strategy) and the naive
baseline. Every number is a certified interval ``[lower, upper]``; `check_bounds` enforces
``game <= lifted <= MDP`` on the intervals; a violation is an internal error, never a
silently wrong answer.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from symgame.errors import InternalError, ModelTooLarge, SymgameError, UnsupportedError
from symgame.model import Refinement

if TYPE_CHECKING:
    from symgame.strategy import Strategy

__all__ = ["InternalError", "ModelResult", "ModelTooLarge", "SolveOptions", "SolveResult",
           "SymgameError", "UnsupportedError", "check_bounds"]


DEFAULT_PRECISION = 1e-6
"""Default width of every certified interval at the initial state (``--precision``)."""

ROUNDING_SLACK = 1e-12
"""Float64 rounding allowance of `check_bounds` (far below any precision one can ask for)."""


@dataclass(frozen=True)
class SolveOptions:
    """What to compute: refinement, which models, and the width of the certified intervals.

    Every model is solved until ``upper - lower <= precision`` at its initial state.
    ``tolerance`` is the deprecated old name of ``precision``: when given, it wins.
    """

    refinement: Refinement = Refinement.ONE_STEP
    history_cap: int | None = None
    """Multi-step history cap (``None``: the scenario's cap, else the mover graph's diameter)."""
    max_states: int | None = None
    """Refuse (`ModelTooLarge`) a game with more states than this."""
    lift: bool = True
    mdp: bool = True
    naive: bool = True
    precision: float = DEFAULT_PRECISION
    tolerance: float | None = None
    far_values: bool = False
    """Also return the game's lower value at every R position with every mover far
    (`SolveResult.far_values`, the values ``symgame render --values`` draws)."""

    def __post_init__(self) -> None:
        if self.tolerance is not None:
            object.__setattr__(self, "precision", self.tolerance)


@dataclass
class ModelResult:
    """Size and certified value interval of one model (game, lifted chain, MDP or naive chain).

    ``lower <= true value <= upper``; ``value`` is the guaranteed side: ``lower`` for the game,
    the lifted and the naive chain, ``upper`` for the MDP (an upper bound on every strategy).
    An engine without an upper bound leaves ``upper`` None.
    """

    states: int
    choices: int | None
    transitions: int
    value: float
    lower: float | None = None
    upper: float | None = None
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
    strategy: "Strategy | None" = None
    """The game's Player-1 strategy (`symgame.strategy.Strategy`: table, controller, evaluation)."""
    far_values: Any = None
    """With ``SolveOptions.far_values``: per R position (``World.robot`` numbering), the game's lower
    value at its block at R's turn with every mover far and the least informative history
    (docs/semantics.md sections 6-7), NaN where the game never reaches that block."""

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


def bounds_of(m: ModelResult) -> tuple[float, float]:
    """Return ``(lower, upper)`` of ``m`` (``value`` where an engine gave no bound)."""
    lower = m.value if m.lower is None else m.lower
    upper = m.value if m.upper is None else m.upper
    return lower, upper


def check_bounds(result: SolveResult, slack: float = ROUNDING_SLACK, uncertified_slack: float = 1e-6) -> None:
    """Record and enforce ``game <= lifted <= MDP`` (and ``naive <= MDP``) on the intervals.

    The true values satisfy the chain, so each lower bound must not exceed the next model's
    upper bound: ``game.lower <= lifted.upper``, ``lifted.lower <= mdp.upper`` (``game.lower
    <= mdp.upper`` without a lifted chain), ``naive.lower <= mdp.upper``, each up to
    ``slack`` for float64 rounding. A model without an upper bound (the symbolic engine's)
    is compared by its value with ``uncertified_slack``, and the check says so. Raises
    `InternalError` on a violation: a bound or the abstraction would then be unsound.
    """
    chain = [("game", result.game), ("lifted", result.lifted), ("mdp", result.mdp)]
    present = [(name, bounds_of(m)) for name, m in chain if m is not None]
    pairs = list(zip(present, present[1:]))
    if result.naive is not None and result.mdp is not None:
        pairs.append((("naive", bounds_of(result.naive)), ("mdp", bounds_of(result.mdp))))
    certified = {name: m is not None and m.upper is not None
                 for name, m in chain + [("naive", result.naive)]}
    for (lo_name, (lo, _)), (hi_name, (_, hi)) in pairs:
        if not (certified[lo_name] and certified[hi_name]):
            if lo > hi + uncertified_slack:
                raise InternalError(f"bound violated: {lo_name} value {lo:.10f} > {hi_name} value {hi:.10f}")
            result.checks.append(f"{lo_name} <= {hi_name} (values, not certified): {lo:.6f} <= {hi:.6f}")
            continue
        if lo > hi + slack:
            raise InternalError(f"bound violated: {lo_name} lower bound {lo:.10f} > {hi_name} upper bound {hi:.10f}")
        result.checks.append(f"{lo_name}.lower <= {hi_name}.upper: {lo:.7f} <= {hi:.7f}")
