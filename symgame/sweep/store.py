"""The append-only results store of a sweep: one SQLite row per finished case.

Why SQLite and not Parquet: a sweep must store each case the moment it finishes, and lose
nothing when it is killed. SQLite (in Python's standard library, no extra dependency) commits
one row in one transaction, atomically and durably, and a crash leaves the file as of the
last commit. A Parquet file is written whole: appending a row means a new file per case or a
rewrite. The table's primary key is the case key, so a row can never be stored twice, and
only the sweep's driver writes (the workers return their outcomes), so there is one writer.

A stored "ok" row is never changed. A "failed" row is replaced only when a resumed sweep is
asked to retry the failures (``--retry-failed``); the failed attempt it replaces is kept in
the append-only table ``retried`` first, in the same transaction.
"""

from __future__ import annotations

import json
import os
import sqlite3
from typing import Any

__all__ = ["RESULTS_FILE", "ResultStore"]

RESULTS_FILE = "results.sqlite"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS cases (
    key TEXT PRIMARY KEY,          -- hash of scenario text, constants and options (spec.Case.key)
    position INTEGER NOT NULL,     -- the case's place in the spec's order
    source TEXT NOT NULL,          -- scenario file or generator seed
    scenario_hash TEXT NOT NULL,   -- SHA-256 of the scenario text
    constants TEXT NOT NULL,       -- JSON object
    options TEXT NOT NULL,         -- JSON object
    status TEXT NOT NULL,          -- 'ok' or 'failed'
    reason TEXT,                   -- why a case failed
    engine TEXT,
    refinement TEXT,
    game_value REAL, lifted_value REAL, mdp_value REAL, naive_value REAL,
    game_states INTEGER, game_transitions INTEGER, lifted_states INTEGER, mdp_states INTEGER,
    seconds REAL,                  -- wall clock of the case's process
    peak_memory INTEGER,           -- bytes, the case process's peak resident memory
    worker TEXT,
    version TEXT,                  -- symgame version that computed the row
    finished TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    result TEXT                    -- the whole `symgame solve --json` object
)
"""

_RETRIED_SCHEMA = """
CREATE TABLE IF NOT EXISTS retried (
    key TEXT NOT NULL,             -- the case retried (cases.key)
    reason TEXT, seconds REAL, peak_memory INTEGER, worker TEXT, version TEXT,
    finished TEXT NOT NULL,        -- when the failed attempt had finished
    retried TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
)
"""

_COLUMNS = ("key", "position", "source", "scenario_hash", "constants", "options", "status", "reason", "engine",
            "refinement", "game_value", "lifted_value", "mdp_value", "naive_value", "game_states",
            "game_transitions", "lifted_states", "mdp_states", "seconds", "peak_memory", "worker", "version",
            "result")


class ResultStore:
    """The ``results.sqlite`` file of an output directory (created on first use)."""

    def __init__(self, directory: str | os.PathLike[str]):
        os.makedirs(directory, exist_ok=True)
        self.path = os.path.join(os.fspath(directory), RESULTS_FILE)
        self._db = sqlite3.connect(self.path)
        self._db.execute("PRAGMA journal_mode=WAL")  # a reader (the report) never blocks the writer
        self._db.execute("PRAGMA synchronous=FULL")  # a committed row survives a power cut
        self._db.execute(_SCHEMA)
        self._db.execute(_RETRIED_SCHEMA)
        self._db.commit()

    def close(self) -> None:
        """Close the database file."""
        self._db.close()

    def keys(self, status: str | None = None) -> set[str]:
        """Return the keys of the stored cases (only those with ``status`` if given)."""
        if status is None:
            return {k for (k,) in self._db.execute("SELECT key FROM cases")}
        return {k for (k,) in self._db.execute("SELECT key FROM cases WHERE status = ?", (status,))}

    def count(self) -> int:
        """Return the number of stored cases."""
        return self._db.execute("SELECT COUNT(*) FROM cases").fetchone()[0]

    def add(self, case: Any, position: int, outcome: dict[str, Any], *, replace_failed: bool = False,
            ) -> dict[str, Any]:
        """Store ``outcome`` of ``case`` (a `spec.Case`) in one committed transaction; return the row.

        A key already stored is left as it is (``INSERT OR IGNORE``), except that with
        ``replace_failed`` a stored *failed* row is moved to ``retried`` and replaced by this
        outcome (a retry); an "ok" row is never replaced.
        """
        result = outcome.get("result") if outcome.get("status") == "ok" else None

        def model(name: str, field: str) -> Any:
            m = (result or {}).get(name)
            return None if m is None else m.get(field)

        row = {
            "key": case.key, "position": position, "source": case.source, "scenario_hash": case.scenario_hash,
            "constants": json.dumps(case.constants), "options": json.dumps(case.options),
            "status": outcome.get("status", "failed"), "reason": outcome.get("reason"),
            "engine": None if result is None else result.get("engine"),
            "refinement": None if result is None else result.get("refinement"),
            "game_value": model("game", "value"), "lifted_value": model("lifted", "value"),
            "mdp_value": model("mdp", "value"), "naive_value": model("naive", "value"),
            "game_states": model("game", "states"), "game_transitions": model("game", "transitions"),
            "lifted_states": model("lifted", "states"), "mdp_states": model("mdp", "states"),
            "seconds": outcome.get("seconds"), "peak_memory": outcome.get("peak_memory"),
            "worker": outcome.get("worker"), "version": outcome.get("version"),
            "result": None if result is None else json.dumps(result),
        }
        with self._db:  # one transaction: committed on leaving the block
            if replace_failed:
                self._db.execute("INSERT INTO retried (key, reason, seconds, peak_memory, worker, version, finished) "
                                 "SELECT key, reason, seconds, peak_memory, worker, version, finished FROM cases "
                                 "WHERE key = ? AND status = 'failed'", (case.key,))
                self._db.execute("DELETE FROM cases WHERE key = ? AND status = 'failed'", (case.key,))
            self._db.execute(f"INSERT OR IGNORE INTO cases ({', '.join(_COLUMNS)}) "
                             f"VALUES ({', '.join('?' for _ in _COLUMNS)})", [row[c] for c in _COLUMNS])
        return row

    def retried(self) -> list[dict[str, Any]]:
        """Return the failed attempts that retries replaced, oldest first."""
        cur = self._db.execute("SELECT * FROM retried ORDER BY rowid")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def rows(self) -> list[dict[str, Any]]:
        """Return every stored row in the spec's order, as the sweep's table (see `symgame.sweep.table_row`)."""
        cur = self._db.execute(f"SELECT {', '.join(_COLUMNS)}, finished FROM cases ORDER BY position")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]
