"""A safety shield from the solved abstract game, for any agent (docs/semantics.md sections 6 to 8).

At each of R's turns the shield names the movements an agent may take; every agent that
only takes allowed movements, however it chooses among them (greedy, random, learning,
looping), reaches the goal without collision with probability at least
``shield.guaranteed`` on the world POMDP. How the allowed sets are computed (a fixpoint
against the worst obeying agent) is in `symgame.explicit.shield` and docs/python.md.

The shield's memory is the block of the (refined) abstract game, updated by every
observation, as for a controller (`symgame.controller`)::

    shield = Shield.load("shield.json")          # numpy and this module only
    shield.reset()
    allowed = shield.allowed(obs)                 # a set of movement indices
    obs, reward, term, trunc, info = env.step(a)  # a in allowed
    shield.update(obs, a, trace=info["trace"])

``trace`` is the list of observations after R's move and after each mover's move (the
last one is ``obs``); `symgame.env.ScenarioEnv` returns it in ``info``. With the ``none``
and ``one-step`` refinements a block at R's turn is its observation, so ``trace`` may be
left out; the history refinements need it (R may see a mover between two of its turns).

File format ``symgame-shield/1`` (JSON), memories are block numbers::

    {"format": "symgame-shield/1", "scenario": "<scenario text>", "refinement": "one-step",
     "threshold": p, "internal_threshold": tau, "game_value": v, "guaranteed": w,
     "movements": ["fwd", "left", "right"], "grid": [W, H],
     "observations": [{"robot": [x, y, "E"], "turn": 0, "movers": [[x, y], "far"]}, ...],
     "memory_observation": [o per memory], "initial_memory": 0,
     "decisions": [[m, a, allowed, strategy, game value, worst-case value], ...],
     "fallback": [m, ...],
     "robot_update": [[m, a, o, m2], ...], "mover_update": [[m, o, m2], ...]}

This module needs only numpy; building a shield (`Shield.from_scenario`) needs symgame's
solver (`symgame.explicit.shield`, which imports the file format of `symgame.shield_tables`
and not this module).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from symgame.controller import Observation
from symgame.model import Heading
from symgame.shield_tables import FORMAT, ShieldError, ShieldTables

__all__ = ["FORMAT", "Shield", "ShieldError", "ShieldTables", "observation_from_gym"]

def observation_from_gym(obs: Mapping[str, Any], width: int, height: int, turn: int = 0) -> Observation:
    """Return the `Observation` of a `symgame.env.ScenarioEnv` observation (a dict of arrays).

    ``obs["robot"]`` is ``(x, y, heading index)``; ``obs["movers"]`` holds ``y * width + x``
    per mover, or ``width * height`` for "far".
    """
    x, y, h = (int(v) for v in obs["robot"])
    far = width * height
    movers = tuple("far" if int(c) == far else (int(c) % width, int(c) // width) for c in obs["movers"])
    return Observation(robot=(x, y, Heading(h).name), turn=turn, movers=movers)


def _as_observation(obs: Observation | Mapping[str, Any], width: int, height: int) -> Observation:
    return obs if isinstance(obs, Observation) else observation_from_gym(obs, width, height)


class Shield:
    """Run a shield: ``reset``, then per step ``allowed`` and ``update`` (module docstring)."""

    def __init__(self, tables: ShieldTables) -> None:
        self.tables = tables
        self._index = {o: i for i, o in enumerate(tables.observations)}  # one dict entry per observation
        n_obs, n_act = max(len(tables.observations), 1), len(tables.movements)
        order = np.lexsort((tables.decisions[:, 1], tables.decisions[:, 0]))
        self._dec = {name: getattr(tables, name)[order] for name in
                     ("decisions", "decision_allowed", "decision_strategy", "decision_value", "decision_worst")}
        self._dec_mem = self._dec["decisions"][:, 0]
        mems = np.arange(tables.block_observation.size)
        self._dec_lo = np.searchsorted(self._dec_mem, mems).tolist()
        self._dec_hi = np.searchsorted(self._dec_mem, mems, side="right").tolist()
        self._allowed_cache: dict[int, frozenset[int]] = {}  # filled as memories are visited
        self._obs_of = tables.block_observation.tolist()
        ru = tables.robot_update
        key = (ru[:, 0] * n_act + ru[:, 1]) * n_obs + ru[:, 2]
        order = np.argsort(key, kind="stable")
        self._ru_key, self._ru_next = key[order], ru[order, 3]
        mu = tables.mover_update
        key = mu[:, 0] * n_obs + mu[:, 1]
        order = np.argsort(key, kind="stable")
        self._mu_key, self._mu_next = key[order], mu[order, 2]
        self._fallback = np.zeros(tables.block_observation.size, dtype=bool)
        self._fallback[tables.fallback] = True
        # R's-turn memories keyed by observation, if that is a function (none, one-step)
        mem = np.unique(np.concatenate([self._dec_mem, [tables.initial_memory]]))
        obs_of = tables.block_observation[mem]
        self._by_obs: dict[int, int] | None = None
        if np.unique(obs_of).size == obs_of.size:
            self._by_obs = dict(zip(obs_of.tolist(), mem.tolist()))
        self.memory: int = tables.initial_memory
        self.fallback = False
        """Whether the last `allowed` set is a fallback: no movement reached the threshold."""

    # --- construction and files -------------------------------------------------------
    @staticmethod
    def from_scenario(path_or_scenario: Any, threshold: float, constants: Mapping[str, int | str] | None = None,
                      refinement: str | None = None, history_cap: int | None = None,
                      tolerance: float = 1e-8, rule: str = "route") -> "Shield":
        """Build the shield of a scenario file (or `symgame.model.Scenario`) for threshold ``threshold``.

        ``refinement`` defaults to the scenario's ``refine``, else ``one-step``. ``rule`` is the
        start set of the fixpoint (docs/python.md): ``"route"`` or ``"value"``.
        """
        from symgame.explicit.shield import build_shield_tables

        return Shield(build_shield_tables(path_or_scenario, threshold, constants=constants, refinement=refinement,
                                          history_cap=history_cap, tolerance=tolerance, rule=rule))

    def save(self, path: str | Path) -> None:
        """Write the shield as ``symgame-shield/1`` JSON."""
        from symgame.files import write_text  # atomic, like every other output file

        # json.dumps uses the C encoder, json.dump to a file does not
        write_text(str(path), json.dumps(self.tables.to_json(), separators=(",", ":")) + "\n")

    @staticmethod
    def load(path: str | Path) -> "Shield":
        """Return the shield stored in a ``symgame-shield/1`` JSON file."""
        try:
            doc = json.loads(Path(path).read_text())
        except json.JSONDecodeError as err:
            raise ShieldError(f"{path}:{err.lineno}:{err.colno}: not JSON: {err.msg}") from None
        return Shield(ShieldTables.from_json(doc))

    # --- what the shield guarantees ---------------------------------------------------
    @property
    def guaranteed(self) -> float:
        """Return the lower bound on the success probability of every agent that obeys the shield."""
        return self.tables.guaranteed

    @property
    def threshold(self) -> float:
        """Return the threshold ``p`` the shield was built for."""
        return self.tables.threshold

    @property
    def game_value(self) -> float:
        """Return the game value at the initial block (what the game's own strategy guarantees)."""
        return self.tables.game_value

    # --- running ------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new episode at the initial block."""
        self.memory = self.tables.initial_memory
        self.fallback = False

    def _check(self, observation: Observation | Mapping[str, Any]) -> Observation:
        o = _as_observation(observation, self.tables.width, self.tables.height)
        expected = self.tables.observations[self._obs_of[self.memory]]
        if o != expected:
            raise ShieldError(f"observation {o} does not fit the shield's memory (it expects {expected}): "
                              f"call reset() at the start and update() after every step")
        return o

    def _decisions(self) -> slice:
        return slice(self._dec_lo[self.memory], self._dec_hi[self.memory])

    def allowed(self, observation: Observation | Mapping[str, Any]) -> frozenset[int]:
        """Return the movements (indices into ``tables.movements``) allowed at R's turn now.

        Never empty at a decision; `fallback` tells whether it is the fallback (the game
        strategy's movement, a best one, because no movement reaches the threshold).
        Empty only when there is nothing to decide (goal or collision).
        """
        self._check(observation)
        self.fallback = bool(self._fallback[self.memory])
        out = self._allowed_cache.get(self.memory)
        if out is None:
            s = self._decisions()
            out = frozenset(self._dec["decisions"][s, 1][self._dec["decision_allowed"][s]].tolist())
            self._allowed_cache[self.memory] = out
        return out

    def values(self, observation: Observation | Mapping[str, Any]) -> dict[int, tuple[float, float, bool]]:
        """Return per enabled movement ``(game value, worst-case value, allowed)`` at R's turn now."""
        self._check(observation)
        s = self._decisions()
        d = self._dec
        return {int(a): (float(v), float(w), bool(al)) for a, v, w, al in
                zip(d["decisions"][s, 1], d["decision_value"][s], d["decision_worst"][s], d["decision_allowed"][s])}

    def best(self, observation: Observation | Mapping[str, Any]) -> int:
        """Return the allowed movement with the highest worst-case value (the strategy's on ties)."""
        self._check(observation)
        s = self._decisions()
        d = self._dec
        ok = np.flatnonzero(d["decision_allowed"][s])
        if ok.size == 0:
            raise ShieldError("nothing to decide in this observation (goal or collision)")
        key = d["decision_worst"][s][ok] + 1e-12 * d["decision_strategy"][s][ok]
        return int(d["decisions"][s, 1][ok[int(np.argmax(key))]])

    def update(self, observation: Observation | Mapping[str, Any], action: int,
               trace: Sequence[Observation | Mapping[str, Any]] | None = None) -> None:
        """Advance the memory after R took ``action`` and then saw ``observation`` (at its next turn).

        ``trace``: the observations after R's move and after each mover's move (``info["trace"]``
        of `symgame.env.ScenarioEnv`), needed by the history refinements.
        """
        W, H = self.tables.width, self.tables.height
        final = _as_observation(observation, W, H)
        if trace is None:
            if self._by_obs is None:
                raise ShieldError(f"the {self.tables.refinement} shield needs the observations between R's turns: "
                                  f"pass trace=info['trace']")
            o = self._index.get(final)
            m = None if o is None else self._by_obs.get(o)
            if m is None:
                raise ShieldError(f"observation {final} is not one the shield expects at R's turn")
            self.memory = m
            return
        seq = [_as_observation(t, W, H) for t in trace]
        if not seq or seq[-1].robot != final.robot or seq[-1].movers != final.movers:
            raise ShieldError("the trace must end with the observation at R's next turn")
        n_obs, n_act = max(len(self.tables.observations), 1), len(self.tables.movements)
        for k, step in enumerate(seq):
            o = self._index.get(step)
            if o is None:
                raise ShieldError(f"observation {step} is not one the shield knows")
            if k == 0:
                key, keys, nxt = (self.memory * n_act + int(action)) * n_obs + o, self._ru_key, self._ru_next
            else:
                key, keys, nxt = self.memory * n_obs + o, self._mu_key, self._mu_next
            pos = int(np.searchsorted(keys, key))
            if pos >= keys.size or keys[pos] != key:
                raise ShieldError(f"observation {step} is not expected after memory {self.memory}"
                                  + (f" and movement {self.tables.movements[int(action)]}" if k == 0 else ""))
            self.memory = int(nxt[pos])
