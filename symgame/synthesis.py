"""The abstraction-refinement loop (paper Fig. 1): refine until the guarantee suffices.

Solve the coarsest game; while its value (the guaranteed safety of its strategy) is below
the threshold ``p``, refine the abstraction and solve again. The order, coarse and cheap
first:

1. ``none`` - plain game-based abstraction;
2. ``one-step`` - the paper's toolchain default, nearly free;
3. ``components`` - needs no user input and keeps its strength for any corridor length;
4. ``regions`` - when the scenario declares regions (or ``--regions KxK`` generates them);
5. ``multi-step`` with caps 2, 4, 8, ... up to the mover graph's diameter - precise but
   its state space grows fastest, so it comes last, guarded by ``max_states``.

The fully observable MDP value bounds every strategy from above: a threshold above it is
reported as unreachable before any refinement. The problem is undecidable in general, so
"not found" is an honest possible answer; the best guarantee and the best lifted value
found are reported with it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from symgame.model import Refinement, Scenario
from symgame.progress import Progress
from symgame.engines import Engine
from symgame.results import ModelTooLarge, SolveOptions, SolveResult, SymgameError


@dataclass(frozen=True)
class Step:
    """One refinement to try: the refinement and its history cap (multi-step only)."""

    refinement: Refinement
    cap: int | None = None

    @property
    def label(self) -> str:
        """Return a short name, e.g. ``multi-step (cap 4)``."""
        return self.refinement.value + (f" (cap {self.cap})" if self.cap is not None else "")


@dataclass
class StepOutcome:
    """What one step of the loop produced (or why it was skipped)."""

    step: Step
    result: SolveResult | None = None
    skipped: str = ""
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """Return the machine-readable form."""
        r = self.result
        return {
            "refinement": self.step.refinement.value, "cap": self.step.cap, "skipped": self.skipped or None,
            "game_value": None if r is None or r.game is None else r.game.value,
            "lifted_value": None if r is None or r.lifted is None else r.lifted.value,
            "states": None if r is None or r.game is None else r.game.states,
            "player1_states": None if r is None or r.game is None else r.game.details.get("player1_states"),
            "transitions": None if r is None or r.game is None else r.game.transitions,
            "seconds": self.seconds,
        }


@dataclass
class SynthesisResult:
    """The loop's answer: found (a guaranteed strategy), not found, or impossible."""

    threshold: float
    status: str
    message: str
    mdp_value: float | None
    steps: list[StepOutcome] = field(default_factory=list)
    chosen: StepOutcome | None = None

    def to_json(self) -> dict[str, Any]:
        """Return the machine-readable form."""
        return {"threshold": self.threshold, "status": self.status, "message": self.message,
                "mdp_value": self.mdp_value, "steps": [s.to_json() for s in self.steps],
                "chosen": None if self.chosen is None else self.chosen.to_json()}


def refinement_steps(scenario: Scenario, diameter: int) -> Iterator[Step]:
    """Yield the refinements of the loop in order (see the module docstring)."""
    yield Step(Refinement.NONE)
    yield Step(Refinement.ONE_STEP)
    yield Step(Refinement.COMPONENTS)
    if scenario.regions:
        yield Step(Refinement.REGIONS)
    cap = 2
    while cap < diameter:
        yield Step(Refinement.MULTI_STEP, cap)
        cap *= 2
    yield Step(Refinement.MULTI_STEP, diameter)


