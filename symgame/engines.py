"""The `Engine` protocol, the engine registry, and how ``--engine auto`` picks one.

An engine is a builder and a checker driven by `symgame.pipeline` (`PipelineEngine`);
this module is the only place that knows them all, so the CLI depends on it and not on
any engine's internals.

``auto`` picks by the memory estimate of `symgame.sizes.estimate_memory` (measured in
bench/, 2026-12-12); every engine builds every refinement. The explicit engine is the
fastest end to end at every size it fits (SC1 100 x 100 in 101 s; at 200 x 200 it passes
20 GB), so `auto` takes it whenever its estimate is within ``--max-memory``. Otherwise it
takes the hybrid engine when its (lower) estimate is within it: its symbolic construction
needs a fraction of the memory, its conversion is streamed in chunks, and before each
conversion it checks the exact counts against ``--max-memory`` (2026-12-18). The pure symbolic engine is
chosen only on request: its MTBDD value iteration is slow when values do not compress,
which is the case on these grids.
"""

from __future__ import annotations

from typing import Protocol

from symgame.explicit.engine import ExplicitEngine
from symgame.model import Scenario
from symgame.progress import Progress
from symgame.results import SolveOptions, SolveResult
from symgame.world import World

ENGINE_NAMES = ("explicit", "symbolic", "hybrid")
"""Engines selectable with ``--engine`` (besides ``auto``)."""


class Engine(Protocol):
    """A way to build and solve the models of a scenario."""

    name: str

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return the bounds and values of ``scenario`` under ``options``."""
        ...

    def world(self, scenario: Scenario) -> World:
        """Return the world of ``scenario`` (built once per engine and scenario)."""
        ...


def get_engine(name: str, max_memory: int | None = None) -> Engine:
    """Return the engine called ``name``; ``ValueError`` names the known engines otherwise.

    ``max_memory`` (bytes; default 80 % of the memory available) bounds the hybrid engine's
    conversions of its symbolic models, checked on their exact counts before each one.
    """
    if name == "explicit":
        return ExplicitEngine()
    if name == "symbolic":
        from symgame.symbolic.engine import SymbolicEngine

        return SymbolicEngine()
    if name == "hybrid":
        from symgame.symbolic.hybrid import HybridEngine

        return HybridEngine(max_memory=max_memory)
    raise ValueError(f"unknown engine {name!r}; known engines: {', '.join(ENGINE_NAMES + ('auto',))}")


def choose_engine(name: str, scenario: Scenario, options: SolveOptions | None = None,
                  max_memory: int | None = None) -> tuple[Engine, str]:
    """Return the engine for ``--engine name`` and the reason it was picked.

    ``auto`` takes the explicit engine when its memory estimate for ``options`` (default:
    the one-step game and its lifted chain) is within ``max_memory`` (default: 80 % of the
    memory available), else the hybrid engine when its estimate fits, else the explicit
    engine, whose size check then refuses the solve with the estimate.
    """
    from symgame.sizes import default_max_memory, estimate_memory, explicit_fits, format_bytes

    limit = default_max_memory() if max_memory is None else max_memory
    if name != "auto":
        return get_engine(name, limit), "chosen with --engine"
    options = options or SolveOptions(mdp=False, naive=False)

    def peak(engine: str) -> int:
        return estimate_memory(scenario, engine, refinement=options.refinement.value,
                               history_cap=options.history_cap, lift=options.lift, mdp=options.mdp,
                               naive=options.naive).peak_bytes

    explicit, hybrid = peak("explicit"), peak("hybrid")
    if not explicit_fits(scenario):
        return get_engine("hybrid", limit), (f"auto: {len(scenario.movers)} movers give too many world states for the "
                                      f"explicit engine; hybrid builds the game symbolically")
    if explicit <= limit:
        return ExplicitEngine(), (f"auto: the explicit engine's estimate ~{format_bytes(explicit)} is within "
                                  f"{format_bytes(limit)}, and explicit is fastest")
    if hybrid <= limit:
        return get_engine("hybrid", limit), (f"auto: the explicit engine's estimate ~{format_bytes(explicit)} is above "
                                      f"{format_bytes(limit)}; hybrid builds the game symbolically "
                                      f"(~{format_bytes(hybrid)})")
    return ExplicitEngine(), f"auto: no engine's estimate is within {format_bytes(limit)}"
