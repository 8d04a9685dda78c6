"""Sweeps: many independent ``symgame solve`` runs on Dask, stored as they finish, resumable.

A spec (`symgame.sweep.spec`) expands into cases; `run` submits one Dask task per case that is
not stored yet, to the client it is given, or to a scheduler at an address, or to a
`LocalCluster` on this machine, and stores every outcome in the output directory's SQLite file
the moment it arrives (polled every `POLL_SECONDS`; `symgame.sweep.store`). Each case runs in a process of
its own with the spec's time and memory limits (`symgame.sweep.case`): a case over them or
crashing is a failed row with its reason, and the sweep goes on. A Dask worker that dies (or
that the scheduler restarts after missed heartbeats, e.g. after the machine was paused) has
its task rescheduled by the scheduler; a task whose workers keep dying is a failed row too.
A case's future is released once its outcome is stored, so a lost worker never makes the
scheduler compute stored cases again (`_Flight`). A watchdog turns a sweep in which nothing
runs into a resubmission, then into an error, never a silent wait (`run`).
What a case computes is docs/semantics.md section 8 (game, lifted and MDP values).

Needs the ``sweep`` extra (``pip install 'symgame[sweep]'``: dask[distributed], matplotlib).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import CancelledError
from typing import Any

from symgame.errors import SymgameError
from symgame.sweep.spec import Case, Limits, SpecError, SweepSpec, load_spec, parse_spec
from symgame.sweep.store import RESULTS_FILE, ResultStore

__all__ = ["RESULTS_FILE", "Case", "ExtraMissing", "Limits", "SpecError", "SweepError", "SweepSpec", "load_spec", "parse_spec",
           "run", "table_row"]

EXTRA_HINT = "pip install 'symgame[sweep]'"

POLL_SECONDS = 0.2
"""How often the driver looks whether a case has finished."""

CHECK_SECONDS = 1.0
"""How often, while no case finishes, the driver asks the scheduler which cases are running."""

WATCHDOG_SECONDS = 600.0
"""Default of `run`'s ``watchdog``: seconds with no case finished and none running before it acts."""

PAUSED_SECONDS = 10.0
"""A poll's sleep that lasted this long means the driver was paused: the watchdog starts over."""

REVIVE_SECONDS = 30.0
"""The least time between two restarts of a `LocalCluster`'s closed workers (`_Flight.revive`)."""

PROGRESS_SECONDS = 60.0
"""Default of `run`'s ``progress_every``: seconds between two ``on_wait`` calls while no case finishes."""


class SweepError(SymgameError):
    """A sweep cannot run as asked (an output directory in use, an unreachable scheduler)."""


class ExtraMissing(SweepError):
    """A package of the ``sweep`` extra is not installed (named in the message)."""


def require(module: str) -> Any:
    """Import and return ``module``; raise `ExtraMissing` naming the extra if it is absent."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        raise ExtraMissing(f"symgame sweep needs {top}, which is not installed: {EXTRA_HINT}") from None


def table_row(row: dict[str, Any]) -> dict[str, Any]:
    """Return a stored row as a row of the sweep's table (JSON columns decoded)."""
    out = {"key": row["key"], "source": row["source"], "scenario_hash": row["scenario_hash"],
           "constants": json.loads(row["constants"]), "options": json.loads(row["options"]),
           "status": row["status"]}
    if row["status"] == "ok":
        out["result"] = json.loads(row["result"])
    else:
        out["reason"] = row["reason"]
    for name in ("seconds", "peak_memory", "worker", "version", "finished"):
        out[name] = row.get(name)
    return out


