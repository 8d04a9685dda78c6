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
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

FORMAT = "symgame-controller/1"

MAX_FILE_BYTES = 2 * 1024**3
"""Largest controller file read (2 GiB)."""

_HEADINGS = ("N", "E", "S", "W", "-")  # "-": a robot without heading (compass, docs/semantics.md 10.2)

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
        """Return the tables of a JSON document, checking its whole form and every index range.

        What needs the scenario (cells on its grid, the number of movers, the initial
        observation) is checked by `symgame.controller_check.validate_controller`.
        """
        if not isinstance(doc, dict):
            raise ControllerError(f"expected a JSON object, got {type(doc).__name__}")
        if doc.get("format") != FORMAT:
            raise ControllerError(f"not a symgame controller: format {doc.get('format')!r}, expected {FORMAT!r}")
        missing = [k for k in ("scenario", "movements", "observations", "initial_observation", "initial_memory",
                               "memory_size", "update", "action") if k not in doc]
        if missing:
            raise ControllerError(f"malformed controller file: missing field {missing[0]!r}")
        scenario = doc["scenario"]
        if not isinstance(scenario, str) or not scenario.strip():
            raise ControllerError("field 'scenario': expected the scenario text (a non-empty string)")
        refinement = doc.get("refinement", "")
        if not isinstance(refinement, str):
            raise ControllerError(f"field 'refinement': expected a string, got {refinement!r}")
        movements = _list(doc, "movements")
        if not all(isinstance(m, str) for m in movements) or len(set(movements)) != len(movements) or not movements:
            raise ControllerError(f"field 'movements': expected distinct movement names, got {movements!r}")
        observations = [_observation(o, i) for i, o in enumerate(_list(doc, "observations"))]
        if not observations:
            raise ControllerError("field 'observations': the list is empty")
        if len(set(observations)) != len(observations):
            raise ControllerError("field 'observations': an observation is listed twice")
        update_rows = _list(doc, "update")
        action_rows = _list(doc, "action")
        size = _int(doc["memory_size"], "memory_size", 1, len(update_rows) + 1,
                    "every memory state but the initial one is the target of an update entry")
        n_obs = len(observations)
        update: dict[tuple[int, int], int] = {}
        for i, row in enumerate(update_rows):
            m, o, m2 = _row(row, f"update[{i}]", 3)
            key = (_int(m, f"update[{i}][0] (memory)", 0, size - 1), _int(o, f"update[{i}][1] (observation)", 0, n_obs - 1))
            if key in update:
                raise ControllerError(f"field 'update[{i}]': memory {key[0]} and observation {key[1]} appear twice")
            update[key] = _int(m2, f"update[{i}][2] (memory)", 0, size - 1)
        action: dict[int, int] = {}
        for i, row in enumerate(action_rows):
            m, a = _row(row, f"action[{i}]", 2)
            m = _int(m, f"action[{i}][0] (memory)", 0, size - 1)
            if m in action:
                raise ControllerError(f"field 'action[{i}]': memory {m} has two actions")
            action[m] = _int(a, f"action[{i}][1] (movement)", 0, len(movements) - 1)
        return ControllerTables(
            observations=observations,
            initial_observation=_int(doc["initial_observation"], "initial_observation", 0, n_obs - 1),
            initial_memory=_int(doc["initial_memory"], "initial_memory", 0, size - 1),
            memory_size=size, update=update, action=action, movements=tuple(movements), scenario=scenario,
            refinement=refinement, game_value=_probability(doc.get("game_value"), "game_value"),
            lifted_value=_probability(doc.get("lifted_value"), "lifted_value"),
        )


def _list(doc: dict[str, Any], field: str) -> list[Any]:
    value = doc[field]
    if not isinstance(value, list):
        raise ControllerError(f"field {field!r}: expected a list, got {type(value).__name__}")
    return value


