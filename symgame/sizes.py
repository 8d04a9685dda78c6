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