def run(spec: SweepSpec | str | os.PathLike[str], client: Any = None, *, out: str | os.PathLike[str] = "sweep-out",
        resume: bool = False, retry_failed: bool = False, scheduler: str | None = None, workers: int | None = None,
        report: bool = True, on_case: Callable[[dict[str, Any], int, int], None] | None = None,
        watchdog: float = WATCHDOG_SECONDS, progress_every: float = PROGRESS_SECONDS,
        on_wait: Callable[[dict[str, Any]], None] | None = None,
        ) -> list[dict[str, Any]]:
    """Run the sweep ``spec`` (a `SweepSpec` or the path of a TOML spec) and return its table.

    The table is a list of dicts, one per case of the spec in the spec's order, with
    ``constants``, ``options``, ``status`` ("ok" or "failed"), ``result`` (the object
    ``symgame solve --json`` prints) or ``reason``, and ``seconds``, ``peak_memory``, ``key``.
    ``client`` is a ``dask.distributed.Client`` to use as it is; without one, ``scheduler``
    (an address such as ``tcp://host:8786``) is connected to, else a `LocalCluster` with
    ``workers`` single-threaded worker processes (default: the number of cores) is started
    and closed afterwards. Cases already in ``out``'s store, ok or failed, are not computed
    again when ``resume`` is true; without it a directory that holds results is refused
    (`SweepError`). ``retry_failed`` (which implies ``resume``) computes the stored failed
    cases again: a failure from a limit is then repeated (raise the limit first), one from a
    lost worker may succeed; each retry replaces its failed row (kept in the ``retried``
    table, see `symgame.sweep.store`).
    ``report`` writes ``summary.md`` and the PNG plots into ``out``. ``on_case(row, done,
    total)`` is called after each stored case.

    While no case finishes, ``on_wait(status)`` is called every ``progress_every`` seconds
    with ``done``, ``total``, ``running`` (cases the scheduler has given to a worker, which
    runs one and holds the next), ``workers`` (connected; both None when the scheduler does
    not answer), ``waiting`` (cases not stored yet), ``since_finish`` and ``since_busy``
    (seconds), ``resubmissions`` (by the watchdog so far). The watchdog: when for
    ``watchdog`` seconds no case finished and no worker was processing one, it says so on
    stderr and submits the waiting cases again; when the same happens once more, it raises
    `SweepError` (the stored cases stay; ``resume`` continues). ``watchdog=0`` turns it off.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    store = ResultStore(out)
    try:
        stored = store.keys()
        if stored and not (resume or retry_failed):
            raise SweepError(f"{store.path} already holds {len(stored)} cases; use --resume (resume=True) to "
                             f"continue that sweep, or another output directory")
        if retry_failed:
            stored -= store.keys("failed")
        distributed = require("dask.distributed")
        positions = {c.key: i for i, c in enumerate(spec.cases)}
        todo = [c for c in spec.cases if c.key not in stored]
        if todo:
            _compute(todo, positions, spec.limits, store, distributed, client, scheduler, workers, on_case,
                     retry_failed, watchdog, progress_every, on_wait)
        keys = set(positions)
        table = [table_row(r) for r in store.rows() if r["key"] in keys]
    finally:
        store.close()
    if report:
        from symgame.sweep.report import write_report

        write_report(table, out)
    return table


class _Flight:
    """The cases in flight: one Dask future per case not stored yet, resubmitted as the watchdog asks.

    A future is released the moment its outcome is stored. Holding it would keep the case's
    result in its worker's memory, and when that worker is lost (killed, or restarted by the
    scheduler after a missed heartbeat, as after a SIGSTOP/SIGCONT pause) the scheduler would
    compute every such already stored case again, first (the oldest tasks have the highest
    priority), while no new case finishes: the sweep looks hung for as long as that takes.
    """

    def __init__(self, client: Any, limits: Limits):
        self.client = client
        self.limits = limits
        self.pending: dict[Any, Case] = {}
        self.attempts: dict[str, int] = {}
        self.revived_at = -REVIVE_SECONDS

    def submit(self, case: Case) -> None:
        """Submit ``case`` as a new task (a fresh key for each resubmission of the same case)."""
        from symgame.sweep.case import run_case

        attempt = self.attempts.get(case.key, 0)
        self.attempts[case.key] = attempt + 1
        key = f"symgame-case-{case.key}" + (f"-{attempt}" if attempt else "")
        payload = {"source": case.source, "text": case.text, "argv": case.solve_argv()}
        future = self.client.submit(run_case, payload, self.limits.seconds, self.limits.memory, key=key, pure=False)
        self.pending[future] = case

    def resubmit(self) -> int:
        """Cancel every pending task and submit its case again; return how many."""
        old = list(self.pending.items())
        self.pending.clear()
        self.client.cancel([f for f, _ in old])
        for _, case in old:
            self.submit(case)
        return len(old)

    def revive(self) -> int:
        """Start again the workers a `LocalCluster` of this process closed for good; return how many.

        After the scheduler restarted a worker (a missed heartbeat), a worker process that does
        not connect again within ``distributed.deploy.lost-worker-timeout`` (15 s; a loaded
        machine takes that long to start one) makes the cluster close its nanny and forget it,
        and nothing starts it again: with all of them gone, no task ever runs. The cluster's
        own spec still names them, so scaling to its size starts them anew (at most once in
        `REVIVE_SECONDS`: starting them takes a while, and they count only once started).
        """
        cluster = getattr(self.client, "cluster", None)
        spec, workers = getattr(cluster, "worker_spec", None), getattr(cluster, "workers", None)
        if not isinstance(spec, dict) or not isinstance(workers, dict) or len(workers) >= len(spec):
            return 0
        if time.monotonic() - self.revived_at < REVIVE_SECONDS:
            return 0
        self.revived_at = time.monotonic()
        lost = len(spec) - len(workers)
        cluster.scale(len(spec))
        return lost

    def running(self) -> tuple[int, int] | None:
        """Return (pending cases a worker is processing, connected workers), or None if the scheduler does not say."""
        try:
            processing = self.client.processing()
        except Exception:  # a lost scheduler: the futures are cancelled and say so
            return None
        keys = {f.key for f in self.pending}
        return sum(1 for tasks in processing.values() for k in tasks if k in keys), len(processing)


def _compute(todo: list[Case], positions: dict[str, int], limits: Limits, store: ResultStore, distributed: Any,
             client: Any, scheduler: str | None, workers: int | None,
             on_case: Callable[[dict[str, Any], int, int], None] | None, retry_failed: bool = False,
             watchdog: float = WATCHDOG_SECONDS, progress_every: float = PROGRESS_SECONDS,
             on_wait: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Submit ``todo`` and store each outcome as it arrives (replacing failed rows if ``retry_failed``).

    Polls the futures every `POLL_SECONDS`; while no case finishes, calls ``on_wait`` every
    ``progress_every`` seconds, and runs the watchdog (see `run`).
    """
    own: list[Any] = []  # what this call started and must close
    lost = False
    try:
        if client is None:
            if scheduler is not None:
                try:
                    client = distributed.Client(scheduler, timeout="10s")
                except OSError as err:
                    raise SweepError(f"cannot connect to the Dask scheduler at {scheduler}: {err}") from None
            else:
                # single-threaded worker processes: a case is one core's work, in its own child process;
                # no worker memory limit, since each case process has its own (spec [limits])
                cluster = distributed.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                                   processes=True, memory_limit=0, dashboard_address=":0")
                own.append(cluster)
                client = distributed.Client(cluster)
            own.insert(0, client)
        flight = _Flight(client, limits)
        for case in todo:
            flight.submit(case)
        done = 0
        now = time.monotonic()
        last_finish = last_active = last_line = last_check = now
        resubmitted = False  # the watchdog resubmitted the waiting cases and nothing happened since
        resubmissions = 0
        while flight.pending:
            finished = [f for f in flight.pending if f.done()]
            for future in finished:
                case = flight.pending.pop(future)
                try:
                    outcome = future.result()
                except (CancelledError, OSError, TimeoutError) as err:
                    # the cluster is gone (scheduler killed, connection lost): the case was not computed, so it
                    # is not stored as failed; --resume computes it later
                    lost = True
                    raise SweepError(f"lost the Dask cluster ({type(err).__name__}: {err}); {done} cases were "
                                     f"stored by this run; continue with --resume") from None
                except Exception as err:  # e.g. KilledWorker: the workers running it died too often
                    outcome = {"status": "failed", "reason": f"{type(err).__name__}: {err}"}
                future.release()  # see _Flight: a stored case's result must not stay on a worker
                done += 1
                row = store.add(case, positions[case.key], outcome, replace_failed=retry_failed)
                if on_case is not None:
                    on_case(table_row(row), done, len(todo))
            now = time.monotonic()
            if finished:
                last_finish = last_active = last_line = now
                resubmitted = False
                continue
            time.sleep(POLL_SECONDS)
            slept, now = time.monotonic() - now, time.monotonic()
            if slept > PAUSED_SECONDS:
                # the driver itself was paused (SIGSTOP, a suspended machine): the workers were too, likely,
                # and get restarted now; that is no stall, so the watchdog starts over
                print(f"symgame sweep: resumed after a pause of {slept:.0f} s", file=sys.stderr, flush=True)
                last_active = now
            if now - last_check < CHECK_SECONDS:
                continue
            last_check = now
            revived = flight.revive()
            if revived:
                print(f"symgame sweep: the LocalCluster had closed {revived} of its workers (restarted, they had not "
                      f"come back in time); starting them again", file=sys.stderr, flush=True)
            state = flight.running()
            if state is not None and state[0] > 0:
                last_active = now
                resubmitted = False
            if on_wait is not None and progress_every > 0 and now - last_line >= progress_every:
                last_line = now
                running, connected = state if state is not None else (None, None)
                on_wait({"done": done, "total": len(todo), "running": running, "workers": connected,
                         "waiting": len(flight.pending), "since_finish": now - last_finish,
                         "since_busy": now - last_active, "resubmissions": resubmissions})
            if watchdog > 0 and now - last_active >= watchdog:
                workers_now = "unknown" if state is None else state[1]
                what = (f"no case finished and no worker was busy with one for {now - last_active:.0f} s "
                        f"({len(flight.pending)} cases waiting, {workers_now} Dask workers connected)")
                if resubmitted:
                    raise SweepError(f"the sweep stalled: {what}, also after resubmitting them; {done} cases were "
                                     f"stored by this run; check the cluster, then continue with --resume")
                n = flight.resubmit()
                print(f"symgame sweep: watchdog: {what}; resubmitting the {n} waiting cases", file=sys.stderr,
                      flush=True)
                resubmitted = True
                resubmissions += 1
                last_active = now
    finally:
        # closing a client that lost its scheduler cancels its reconnection attempt, which Dask logs with a
        # traceback; the SweepError above already says what happened
        quiet = logging.getLogger("distributed.client")
        level = quiet.level
        if lost:
            quiet.setLevel(logging.CRITICAL)
        try:
            for thing in own:
                try:
                    thing.close()
                except Exception:  # closing after an interrupt may fail; the results are already stored
                    print(f"symgame sweep: could not close {type(thing).__name__} cleanly", file=sys.stderr)
        finally:
            quiet.setLevel(level)
