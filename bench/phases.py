"""Where the seconds and bytes go: time and peak resident memory per phase of one solve.

Runs ``symgame solve`` in this process with a `Progress` that also samples the resident set
size (``/proc/self/statm``, every 10 ms) and records, per phase, its wall time, the resident
memory when it ends and the peak while it ran. With ``--profile N`` each phase is also run
under cProfile and its N most expensive functions (own time) are printed. The breakdown in
docs/performance.md was measured with this script.

    python bench/phases.py --size 50
    python bench/phases.py --size 100 --no-lift --profile 8
    python bench/phases.py --size 30 --json
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from symgame.progress import Progress  # noqa: E402

_PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_bytes() -> int:
    """Return this process's resident set size in bytes (Linux)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * _PAGE


class MeasuringProgress(Progress):
    """A silent `Progress` that also records peak and final resident memory per phase."""

    def __init__(self, profile: int = 0) -> None:
        super().__init__(stream=None)
        self.peak: dict[str, int] = {}
        self.end: dict[str, int] = {}
        self.profiles: dict[str, str] = {}
        self.cpu: dict[str, float] = {}
        self._profile = profile
        self._current: str | None = None
        self._stop = threading.Event()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def _sample(self) -> None:
        while not self._stop.wait(0.01):
            name = self._current
            if name is not None:
                self.peak[name] = max(self.peak.get(name, 0), rss_bytes())

    def close(self) -> None:
        """Stop the sampling thread."""
        self._stop.set()
        self._sampler.join()

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        outer, self._current = self._current, name
        profiler = cProfile.Profile() if self._profile else None
        cpu0 = time.process_time()
        try:
            with super().phase(name):
                if profiler is not None:
                    profiler.enable()
                try:
                    yield
                finally:
                    if profiler is not None:
                        profiler.disable()
        finally:
            now = rss_bytes()
            self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - cpu0
            self.end[name] = now
            self.peak[name] = max(self.peak.get(name, 0), now)
            self._current = outer
            if profiler is not None:
                out = io.StringIO()
                pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(self._profile)
                self.profiles[name] = out.getvalue()


def main(argv: list[str] | None = None) -> int:
    """Run one measured SC1 solve and print the per-phase table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=30, help="SC1 grid width and height (default 30)")
    ap.add_argument("--scenario", default=str(ROOT / "examples" / "sc1_grid.sg"))
    ap.add_argument("--precision", type=float, default=1e-6)
    ap.add_argument("--no-lift", action="store_true")
    ap.add_argument("--mdp", action="store_true", help="also build and solve the world MDP")
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="print the N top functions per phase")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)

    from lang import load_file
    from symgame.explicit.engine import ExplicitEngine
    from symgame.model import Refinement
    from symgame.results import SolveOptions

    scenario = load_file(args.scenario, {"W": args.size, "H": args.size})
    options = SolveOptions(refinement=Refinement.ONE_STEP, lift=not args.no_lift, mdp=args.mdp, naive=False,
                           precision=args.precision)
    progress = MeasuringProgress(profile=args.profile)
    start_rss = rss_bytes()
    t0, c0 = time.perf_counter(), time.process_time()
    result = ExplicitEngine().solve(scenario, options, progress)
    total, total_cpu = time.perf_counter() - t0, time.process_time() - c0
    progress.close()
    states = result.game.states if result.game else 0
    peak = max(progress.peak.values(), default=start_rss)
    doc = {"size": args.size, "game_states": states,
           "lifted_states": result.lifted.states if result.lifted else None,
           "total_seconds": total, "total_cpu_seconds": total_cpu, "start_mb": start_rss / 2**20, "peak_mb": peak / 2**20,
           "bytes_per_game_state": peak / states if states else None,
           "phases": {name: {"seconds": progress.times[name], "cpu_seconds": progress.cpu.get(name, 0.0), "peak_mb": progress.peak[name] / 2**20,
                             "end_mb": progress.end[name] / 2**20} for name in progress.times}}
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"SC1 {args.size}x{args.size}: {states:,} game states, total {total:.1f} s ({total_cpu:.1f} s CPU), "
          f"peak {doc['peak_mb']:.0f} MB ({doc['bytes_per_game_state'] or 0:.0f} bytes per game state)")
    print(f"{'phase':<14} {'seconds':>8} {'CPU s':>8} {'peak MB':>8} {'end MB':>8}")
    for name, ph in doc["phases"].items():
        print(f"{name:<14} {ph['seconds']:8.2f} {ph['cpu_seconds']:8.2f} {ph['peak_mb']:8.0f} {ph['end_mb']:8.0f}")
    for name, text in progress.profiles.items():
        print(f"\n--- {name} ---")
        print("\n".join(line for line in text.splitlines() if line.strip())[-2000:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
