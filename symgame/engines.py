"""The engine registry: which engines exist and how ``--engine auto`` picks one.

Engines implement `symgame.solver.Engine`; this module is the only place that knows them
all, so the CLI depends on it and not on any engine's internals.

``auto`` picks by the scenario's size (measured in bench/, 2026-12-12); every engine
builds every refinement. The explicit engine is the fastest end to end at every size it
fits: SC1 100 x 100 (10,000 free cells) in 101 s and 10.6 GB; at 200 x 200 it passes
20 GB. So `auto` takes it up to `AUTO_EXPLICIT_MAX_FREE_CELLS` free cells. Above that it
takes the hybrid engine, whose symbolic construction needs a fraction of the memory and
which says plainly when a model is too large to convert. The pure symbolic engine is
chosen only on request: its MTBDD value iteration is slow when values do not compress,
which is the case on these grids.
"""

from __future__ import annotations

from symgame.explicit.engine import ExplicitEngine
from symgame.model import Scenario
from symgame.solver import Engine

ENGINE_NAMES = ("explicit", "symbolic", "hybrid")
"""Engines selectable with ``--engine`` (besides ``auto``)."""

AUTO_EXPLICIT_MAX_FREE_CELLS = 12_000
"""``auto`` uses the explicit engine up to this many free cells (about 110 x 110)."""



def get_engine(name: str) -> Engine:
    """Return the engine called ``name``; ``ValueError`` names the known engines otherwise."""
    if name == "explicit":
        return ExplicitEngine()
    if name == "symbolic":
        from symgame.symbolic.engine import SymbolicEngine

        return SymbolicEngine()
    if name == "hybrid":
        from symgame.symbolic.hybrid import HybridEngine

        return HybridEngine()
    raise ValueError(f"unknown engine {name!r}; known engines: {', '.join(ENGINE_NAMES + ('auto',))}")


def choose_engine(name: str, scenario: Scenario) -> tuple[Engine, str]:
    """Return the engine for ``--engine name`` and the reason it was picked."""
    if name != "auto":
        return get_engine(name), "chosen with --engine"
    from symgame.sizes import explicit_fits

    free = scenario.free_cell_count
    if free <= AUTO_EXPLICIT_MAX_FREE_CELLS and not explicit_fits(scenario):
        return get_engine("hybrid"), (f"auto: {free} free cells but {len(scenario.movers)} movers: too many world "
                                      f"states for the explicit engine; hybrid builds the game symbolically")
    if free <= AUTO_EXPLICIT_MAX_FREE_CELLS:
        return ExplicitEngine(), f"auto: {free} free cells <= {AUTO_EXPLICIT_MAX_FREE_CELLS}, explicit is fastest"
    return get_engine("hybrid"), (f"auto: {free} free cells > {AUTO_EXPLICIT_MAX_FREE_CELLS}, too many for the "
                                  f"explicit engine's memory; hybrid builds the game symbolically")