def _row(row: Any, where: str, length: int) -> list[Any]:
    if not isinstance(row, list) or len(row) != length:
        raise ControllerError(f"field {where!r}: expected a list of {length} integers, got {row!r}")
    return row


def _int(value: Any, where: str, low: int, high: int, why: str = "") -> int:
    """Return ``value`` if it is an integer (not a bool, not 1.0) in ``low..high``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ControllerError(f"field {where!r}: expected an integer, got {value!r}")
    if not low <= value <= high:
        reason = f" ({why})" if why else ""
        raise ControllerError(f"field {where!r}: {value} is outside {low}..{high}{reason}")
    return value


def _probability(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and 0 <= value <= 1):
        raise ControllerError(f"field {where!r}: expected a probability in [0, 1] or null, got {value!r}")
    return float(value)


def _observation(doc: Any, i: int) -> Observation:
    """Return observation ``i`` of its JSON form, checking every field's type."""
    where = f"observations[{i}]"
    if not isinstance(doc, dict) or not {"robot", "turn", "movers"} <= doc.keys():
        raise ControllerError(f"field {where!r}: expected an object with robot, turn and movers")
    robot = doc["robot"]
    if not isinstance(robot, list) or len(robot) != 3 or robot[2] not in _HEADINGS:
        raise ControllerError(f"field '{where}.robot': expected [x, y, heading] with heading N, E, S, W or -, "
                              f"got {robot!r}")
    big = 2**31
    x, y = (_int(v, f"{where}.robot", 0, big) for v in robot[:2])
    turn = _int(doc["turn"], f"{where}.turn", 0, big)
    movers_doc = doc["movers"]
    if not isinstance(movers_doc, list):
        raise ControllerError(f"field '{where}.movers': expected a list, got {movers_doc!r}")
    movers: list[MoverObservation] = []
    for m in movers_doc:
        if m == "far":
            movers.append("far")
            continue
        if not isinstance(m, list) or len(m) != 2:
            raise ControllerError(f"field '{where}.movers': expected [x, y] or \"far\", got {m!r}")
        movers.append(tuple(_int(v, f"{where}.movers", 0, big) for v in m))  # type: ignore[arg-type]
    return Observation(robot=(x, y, robot[2]), turn=turn, movers=tuple(movers))


class Controller:
    """Run a controller: feed it every observation, get R's movement at R's turn."""

    def __init__(self, tables: ControllerTables) -> None:
        self.tables = tables
        self._index = {o: i for i, o in enumerate(tables.observations)}
        self.memory: int | None = None

    @staticmethod
    def load(path: str | Path) -> "Controller":
        """Return the controller stored in a ``symgame-controller/1`` JSON file.

        Raise `ControllerError` (naming the file) for anything that is not a well-formed
        controller: a special or oversized file, bytes that are not UTF-8, bad JSON (also
        JSON nested too deeply to read), a field of the wrong type or out of range.
        """
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise ControllerError(f"{path}: not a regular file; expected a controller JSON file")
        if info.st_size > MAX_FILE_BYTES:
            raise ControllerError(f"{path}: larger than {MAX_FILE_BYTES:,} bytes (the limit for a controller file)")
        try:
            doc = json.loads(Path(path).read_bytes().decode("utf-8"))
        except UnicodeDecodeError as err:
            raise ControllerError(f"{path}: byte {err.start} is not UTF-8 text") from None
        except json.JSONDecodeError as err:
            raise ControllerError(f"{path}:{err.lineno}:{err.colno}: not JSON: {err.msg}") from None
        except RecursionError:
            raise ControllerError(f"{path}: JSON nested too deeply to be a controller") from None
        if not isinstance(doc, dict):
            raise ControllerError(f"{path}: expected a JSON object, got {type(doc).__name__}")
        try:
            return Controller(ControllerTables.from_json(doc))
        except ControllerError as err:
            raise ControllerError(f"{path}: {err}") from None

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
