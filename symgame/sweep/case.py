"""One sweep case in a process of its own, with its own time and memory limits.

The Dask task `run_case` starts ``python -m symgame.sweep.case`` for the case and watches it:
a case that runs past its seconds or its memory is killed and recorded as failed, and so is
one that crashes (a signal, an exit without a result); the Dask worker itself survives, so
the sweep goes on. The child computes exactly what ``symgame solve --json`` prints
(`symgame.cli.solve_json`; docs/semantics.md section 8).

Memory is limited twice: ``RLIMIT_DATA`` (the process's heap and anonymous mappings, where
numpy arrays and CUDD tables live) makes an allocation over the limit fail in the child,
and the parent samples the child's resident memory every `POLL_SECONDS` and kills it above
the limit (a backstop for memory the data limit does not count).
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

__all__ = ["POLL_SECONDS", "run_case"]

POLL_SECONDS = 0.05
"""How often the parent looks at the child's elapsed time and resident memory."""

_ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
"""A case is one core's work; parallelism comes from the Dask workers."""


def run_case(case: dict[str, Any], seconds: float, memory: int) -> dict[str, Any]:
    """Run one case in a child process and return its outcome (never raises for a failed case).

    ``case`` holds ``source``, ``text``, ``argv`` (the ``symgame solve`` arguments after the
    file name). The outcome has ``status`` ("ok" or "failed"), ``result`` (the solve JSON) or
    ``reason``, ``seconds`` (wall clock), ``peak_memory`` (bytes) and ``worker`` (host:pid).
    """
    import psutil  # a dependency of dask.distributed, so present wherever this task runs

    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="symgame-case-") as tmp:
        out_path, err_path = os.path.join(tmp, "result.json"), os.path.join(tmp, "stderr.txt")
        with open(err_path, "w") as err:
            proc = subprocess.Popen([sys.executable, "-m", "symgame.sweep.case", out_path, str(memory)],
                                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=err,
                                    env={**os.environ, **_ONE_THREAD})
            assert proc.stdin is not None
            proc.stdin.write(json.dumps(case).encode())
            proc.stdin.close()
            reason, peak = _watch(proc, psutil, seconds, memory)
        elapsed = time.perf_counter() - started
        outcome: dict[str, Any] = {"seconds": elapsed, "worker": f"{os.uname().nodename}:{os.getpid()}"}
        if reason is None and proc.returncode == 0 and os.path.exists(out_path):
            with open(out_path) as fh:
                child = json.load(fh)
            outcome.update(child)
            outcome["peak_memory"] = max(peak, child.get("peak_memory", 0))
            return outcome
        if reason is None:
            reason = _crash_reason(proc.returncode, err_path)
        outcome.update(status="failed", reason=reason, peak_memory=peak)
        return outcome


def _watch(proc: subprocess.Popen, psutil: Any, seconds: float, memory: int) -> tuple[str | None, int]:
    """Wait for ``proc``; kill it past ``seconds`` or ``memory``; return (reason or None, peak RSS)."""
    deadline = time.monotonic() + seconds
    peak = 0
    try:
        ps = psutil.Process(proc.pid)
    except psutil.Error:
        ps = None
    while True:
        try:
            proc.wait(timeout=POLL_SECONDS)
            return None, peak
        except subprocess.TimeoutExpired:
            pass
        try:
            rss = ps.memory_info().rss if ps is not None else 0
        except psutil.Error:
            rss = 0
        peak = max(peak, rss)
        if rss > memory:
            proc.kill()
            proc.wait()
            return f"memory limit exceeded: resident memory {rss / 2**20:.0f} MiB > {memory / 2**20:.0f} MiB", peak
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            return f"time limit exceeded: still running after {seconds:g} s", peak


def _crash_reason(returncode: int, err_path: str) -> str:
    """Return why a child ended without a result: its signal or status and its last stderr line."""
    with open(err_path, errors="replace") as fh:
        lines = [line.strip() for line in fh.read().splitlines() if line.strip()]
    last = lines[-1] if lines else "no message"
    if returncode < 0:
        name = signal.Signals(-returncode).name if -returncode in signal.Signals._value2member_map_ else -returncode
        return f"crashed: killed by signal {name} ({last})"
    return f"crashed: exit status {returncode} ({last})"


def own_peak_memory() -> int:
    """Return this process's peak resident memory in bytes, counted since its ``exec``.

    Not ``getrusage().ru_maxrss``: Linux carries the high-water mark of the process image that
    ``exec`` replaced into it, and `subprocess` starts the child with ``vfork`` from the Dask
    worker, so ``ru_maxrss`` would be at least the worker's own peak (a 70 MB case started by a
    worker that once held 400 MB reported 474 MB). ``VmHWM`` in ``/proc/self/status`` belongs to
    the address space ``exec`` created. Elsewhere ``ru_maxrss`` is the best there is (bytes on
    macOS, KiB on other systems).
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024  # kB
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024


def _exit_with_parent() -> None:
    """End this process when its parent (the Dask worker) dies, so no orphan computes on."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _child(out_path: str, memory: int) -> int:
    """Run the case read from stdin and write its outcome to ``out_path`` (the child's main)."""
    _exit_with_parent()
    _, hard = resource.getrlimit(resource.RLIMIT_DATA)
    if hard == resource.RLIM_INFINITY or memory < hard:
        resource.setrlimit(resource.RLIMIT_DATA, (memory, hard))
    case = json.load(sys.stdin)
    import lang
    from symgame import __version__
    from symgame.cli import build_parser, solve_json, with_regions

    outcome: dict[str, Any] = {"version": __version__}
    try:
        args = build_parser().parse_args(["solve", case["source"], *case["argv"]])
        constants = {k: v for k, v in (c.split("=", 1) for c in args.const)}
        scenario = with_regions(lang.load_string(case["text"], case["source"], constants), args)
        outcome.update(status="ok", result=solve_json(args, scenario))
    except MemoryError:
        outcome.update(status="failed", reason="memory limit exceeded: an allocation failed (MemoryError)")
    except lang.LanguageError as err:
        outcome.update(status="failed", reason=f"bad input: {err.header()}")
    except Exception as err:  # a case's failure is data of the sweep, not the end of it
        outcome.update(status="failed", reason=f"{type(err).__name__}: {err}")
    outcome["peak_memory"] = own_peak_memory()
    with open(out_path, "w") as fh:
        json.dump(outcome, fh)
    return 0


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1], int(sys.argv[2])))
