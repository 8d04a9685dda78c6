"""``symgame sweep SPEC.toml``: the command-line front end of `symgame.sweep.run`.

Exit status: 0 when the sweep finished (failed cases are rows of the table, not errors);
2 for a malformed spec (``file:line:col: message``, before any case starts), a missing
``sweep`` extra, an output directory that already holds results without ``--resume``, an
unreachable or lost scheduler, or a sweep the watchdog found stalled; 130 when interrupted
(Ctrl-C): the stored cases stay, ``--resume`` continues.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from symgame.sweep import PROGRESS_SECONDS, WATCHDOG_SECONDS  # no Dask needed for these

EXIT_INTERRUPTED = 130

_DESCRIPTION = """\
Run every case of a sweep spec (a TOML file: scenario files and/or seeded SC3 maps, lists of
constants and solve options, per-case time and memory limits; see docs/sweep.md) as Dask tasks,
on a LocalCluster on this machine or on the scheduler given with --scheduler. Each finished case
is stored at once in DIR/results.sqlite; a case over its limits or crashing is stored as failed
and the sweep goes on. At the end DIR gets summary.md, values.png and cost.png.
Needs the sweep extra: pip install 'symgame[sweep]'.
"""


def add_parser(sub: Any) -> None:
    """Add the ``sweep`` subcommand to the subparsers ``sub`` of `symgame.cli.build_parser`."""
    p = sub.add_parser("sweep", help="run many scenarios and options on Dask, resumable",
                       description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", help="sweep spec (TOML)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: start a LocalCluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the LocalCluster (default: the number of cores)")
    p.add_argument("--out", default="sweep-out", metavar="DIR", help="output directory (default: sweep-out)")
    p.add_argument("--resume", action="store_true", help="skip the cases already stored in DIR (ok or failed)")
    p.add_argument("--retry-failed", action="store_true",
                   help="with --resume (implied): compute the cases stored as failed again, replacing their rows")
    p.add_argument("--json", action="store_true", help="print the final table as a JSON list of objects")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line per case, nor while waiting, on stderr (watchdog messages stay)")
    p.add_argument("--watchdog", type=float, default=WATCHDOG_SECONDS, metavar="SECONDS",
                   help="when no case finished and no worker was busy with one for SECONDS, resubmit the waiting "
                        "cases; the next time, stop with exit status 2 (default: %(default)g; 0: off)")
    p.add_argument("--progress-every", type=float, default=PROGRESS_SECONDS, metavar="SECONDS",
                   help="while no case finishes, a progress line every SECONDS (default: %(default)g)")


def run(args: argparse.Namespace) -> int:
    """Run ``symgame sweep``."""
    from symgame.results import UnsupportedError
    from symgame.sweep import SweepError, load_spec, run

    if args.workers is not None and args.workers < 1:
        raise UnsupportedError(f"--workers {args.workers}: expected a positive number of worker processes")
    if args.workers is not None and args.scheduler is not None:
        raise UnsupportedError("--workers sizes the LocalCluster; with --scheduler the cluster has its own workers")
    for name in ("watchdog", "progress_every"):
        if getattr(args, name) < 0:
            raise UnsupportedError(f"--{name.replace('_', '-')} {getattr(args, name):g}: expected seconds >= 0")
    spec = load_spec(args.spec)  # a SpecError (exit 2) before anything starts

    def progress(row: dict[str, Any], done: int, total: int) -> None:
        if args.quiet:
            return
        what = ", ".join(f"{k}={v}" for k, v in {**row["constants"], **row["options"]}.items())
        if row["status"] == "ok":
            game = row["result"]["game"]
            status = "ok" if game is None else f"game {game['value']:.6f}"
        else:
            status = f"FAILED: {row['reason']}"
        print(f"[{done}/{total}] {row['source']} {what}: {status} ({row['seconds'] or 0:.1f} s)",
              file=sys.stderr, flush=True)

    def waiting(status: dict[str, Any]) -> None:
        if args.quiet:
            return
        running = "?" if status["running"] is None else status["running"]
        workers = "?" if status["workers"] is None else status["workers"]
        print(f"[{status['done']}/{status['total']}] waiting: {running} cases on {workers} workers, "
              f"{status['waiting']} not finished; last case finished {status['since_finish']:.0f} s ago",
              file=sys.stderr, flush=True)

    try:
        table = run(spec, out=args.out, resume=args.resume, retry_failed=args.retry_failed, scheduler=args.scheduler, workers=args.workers,
                    on_case=progress, watchdog=args.watchdog, progress_every=args.progress_every, on_wait=waiting)
    except SweepError as err:
        raise UnsupportedError(str(err)) from None
    except KeyboardInterrupt:
        print(f"symgame sweep: interrupted; the finished cases are stored in {args.out}; "
              f"continue with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if args.json:
        print(json.dumps(table, indent=1))
    else:
        failed = sum(r["status"] != "ok" for r in table)
        print(f"{len(table)} cases ({len(table) - failed} ok, {failed} failed); results in {args.out}/results.sqlite, "
              f"summary in {args.out}/summary.md, plots values.png and cost.png")
    return 0
