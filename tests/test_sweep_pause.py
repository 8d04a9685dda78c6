"""symgame sweep when the cluster stops working: paused workers, no workers at all (issue 16).

A SIGSTOP/SIGCONT pause longer than the scheduler's heartbeat timeout makes the scheduler
restart the workers; the sweep must go on and store every case once, without computing
stored cases again (the futures of stored cases are released), and a LocalCluster that closed
its restarted workers for good gets them started again. A cluster where nothing runs
(here: no workers) meets the watchdog: a message and a resubmission, then exit status 2,
never a silent wait.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from symgame.sweep import SweepError, run
from symgame.sweep.store import RESULTS_FILE

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _in_root(monkeypatch):
    monkeypatch.chdir(ROOT)  # spec file names are relative to the working directory


def _stored(out: Path) -> list[tuple]:
    """Return the (key, status, reason) rows stored in ``out`` so far (none before the table exists)."""
    if not (out / RESULTS_FILE).exists():
        return []
    try:
        with sqlite3.connect(out / RESULTS_FILE) as db:
            return db.execute("SELECT key, status, reason FROM cases").fetchall()
    except sqlite3.OperationalError:  # the file is there, its table not yet
        return []


def _signal_all(procs: list[psutil.Process], sig: int) -> None:
    for proc in procs:
        try:
            proc.send_signal(sig)
        except psutil.Error:  # ended meanwhile (a restarted worker, a finished case)
            pass


@pytest.mark.slow
def test_workers_paused_past_the_heartbeat_timeout_then_resumed_store_every_case_once(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "examples/sc1_grid.sg"\n[constants]\nW = [3, 4, 5]\nH = [3, 4]\n')
    out = tmp_path / "out"
    # the scheduler restarts a worker that sent no heartbeat for max(worker-ttl, 10 heartbeat intervals), 5 s here
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL": "2s"}
    sweep = subprocess.Popen([sys.executable, "-m", "symgame.cli", "sweep", str(spec), "--workers", "2", "--out",
                              str(out), "--json", "--progress-every", "1", "--watchdog", "120"], cwd=ROOT, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    paused: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and len(_stored(out)) < 2 and sweep.poll() is None:
            time.sleep(0.1)
        assert sweep.poll() is None and len(_stored(out)) >= 2
        # the Dask worker processes and the case processes they run (the scheduler and the nannies live in the
        # sweep's own process, as in any LocalCluster)
        paused = psutil.Process(sweep.pid).children(recursive=True)
        assert len(paused) >= 2
        _signal_all(paused, signal.SIGSTOP)
        time.sleep(9)
        _signal_all(paused, signal.SIGCONT)
        paused = []
        table_text, err = sweep.communicate(timeout=300)
    finally:
        _signal_all(paused, signal.SIGCONT)
        if sweep.poll() is None:
            sweep.kill()
            sweep.communicate()
    assert sweep.returncode == 0, err
    assert "Worker failed to heartbeat" in err  # the pause did make the scheduler restart the workers
    # before the fix the restarted workers first computed the stored cases again, whose results they held
    assert "lose already computed task" not in err, err
    assert "waiting:" in err  # progress lines while no case finished
    table = json.loads(table_text)
    rows = _stored(out)
    assert len(table) == 6 == len(rows) == len({key for key, _, _ in rows})
    assert all(status == "ok" for _, status, _ in rows), rows


def _zero_worker_cluster():
    """Return (cluster, client): a LocalCluster's scheduler with no workers, where no task ever runs."""
    import dask.distributed as distributed

    cluster = distributed.LocalCluster(n_workers=0, threads_per_worker=1, processes=True, memory_limit=0,
                                       dashboard_address=":0")
    return cluster, distributed.Client(cluster)