def synthesize(scenario: Scenario, engine: Engine, threshold: float, *, budget_seconds: float | None = None,
               max_states: int | None = None, precision: float = 1e-6, progress: Progress,
               report: Callable[[StepOutcome], None] = lambda s: None, diameter: int | None = None) -> SynthesisResult:
    """Run the refinement loop for ``P >= threshold [ !collision U goal ]``.

    ``report`` is called after every step (the CLI prints a line). A step succeeds when the
    game's certified lower bound reaches the threshold; the lifted chain's lower bound is
    the certified safety of its controller. ``max_states`` bounds
    the game of any step (larger ones are skipped); ``budget_seconds`` bounds the loop.
    """
    start = time.perf_counter()
    if diameter is None:
        diameter = engine.world(scenario).mover.diameter()  # the world every step reuses
    # the fully observable optimum bounds every strategy: check it first
    mdp_value: float | None = None
    try:
        base = engine.solve(scenario, SolveOptions(refinement=Refinement.NONE, lift=True, mdp=True, naive=False,
                                                   precision=precision, max_states=max_states), progress)
        mdp_value = base.mdp.value if base.mdp is not None else None
        first = StepOutcome(Step(Refinement.NONE), base, seconds=time.perf_counter() - start)
    except SymgameError as err:
        first = StepOutcome(Step(Refinement.NONE), skipped=str(err))
    result = SynthesisResult(threshold=threshold, status="not found", message="", mdp_value=mdp_value)
    result.steps.append(first)
    report(first)
    # the MDP's value is its certified upper bound: a threshold above it is out of reach
    if mdp_value is not None and mdp_value < threshold:
        result.status = "impossible"
        result.message = (f"no strategy can reach {threshold:g}: even with full observation the best possible "
                          f"safety is {mdp_value:.6f} (the MDP value)")
        return result
    steps = list(refinement_steps(scenario, diameter))
    too_large_multi_step = False
    for step in steps:
        outcome = result.steps[0] if step == first.step else None
        if outcome is None and too_large_multi_step and step.refinement is Refinement.MULTI_STEP:
            # a larger cap never has fewer states: skip without building
            outcome = StepOutcome(step, skipped="a smaller cap already exceeded the state limit")
            result.steps.append(outcome)
            report(outcome)
            continue
        if outcome is None:
            if budget_seconds is not None and time.perf_counter() - start > budget_seconds:
                result.steps.append(StepOutcome(step, skipped="time budget used up"))
                report(result.steps[-1])
                break
            t0 = time.perf_counter()
            try:
                opts = SolveOptions(refinement=step.refinement, history_cap=step.cap, lift=True, mdp=False, naive=False,
                                    precision=precision, max_states=max_states)
                outcome = StepOutcome(step, engine.solve(scenario, opts, progress), seconds=time.perf_counter() - t0)
            except ModelTooLarge as err:
                outcome = StepOutcome(step, skipped=str(err), seconds=time.perf_counter() - t0)
                too_large_multi_step |= step.refinement is Refinement.MULTI_STEP
            except (SymgameError, NotImplementedError) as err:
                outcome = StepOutcome(step, skipped=str(err), seconds=time.perf_counter() - t0)
            result.steps.append(outcome)
            report(outcome)
        r = outcome.result
        if r is not None and r.game is not None and r.game.value >= threshold:
            result.status = "found"
            result.chosen = outcome
            lifted = "" if r.lifted is None else (f"; this controller is at least {r.lifted.value:.6f} safe on the "
                                                  f"POMDP (certified lower bound of its lifted chain)")
            result.message = (f"found a strategy guaranteed {r.game.value:.6f} >= {threshold:g} (certified lower "
                              f"bound of the game) with the {step.label} refinement{lifted}")
            return result
    solved = [s for s in result.steps if s.result is not None and s.result.game is not None]
    if solved:
        best = max(solved, key=lambda s: s.result.game.value)
        best_lift = max((s for s in solved if s.result.lifted is not None), key=lambda s: s.result.lifted.value,
                        default=None)
        result.chosen = best
        lifted = "" if best_lift is None else (f"; the best certified safety (lower bound) of a synthesised strategy is "
                                               f"{best_lift.result.lifted.value:.6f} ({best_lift.step.label})")
        result.message = (f"no refinement tried guarantees {threshold:g}: the best guarantee is "
                          f"{best.result.game.value:.6f} ({best.step.label}){lifted}. The problem is undecidable "
                          f"in general, so a strategy may still exist")
    else:
        result.message = "no refinement could be solved within the limits"
    return result
