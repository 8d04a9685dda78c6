"""Strategies as tables keyed by R's observation (docs/semantics.md sections 4 and 8).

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
from typing import Any

from symgame.files import write_text
from symgame.model import Heading
from symgame.world.graphs import MOVEMENTS, NO_HEADING

FORMAT = "symgame-strategy/1"

Observation = tuple[tuple[int, int, str], tuple[tuple[int, int] | str, ...]]
"""``((x, y, heading), (mover observation, ...))`` with ``"far"`` for a hidden mover; the
heading is ``"-"`` for a robot without one (a compass robot, docs/semantics.md section 10.2)."""


@dataclass(frozen=True)
class ObservationStrategy:
    """A memoryless observation-based strategy: one movement per observation."""

    table: dict[Observation, str]
    refinement: str
    scenario: str | None = None
    movements: tuple[str, ...] = MOVEMENTS
    """R's action names (`symgame.world.graphs.RobotGraph.actions`): fwd/left/right or N/E/S/W."""

    def action(self, observation: Observation) -> str:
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
        table: dict[Observation, str] = {}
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


def _sort_key(obs: Observation) -> tuple:
    robot, movers = obs
    return (robot, tuple((-1, -1) if m == "far" else m for m in movers))