def test_watchdog_resubmits_then_fails_with_exit_2_when_nothing_runs(tmp_path):
    cluster, client = _zero_worker_cluster()
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "examples/tiny_3x3.sg"\n[options]\nrefine = ["none", "one-step"]\n')
    try:
        started = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "symgame.cli", "sweep", str(spec), "--scheduler",
                               cluster.scheduler_address, "--out", str(tmp_path / "out"), "--watchdog", "1.5",
                               "--progress-every", "0.5"], capture_output=True, text=True, cwd=ROOT, timeout=120)
        elapsed = time.monotonic() - started
    finally:
        client.close()
        cluster.close()
    err = proc.stderr
    assert proc.returncode == 2, err
    assert "[0/2] waiting: 0 cases on 0 workers, 2 not finished" in err
    assert re.search(r"watchdog: no case finished and no worker was busy with one for \d+ s \(2 cases waiting, "
                     r"0 Dask workers connected\); resubmitting the 2 waiting cases", err), err
    assert "the sweep stalled:" in err and "also after resubmitting them" in err and "continue with --resume" in err
    assert "Traceback" not in err
    assert elapsed < 60
    assert _stored(tmp_path / "out") == []  # nothing computed, nothing stored as failed


@pytest.mark.slow
def test_watchdog_resubmission_runs_when_workers_come_back(tmp_path, capsys):
    cluster, client = _zero_worker_cluster()
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "examples/tiny_3x3.sg"\n')
    seen = []

    def on_wait(status):
        seen.append(status)
        if status["resubmissions"] == 1 and len(cluster.workers) == 0:
            cluster.scale(1)  # a worker arrives after the first resubmission, well within the second period

    try:
        table = run(spec, client, out=tmp_path / "out", report=False, watchdog=20, progress_every=0.5,
                    on_wait=on_wait)
    finally:
        client.close()
        cluster.close()
    assert [r["status"] for r in table] == ["ok"], table
    assert seen[0]["running"] == 0 and seen[0]["workers"] == 0 and seen[-1]["resubmissions"] == 1
    assert capsys.readouterr().err.count("resubmitting the 1 waiting cases") == 1
    assert len(_stored(tmp_path / "out")) == 1


def test_negative_watchdog_seconds_are_refused(tmp_path, capsys):
    from symgame import cli

    assert cli.main(["sweep", "examples/sweep_sc1.toml", "--watchdog", "-1", "--out", str(tmp_path / "o")]) == 2
    assert "--watchdog -1: expected seconds >= 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_api_watchdog_raises_sweep_error(tmp_path, capsys):
    cluster, client = _zero_worker_cluster()
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "examples/tiny_3x3.sg"\n')
    try:
        with pytest.raises(SweepError, match=r"the sweep stalled: no case finished and no worker was busy"):
            run(spec, client, out=tmp_path / "out", report=False, watchdog=1, progress_every=0)
    finally:
        client.close()
        cluster.close()
    assert "resubmitting the 1 waiting cases" in capsys.readouterr().err


@pytest.mark.slow
def test_localcluster_workers_closed_for_good_are_started_again(tmp_path, capsys):
    # What a LocalCluster does to a worker that the scheduler restarted (missed heartbeats) and that did not come
    # back within distributed.deploy.lost-worker-timeout: it closes the worker's nanny and forgets it. With both
    # gone no task could run any more; the sweep starts them again.
    import dask.distributed as distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit=0,
                                       dashboard_address=":0")
    client = distributed.Client(cluster)
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "examples/sc1_grid.sg"\n[constants]\nW = [3, 4]\nH = [3, 4]\n')
    closed = []

    def close_all(row, done, total):
        if not closed:
            for name in list(cluster.workers):
                nanny = cluster.workers.pop(name)
                cluster.sync(nanny.close)
                closed.append(name)

    try:
        table = run(spec, client, out=tmp_path / "out", report=False, watchdog=120, on_case=close_all)
        workers_after = len(cluster.workers)
    finally:
        client.close()
        cluster.close()
    assert len(closed) == 2 and workers_after == 2
    assert "the LocalCluster had closed 2 of its workers" in capsys.readouterr().err
    rows = _stored(tmp_path / "out")
    assert len(table) == 4 == len(rows) == len({key for key, _, _ in rows})
    assert all(status == "ok" for _, status, _ in rows), rows
