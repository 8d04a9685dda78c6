"""The tables of a safety shield and its file format ``symgame-shield/1`` (docs/semantics.md sections 6 to 8).

`symgame.explicit.shield` computes these tables, `symgame.shield.Shield` runs them; the
format is described in `symgame.shield`'s docstring. Here, so that the builder and the
runtime both import it and not each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.controller import Observation

FORMAT = "symgame-shield/1"


class ShieldError(ValueError):
    """A shield file is malformed, or an observation does not fit the shield's memory."""


@dataclass(eq=False)
class ShieldTables:
    """The tables of a shield (see the module docstring for the file form).

    Decision ``k`` is movement ``decisions[k, 1]`` in memory ``decisions[k, 0]`` (sorted);
    the other ``decision_*`` arrays describe it. ``robot_update`` rows are
    ``(m, a, o, m2)``, ``mover_update`` rows ``(m, o, m2)``, both sorted.
    """

    observations: list[Observation]
    block_observation: np.ndarray
    initial_memory: int
    decisions: np.ndarray
    decision_allowed: np.ndarray
    decision_strategy: np.ndarray
    decision_value: np.ndarray
    decision_worst: np.ndarray
    fallback: np.ndarray
    robot_update: np.ndarray
    mover_update: np.ndarray
    movements: tuple[str, ...]
    width: int
    height: int
    threshold: float
    internal_threshold: float
    game_value: float
    guaranteed: float
    refinement: str
    scenario: str = ""

    def to_json(self) -> dict[str, Any]:
        """Return the JSON document."""
        dec = [[int(m), int(a), int(al), int(st), float(v), float(w)] for (m, a), al, st, v, w in
               zip(self.decisions.tolist(), self.decision_allowed, self.decision_strategy, self.decision_value,
                   self.decision_worst)]
        return {
            "format": FORMAT, "scenario": self.scenario, "refinement": self.refinement,
            "threshold": self.threshold, "internal_threshold": self.internal_threshold,
            "game_value": self.game_value, "guaranteed": self.guaranteed,
            "movements": list(self.movements), "grid": [self.width, self.height],
            "observations": [o.to_json() for o in self.observations],
            "memory_observation": self.block_observation.tolist(), "initial_memory": self.initial_memory,
            "decisions": dec, "fallback": self.fallback.tolist(),
            "robot_update": self.robot_update.tolist(), "mover_update": self.mover_update.tolist(),
        }

    @staticmethod
    def from_json(doc: dict[str, Any]) -> "ShieldTables":
        """Return the tables of a JSON document, checking its form."""
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise ShieldError(f"not a symgame shield: format {got!r}, expected {FORMAT!r}")
        try:
            dec = np.asarray(doc["decisions"], dtype=np.float64).reshape(-1, 6)
            tables = ShieldTables(
                observations=[Observation.from_json(o) for o in doc["observations"]],
                block_observation=np.asarray(doc["memory_observation"], dtype=np.int64),
                initial_memory=int(doc["initial_memory"]),
                decisions=dec[:, :2].astype(np.int64), decision_allowed=dec[:, 2] != 0,
                decision_strategy=dec[:, 3] != 0, decision_value=dec[:, 4], decision_worst=dec[:, 5],
                fallback=np.asarray(doc["fallback"], dtype=np.int64),
                robot_update=np.asarray(doc["robot_update"], dtype=np.int64).reshape(-1, 4),
                mover_update=np.asarray(doc["mover_update"], dtype=np.int64).reshape(-1, 3),
                movements=tuple(doc["movements"]), width=int(doc["grid"][0]), height=int(doc["grid"][1]),
                threshold=float(doc["threshold"]), internal_threshold=float(doc["internal_threshold"]),
                game_value=float(doc["game_value"]), guaranteed=float(doc["guaranteed"]),
                refinement=str(doc["refinement"]), scenario=str(doc.get("scenario", "")),
            )
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise ShieldError(f"malformed shield file: {type(err).__name__}: {err}") from None
        n_mem, n_obs = tables.block_observation.size, len(tables.observations)
        mems = np.concatenate([tables.decisions[:, 0], tables.robot_update[:, [0, 3]].ravel(),
                               tables.mover_update[:, [0, 2]].ravel(), [tables.initial_memory]])
        if mems.size and (mems.min() < 0 or mems.max() >= n_mem):
            raise ShieldError(f"a memory state outside 0..{n_mem - 1}")
        obs = np.concatenate([tables.block_observation, tables.robot_update[:, 2], tables.mover_update[:, 1]])
        if obs.size and (obs.min() < 0 or obs.max() >= n_obs):
            raise ShieldError(f"an observation index outside 0..{n_obs - 1}")
        return tables
