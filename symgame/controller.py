"""Finite-memory controllers: the Player-1 strategy of a (refined) game, ready for a robot loop.

docs/semantics.md section 8 and the paper's Theorem "soundness of refinement": the strategy of
a refined abstract game is a finite-memory observation-based strategy of the POMDP, its
memory being the history the refinement stores. A controller is that strategy written out
as two tables over integer memory states:

* ``update``: memory ``m`` and the next observation ``o`` give the next memory ``m'``;
* ``action``: the movement R performs in memory ``m`` (only for memories at R's turn).

Use it in a robot loop by feeding it **every** observation, after R's own move and after
each mover's move (the refinements learn from both)::

    c = Controller.load("controller.json")
    action = c.step(observation)      # a movement at R's turn, None at a mover's turn

An observation is ``Observation(robot=(x, y, "E"), turn=t, movers=((x, y) or "far", ...))``;
``turn`` is 0 when it is R's turn to move, ``i`` when mover ``i`` moves next.

File format ``symgame-controller/1`` (JSON)::

    {"format": "symgame-controller/1",
     "scenario": "<the scenario, in the scenario language>",
     "refinement": "one-step", "game_value": 0.97, "lifted_value": 0.99,
     "movements": ["fwd", "left", "right"],
     "observations": [{"robot": [x, y, "E"], "turn": 0, "movers": [[x, y], "far"]}, ...],
     "initial_observation": 0, "initial_memory": 0, "memory_size": M,
     "update": [[m, o, m2], ...],
     "action": [[m, a], ...]}

Observations and movements are referred to by their index in the two lists. The embedded
scenario makes the file self-contained: `symgame evaluate` recomputes the controller's
exact safety from the file alone.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

FORMAT = "symgame-controller/1"

MoverObservation = tuple[int, int] | str


@dataclass(frozen=True)
class Observation:
    """What R observes: its position and heading, whose turn it is, each mover's cell or "far"."""

    robot: tuple[int, int, str]
    turn: int
    movers: tuple[MoverObservation, ...]

    def to_json(self) -> dict[str, Any]:
        """Return the JSON form used in controller files."""
        return {"robot": list(self.robot), "turn": self.turn,
                "movers": [m if m == "far" else list(m) for m in self.movers]}

    @staticmethod
    def from_json(doc: dict[str, Any]) -> "Observation":
        """Return the observation of its JSON form."""
        x, y, h = doc["robot"]
        movers = tuple("far" if m == "far" else (int(m[0]), int(m[1])) for m in doc["movers"])
        return Observation(robot=(int(x), int(y), str(h)), turn=int(doc["turn"]), movers=movers)


class ControllerError(ValueError):
    """A controller file is malformed, or an observation is not one the controller expects."""


@dataclass
class ControllerTables:
    """The tables of a controller (see the module docstring for their meaning)."""

    observations: list[Observation]
    initial_observation: int
    initial_memory: int
    memory_size: int
    update: dict[tuple[int, int], int]
    action: dict[int, int]
    movements: tuple[str, ...] = ("fwd", "left", "right")
    scenario: str = ""
    refinement: str = ""
    game_value: float | None = None
    lifted_value: float | None = None

    def to_json(self) -> dict[str, Any]:
        """Return the JSON document."""
        return {
            "format": FORMAT, "scenario": self.scenario, "refinement": self.refinement,
            "game_value": self.game_value, "lifted_value": self.lifted_value,
            "movements": list(self.movements),
            "observations": [o.to_json() for o in self.observations],
            "initial_observation": self.initial_observation, "initial_memory": self.initial_memory,
            "memory_size": self.memory_size,
            "update": [[m, o, m2] for (m, o), m2 in sorted(self.update.items())],
            "action": [[m, a] for m, a in sorted(self.action.items())],
        }

    @staticmethod
    def from_json(doc: dict[str, Any]) -> "ControllerTables":
        """Return the tables of a JSON document, checking its form."""
        if doc.get("format") != FORMAT:
            raise ControllerError(f"not a symgame controller: format {doc.get('format')!r}, expected {FORMAT!r}")
        try:
            obs = [Observation.from_json(o) for o in doc["observations"]]
            size = int(doc["memory_size"])
            update = {(int(m), int(o)): int(m2) for m, o, m2 in doc["update"]}
            action = {int(m): int(a) for m, a in doc["action"]}
            tables = ControllerTables(
                observations=obs, initial_observation=int(doc["initial_observation"]),
                initial_memory=int(doc["initial_memory"]), memory_size=size, update=update, action=action,
                movements=tuple(doc["movements"]), scenario=doc.get("scenario", ""),
                refinement=doc.get("refinement", ""), game_value=doc.get("game_value"),
                lifted_value=doc.get("lifted_value"),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise ControllerError(f"malformed controller file: {err}") from err
        bad = [m for m in list(action) + [m2 for m2 in update.values()] if not 0 <= m < size]
        if bad:
            raise ControllerError(f"memory state {bad[0]} outside 0..{size - 1}")
        return tables


class Controller:
    """Run a controller: feed it every observation, get R's movement at R's turn."""

    def __init__(self, tables: ControllerTables) -> None:
        self.tables = tables
        self._index = {o: i for i, o in enumerate(tables.observations)}
        self.memory: int | None = None

    @staticmethod
    def load(path: str | Path) -> "Controller":
        """Return the controller stored in a ``symgame-controller/1`` JSON file."""
        try:
            doc = json.loads(Path(path).read_text())
        except json.JSONDecodeError as err:
            raise ControllerError(f"{path}:{err.lineno}:{err.colno}: not JSON: {err.msg}") from None
        if not isinstance(doc, dict):
            raise ControllerError(f"{path}: expected a JSON object, got {type(doc).__name__}")
        return Controller(ControllerTables.from_json(doc))

    def reset(self) -> None:
        """Forget the history: the next observation must be the initial one."""
        self.memory = None

    def step(self, observation: Observation) -> str | None:
        """Take the next observation; return the movement to perform if it is R's turn, else None.

        Raises `ControllerError` for an observation the controller never expects there
        (it cannot happen in the world the controller was synthesised for).
        """
        o = self._index.get(observation)
        if o is None:
            raise ControllerError(f"unknown observation {observation}")
        if self.memory is None:
            if o != self.tables.initial_observation:
                raise ControllerError(f"the first observation must be the initial one, got {observation}")
            self.memory = self.tables.initial_memory
        else:
            nxt = self.tables.update.get((self.memory, o))
            if nxt is None:
                raise ControllerError(f"observation {observation} is not expected in memory state {self.memory}")
            self.memory = nxt
        if observation.turn != 0:
            return None
        a = self.tables.action.get(self.memory)
        if a is None:
            return None  # a goal or collision: nothing left to decide
        return self.tables.movements[a]
