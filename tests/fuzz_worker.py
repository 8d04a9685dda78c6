"""A worker process for the fuzz tests: runs symgame commands on inputs, one case at a time.

The test starts this module in a subprocess with memory and CPU limits
(``resource.setrlimit``) and sends it cases as JSON lines on stdin::

    {"command": "check" | "evaluate", "data": "<base64 of the file's bytes>", "args": [...]}

For each case it writes the input to a temporary file, runs ``symgame.cli.main`` in this
process (stdout and stderr captured) under a wall-clock alarm, and answers one JSON line
``{"rc": exit status, "out": ..., "err": ..., "seconds": ...}``; ``rc`` is ``"timeout"`` when the alarm
fired and ``"memory"`` on a MemoryError. Running many cases in one process keeps a few
hundred of them within seconds (an interpreter start with numpy, scipy and lark takes ~1 s).
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import os
import signal
import sys
import tempfile
import time


class _Timeout(BaseException):
    """The case ran past its time budget (a BaseException: nothing in symgame may catch it)."""


def _alarm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise _Timeout()


def run_case(case: dict, seconds: float, directory: str) -> dict:
    """Run one case and return its outcome."""
    from symgame.cli import main

    suffix = ".sg" if case["command"] != "evaluate" else ".json"
    path = os.path.join(directory, "case" + suffix)
    with open(path, "wb") as handle:
        handle.write(base64.b64decode(case["data"]))
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc: int | str = main([case["command"], path, *case.get("args", [])])
            except SystemExit as exit_:  # argparse errors
                rc = exit_.code if isinstance(exit_.code, int) else 2
    except _Timeout:
        rc = "timeout"
    except MemoryError:
        rc = "memory"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    return {"rc": rc, "out": out.getvalue()[-2000:], "err": err.getvalue()[-2000:],
            "seconds": time.perf_counter() - start}


def serve() -> None:
    """Answer cases from stdin until it closes."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    answers = os.fdopen(os.dup(1), "w")
    import symgame.cli  # noqa: F401 - import once, before the first case's alarm

    with tempfile.TemporaryDirectory() as directory:
        answers.write(json.dumps({"ready": True}) + "\n")
        answers.flush()
        for line in sys.stdin:
            answers.write(json.dumps(run_case(json.loads(line), seconds, directory)) + "\n")
            answers.flush()


if __name__ == "__main__":
    serve()
