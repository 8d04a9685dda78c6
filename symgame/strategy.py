"""Strategies of a solve (`Strategy`) and tables keyed by R's observation (docs/semantics.md sections 4, 8).

`Strategy` is what every engine's `SolveResult.strategy` offers: its table keyed by
observation (memoryless refinements), its finite-memory controller and the exact
evaluation of that controller on the world POMDP. Exporters and the ``strategy`` command
take a scenario and a `Strategy`; none of them runs an engine.

With no refinement and with the one-step refinement, a block at R's turn is exactly an
observation: R's position, and for each mover the cell where R sees it or "far" (the
one-step memory "known but invisible" only exists between R's move and that mover's move).
So the Player-1 strategy of the game is an observation-based memoryless strategy of the
POMDP, exported as a table ``observation -> movement``.

File format (``symgame-strategy/1``, JSON)::

    {"format": "symgame-strategy/1", "scenario": "...", "refinement": "one-step",
     "movements": ["fwd", "left", "right"],   (or ["N", "E", "S", "W"] for a compass robot)
     "entries": [{"robot": [x, y, "E"], "movers": [[x, y] or "far", ...], "action": "fwd"}, ...]}

Observations not in the table are unreachable under the strategy in the game (and hence
in the POMDP); goal and collision observations are left out (nothing to decide there).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from symgame.files import write_text
from symgame.model import Heading, Refinement
from symgame.world.graphs import MOVEMENTS, NO_HEADING

if TYPE_CHECKING:
    from symgame.controller import ControllerTables
    from symgame.world import World

FORMAT = "symgame-strategy/1"

TableKey = tuple[tuple[int, int, str], tuple[tuple[int, int] | str, ...]]
"""``((x, y, heading), (mover observation, ...))`` with ``"far"`` for a hidden mover: the
`symgame.controller.Observation` at R's turn (turn 0), as the key of a table; the heading is
``"-"`` for a robot without one (a compass robot, docs/semantics.md section 10.2)."""


class Strategy(Protocol):
    """A Player-1 strategy of an abstract game, whichever engine synthesised it."""

    @property
    def refinement(self) -> Refinement:
        """Return the refinement of the game the strategy was synthesised on."""
        ...

    @property
    def world(self) -> "World":
        """Return the world the strategy plays in."""
        ...

    def observation_table(self, scenario_name: str | None = None) -> "ObservationStrategy":
        """Return the strategy as a table observation -> movement (none and one-step only).

        Raises `symgame.errors.UnsupportedError` for a strategy that needs memory.
        """
        ...

    def controller(self) -> "ControllerTables":
        """Return the strategy as a finite-memory controller (memory: the game's block)."""
        ...

    def evaluate(self) -> float:
        """Return the exact ``P [ !collision U goal ]`` of `controller` on the world POMDP."""
        ...


@dataclass(frozen=True)
class ObservationStrategy:
    """A memoryless observation-based strategy: one movement per observation."""

    table: dict[TableKey, str]
    refinement: str
    scenario: str | None = None
    movements: tuple[str, ...] = MOVEMENTS
    """R's action names (`symgame.world.graphs.RobotGraph.actions`): fwd/left/right or N/E/S/W."""

    def action(self, observation: TableKey) -> str:
        """Return the movement for ``observation`` (``KeyError`` if it is not in the table)."""
        return self.table[observation]

    def to_json(self) -> dict[str, Any]:
        """Return the JSON document of the strategy (entries sorted for stable output)."""
        entries = []
        for (robot, movers), act in sorted(self.table.items(), key=lambda kv: _sort_key(kv[0])):
            entries.append({"robot": list(robot), "movers": [m if m == "far" else list(m) for m in movers], "action": act})
        return {"format": FORMAT, "scenario": self.scenario, "refinement": self.refinement,
                "movements": list(self.movements), "entries": entries}

    def save(self, path: str | Path) -> None:
        """Write the strategy as JSON to ``path`` (atomically: the old file or the new one)."""
        write_text(os.fspath(path), json.dumps(self.to_json(), indent=1) + "\n")

    @staticmethod
    def from_json(doc: dict[str, Any]) -> "ObservationStrategy":
        """Return the strategy of a JSON document written by `to_json`."""
        if doc.get("format") != FORMAT:
            raise ValueError(f"not a symgame strategy file: format {doc.get('format')!r}, expected {FORMAT!r}")
        table: dict[TableKey, str] = {}
        for e in doc["entries"]:
            x, y, h = e["robot"]
            if h not in Heading.__members__ and h != NO_HEADING:
                raise ValueError(f"heading {h!r} is not one of N, E, S, W (or {NO_HEADING!r}: no heading)")
            movers = tuple("far" if m == "far" else (int(m[0]), int(m[1])) for m in e["movers"])
            table[((int(x), int(y), h), movers)] = e["action"]
        return ObservationStrategy(table=table, refinement=doc.get("refinement", "none"), scenario=doc.get("scenario"),
                                   movements=tuple(doc.get("movements", MOVEMENTS)))

    @staticmethod
    def load(path: str | Path) -> "ObservationStrategy":
        """Read a strategy JSON file."""
        return ObservationStrategy.from_json(json.loads(Path(path).read_text()))


def _sort_key(obs: TableKey) -> tuple:
    robot, movers = obs
    return (robot, tuple((-1, -1) if m == "far" else m for m in movers))
