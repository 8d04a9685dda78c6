"""Benchmark: SC1 N x N with every engine side by side, against Storm, in one run.

Each configuration runs in a fresh process (``symgame solve ... --json``), so its peak
memory (``ru_maxrss`` of that child) and wall time are its own; a run is stopped after
``--timeout`` seconds or when its resident memory passes ``--mem-limit-gb``, and the table
says so. Every size runs once as the end-to-end pipeline (game, strategy, lifted chain)
and, up to ``--mdp-max``, once more with the fully observable MDP bound. The pure symbolic
engine (MTBDD value iteration) runs end to end up to ``--symbolic-max``. For the sizes of
``--build-sizes`` every engine also builds the game alone (no solving), which shows what
the construction needs in time and memory where the end-to-end runs do not finish. As the
reference, the same
world MDP is exported to PRISM (``symgame export --format prism-mdp``) and built and solved
by Storm (stormpy) in another fresh process; and the paper's / PRISM-games' published
figures for the game are printed beside ours (quoted, not re-run: PRISM-games is not
installable from the package registries this project uses).

    python bench/run.py                       # N = 10 .. 200, every engine, one-step (about 25 minutes)
    python bench/run.py --sizes 10 20 --engines explicit --build-sizes --no-storm
    python bench/run.py --out bench/results.md --plot bench/results.png
    python bench/run.py --sizes 10 20 --engines explicit --build-sizes --no-storm --precision 1e-6
    python bench/run.py --sizes 50 --engines explicit hybrid --build-sizes --no-storm --mdp-max 0 \
        --uncertified /tmp/old-checkout      # + the cost of certification against an older checkout

Every value is certified (docs/certified.md): the table gives the width of the game's and the
lifted chain's interval and the sweeps of their lower and upper iterates. With
``--uncertified CHECKOUT`` (a checkout of symgame from before certification, e.g.
``git archive ac2a416 | tar -x -C /tmp/old``), every end-to-end run of an engine other than
symbolic at a size of ``--cost-sizes`` (default 50 100) is repeated right after with that
checkout's code (``PYTHONPATH=CHECKOUT``, its own ``--tolerance`` default), and a second
table gives the certified and the uncertified game solve and end-to-end times side by side.

Writes a Markdown table (stdout, and ``--out``) and optionally a PNG plot.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "sc1_grid.sg"

QUOTED = {
    30: "PRISM-games 3.2.5: 981 s, 7.6 GB (351,870 states), as measured for the issue on this machine",
    50: "paper (PRISM-games): 355 s build + 3963 s solve",
}

STORM_SCRIPT = r"""
import sys, time, json, stormpy
t0 = time.perf_counter()
prog = stormpy.parse_prism_program(sys.argv[1])
props = stormpy.parse_properties('Pmax=? [ !"collision" U "goal" ]', prog)
model = stormpy.build_model(prog, props)
t1 = time.perf_counter()
res = stormpy.model_checking(model, props[0])
t2 = time.perf_counter()
print(json.dumps({"states": model.nr_states, "choices": model.nr_choices, "transitions": model.nr_transitions,
                  "value": res.get_value(model.initial_states[0]), "build": t1 - t0, "solve": t2 - t1}))
"""


@dataclass
class Run:
    """One measured configuration."""

    engine: str
    size: int
    ok: bool
    wall: float
    peak_mb: float
    doc: dict = field(default_factory=dict)
    error: str = ""
    cpu: float = 0.0
    """CPU seconds of the child (user + system): on a loaded machine steadier than ``wall``."""


BUILD_SCRIPT = r"""
import json, sys, time
from lang import load_file
from symgame.model import Refinement
from symgame.world import build_world
engine, path, size, refine = sys.argv[1], sys.argv[2], int(sys.argv[3]), Refinement(sys.argv[4])
t0 = time.perf_counter()
world = build_world(load_file(path, {"W": size, "H": size}))
if engine == "explicit":
    from symgame.world.cells import cell_tables
    from symgame.explicit.game import build_abstract_game
    c = build_abstract_game(world, cell_tables(world), refine).counts
    nodes = None
else:
    from symgame.symbolic.construct import build_game, model_counts, symbolic_world
    game = build_game(symbolic_world(world, refinement=refine))
    c = model_counts(game)
    nodes = {"bdd_nodes": int(game.relation.dag_size), "add_nodes": int(game.transitions.dag_size())}
print(json.dumps({"player1_states": c.player1_states, "player2_states": c.player2_states, "choices": c.choices,
                  "transitions": c.transitions, "seconds": time.perf_counter() - t0, "nodes": nodes}))
"""


def _rss_mb(pid: int) -> float:
    """Return the resident memory of process ``pid`` in MB (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def measure(cmd: list[str], timeout: float | None = None, mem_limit_mb: float | None = None,
            env: dict[str, str] | None = None, cwd: Path | None = None) -> tuple[int, str, str, float, float, float]:
    """Run ``cmd`` (in ``env`` and ``cwd``, default this process's); return (status, stdout, stderr, wall seconds,
    peak RSS in MB of the child, CPU seconds of the child).

    The child is killed after ``timeout`` seconds (status -1, "timeout" in stderr) or when
    its resident memory passes ``mem_limit_mb`` (status -2), checked ten times a second.
    """
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, cwd=cwd)
        reason = ""
        try:
            while True:
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                if pid:
                    break
                elapsed = time.perf_counter() - start
                if timeout is not None and elapsed > timeout:
                    reason = f"stopped after the time limit of {timeout:.0f} s"
                elif mem_limit_mb is not None and _rss_mb(proc.pid) > mem_limit_mb:
                    reason = f"stopped at the memory limit of {mem_limit_mb / 1024:.0f} GB"
                if reason:
                    proc.send_signal(signal.SIGKILL)
                    _, status, usage = os.wait4(proc.pid, 0)
                    break
                time.sleep(0.1)
        except KeyboardInterrupt:
            proc.kill()
            raise
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        cpu = usage.ru_utime + usage.ru_stime
        if reason:
            return (-1 if "time" in reason else -2), "", reason, wall, usage.ru_maxrss / 1024.0, cpu
        code = os.waitstatus_to_exitcode(status)
        return code, out.read().decode(), err.read().decode(), wall, usage.ru_maxrss / 1024.0, cpu


@dataclass(frozen=True)
class Limits:
    """Per-run limits of the benchmark."""

    timeout: float | None = None
    mem_limit_mb: float | None = None


def run_symgame(engine: str, size: int, refine: str, mdp: bool, limits: Limits = Limits(),
                precision: float | None = None, checkout: Path | None = None) -> Run:
    """Solve SC1 size x size with ``engine`` in a fresh process (game, lifted, and the MDP if asked).

    ``checkout``: run that checkout's code instead (``PYTHONPATH``), without ``--precision``,
    which an uncertified checkout does not know.
    """
    cmd = [sys.executable, "-m", "symgame.cli", "solve", str(SCENARIO), "-c", f"W={size}", "-c", f"H={size}",
           "--engine", engine, "--refine", refine, "--json", "-q", "--no-naive"] + ([] if mdp else ["--no-mdp"])
    if precision is not None and checkout is None:
        cmd += ["--precision", repr(precision)]
    env, cwd = None, None
    if checkout is not None:  # `python -m` puts the working directory first on sys.path: run there
        env, cwd = {**os.environ, "PYTHONPATH": str(checkout)}, checkout
    code, out, err, wall, peak, cpu = measure(cmd, limits.timeout, limits.mem_limit_mb, env=env, cwd=cwd)
    if code != 0:
        return Run(engine, size, False, wall, peak, error=err.strip().splitlines()[-1] if err.strip() else f"exit {code}",
                   cpu=cpu)
    return Run(engine, size, True, wall, peak, json.loads(out), cpu=cpu)


def run_build(engine: str, size: int, refine: str, limits: Limits = Limits()) -> Run:
    """Build (not solve) the SC1 game with ``engine``'s construction in a fresh process."""
    kind = "explicit" if engine == "explicit" else "symbolic"  # hybrid and symbolic share the construction
    cmd = [sys.executable, "-c", BUILD_SCRIPT, kind, str(SCENARIO), str(size), refine]
    code, out, err, wall, peak, _ = measure(cmd, limits.timeout, limits.mem_limit_mb)
    if code != 0:
        return Run(kind, size, False, wall, peak, error=err.strip().splitlines()[-1] if err.strip() else f"exit {code}")
    return Run(kind, size, True, wall, peak, json.loads(out))


def run_storm(size: int) -> Run:
    """Export the world MDP of SC1 size x size and build + solve it with Storm in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mdp.prism"
        code, _, err, _, _, _ = measure([sys.executable, "-m", "symgame.cli", "export", str(SCENARIO), "-c", f"W={size}",
                                      "-c", f"H={size}", "--format", "prism-mdp", "-o", str(path)])
        if code != 0:
            return Run("storm", size, False, 0.0, 0.0, error=err.strip()[-200:])
        code, out, err, wall, peak, _ = measure([sys.executable, "-c", STORM_SCRIPT, str(path)])
        if code != 0:
            return Run("storm", size, False, wall, peak, error=err.strip()[-200:])
        return Run("storm", size, True, wall, peak, json.loads(out))


def _fmt(x: float | int | None, digits: int = 2) -> str:
    if x is None:
        return "-"
    if isinstance(x, int):
        return f"{x:,}"
    return f"{x:.{digits}f}"


def _width(model: dict | None) -> str:
    """Return ``upper - lower`` of a model's certified interval ("-" without one)."""
    if model is None or model.get("upper") is None or model.get("lower") is None:
        return "-"
    return f"{model['upper'] - model['lower']:.1e}"


def _sweeps(model: dict | None) -> str:
    """Return the lower / upper sweep counts of a model ("-" where not recorded)."""
    if model is None or "iterations" not in model:
        return "-"
    return f"{model['iterations']} / {model.get('upper_iterations', '-')}"


def table(runs: list[Run], storm: list[Run], builds: list[Run] = ()) -> str:
    """Return the Markdown table of all runs."""
    lines = ["| N | engine | game states (P1 / P2) | game choices | game transitions | game value | lifted value | "
             "game width | game sweeps L / U | lifted width | lifted sweeps L / U | "
             "game build s | game solve s | lifted build+solve s | MDP states | MDP value | MDP build+solve s | "
             "total wall s | peak MB | nodes |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        if not r.ok:
            lines.append(f"| {r.size} | {r.engine} | failed: {r.error} | | | | | | | | | | | | | {_fmt(r.wall)} | "
                         f"{_fmt(r.peak_mb, 0)} | |")
            continue
        g, lft, m = r.doc["game"], r.doc.get("lifted"), r.doc.get("mdp")
        nodes = "-"
        if "bdd_nodes" in g or "add_nodes" in g:
            nodes = f"BDD {g.get('bdd_nodes', '-')}, ADD {g.get('add_nodes', '-')}"
        lines.append(
            f"| {r.size} | {r.doc.get('engine', r.engine)} | {_fmt(g['player1_states'])} / {_fmt(g['player2_states'])} | "
            f"{_fmt(g['choices'])} | {_fmt(g['transitions'])} | {g['value']:.6f} | "
            f"{'-' if lft is None else format(lft['value'], '.6f')} | {_width(g)} | {_sweeps(g)} | "
            f"{_width(lft)} | {_sweeps(lft)} | {_fmt(g['build_seconds'])} | "
            f"{_fmt(g['solve_seconds'])} | {'-' if lft is None else _fmt(lft['build_seconds'] + lft['solve_seconds'])} | "
            f"{'-' if m is None else _fmt(m['states'])} | {'-' if m is None else format(m['value'], '.6f')} | "
            f"{'-' if m is None else _fmt(m['build_seconds'] + m['solve_seconds'])} | "
            f"{_fmt(r.wall)} | {_fmt(r.peak_mb, 0)} | {nodes} |")
    if storm:
        lines += ["", "Reference: Storm (stormpy) on the exported world MDP, fresh process per size:", "",
                  "| N | MDP states | MDP choices | MDP value | build s | solve s | total wall s | peak MB |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in storm:
            if not r.ok:
                lines.append(f"| {r.size} | failed: {r.error} | | | | | {_fmt(r.wall)} | {_fmt(r.peak_mb, 0)} |")
                continue
            d = r.doc
            lines.append(f"| {r.size} | {_fmt(d['states'])} | {_fmt(d['choices'])} | {d['value']:.6f} | {_fmt(d['build'])} | "
                         f"{_fmt(d['solve'])} | {_fmt(r.wall)} | {_fmt(r.peak_mb, 0)} |")
    quoted = [f"- N = {n}: {text}" for n, text in QUOTED.items() if any(r.size == n for r in runs)]
    if builds:
        lines += ["", "Construction only (the game's reachable part and its exact counts, no solving; the hybrid "
                  "engine uses the symbolic construction), fresh process per run:", "",
                  "| N | construction | game states (P1 / P2) | game transitions | build s | total wall s | peak MB | nodes |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in builds:
            if not r.ok:
                lines.append(f"| {r.size} | {r.engine} | failed: {r.error} | | | {_fmt(r.wall)} | {_fmt(r.peak_mb, 0)} | |")
                continue
            d = r.doc
            nodes = "-" if not d.get("nodes") else f"BDD {d['nodes']['bdd_nodes']}, ADD {d['nodes']['add_nodes']}"
            lines.append(f"| {r.size} | {r.engine} | {_fmt(d['player1_states'])} / {_fmt(d['player2_states'])} | "
                         f"{_fmt(d['transitions'])} | {_fmt(d['seconds'])} | {_fmt(r.wall)} | {_fmt(r.peak_mb, 0)} | {nodes} |")
    if quoted:
        lines += ["", "Published figures for the same game (quoted, not re-run here):", ""] + quoted
    return "\n".join(lines)


def cost_table(pairs: list[tuple[Run, Run]]) -> str:
    """Return the Markdown table of certified against uncertified runs (``pairs``: certified, uncertified)."""
    lines = ["| N | engine | game width | game sweeps L / U | game solve s certified | uncertified | ratio | "
             "end to end s certified | uncertified | ratio | end to end CPU s certified | uncertified | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for cert, old in pairs:
        if not (cert.ok and old.ok):
            why = cert.error if not cert.ok else f"uncertified: {old.error}"
            lines.append(f"| {cert.size} | {cert.engine} | failed: {why} | | | | | | | | | | |")
            continue
        g, h = cert.doc["game"], old.doc["game"]
        solve_ratio = g["solve_seconds"] / h["solve_seconds"] if h["solve_seconds"] > 0 else float("nan")
        cpu_ratio = cert.cpu / old.cpu if old.cpu > 0 else float("nan")
        lines.append(f"| {cert.size} | {cert.engine} | {_width(g)} | {_sweeps(g)} | {_fmt(g['solve_seconds'])} | "
                     f"{_fmt(h['solve_seconds'])} ({h.get('iterations', '-')} sweeps) | {solve_ratio:.2f} | "
                     f"{_fmt(cert.wall)} | {_fmt(old.wall)} | {cert.wall / old.wall:.2f} | "
                     f"{_fmt(cert.cpu)} | {_fmt(old.cpu)} | {cpu_ratio:.2f} |")
    return "\n".join(lines)


def plot(runs: list[Run], path: Path) -> None:
    """Write a PNG of total wall time and peak memory per engine over N."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for engine in sorted({r.engine for r in runs}):
        # the end-to-end runs only (the runs that add the MDP bound would double the points)
        rs = sorted((r for r in runs if r.engine == engine and r.ok and r.doc.get("mdp") is None), key=lambda r: r.size)
        if not rs:
            continue
        ax1.plot([r.size for r in rs], [r.wall for r in rs], marker="o", label=engine)
        ax1.set_title("game, strategy and lifting, end to end")
        ax2.plot([r.size for r in rs], [r.peak_mb for r in rs], marker="o", label=engine)
    for ax, label in ((ax1, "total wall time (s)"), (ax2, "peak memory (MB)")):
        ax.set_xlabel("N (SC1 N x N)")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return the exit status."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 30, 50, 100, 200])
    p.add_argument("--engines", nargs="+", default=["explicit", "hybrid", "symbolic"],
                   help="engines to compare (default: explicit hybrid symbolic)")
    p.add_argument("--refine", default="one-step")
    p.add_argument("--symbolic-max", type=int, default=10,
                   help="largest N the pure symbolic engine solves end to end (default 10: MTBDD value "
                        "iteration takes minutes there already)")
    p.add_argument("--build-sizes", type=int, nargs="*", default=[100, 200],
                   help="sizes at which every engine also builds the game without solving (default 100 200)")
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per run before it is stopped (default 900)")
    p.add_argument("--mem-limit-gb", type=float, default=20.0,
                   help="resident memory per run before it is stopped (default 20 GB of this machine's 24)")
    p.add_argument("--no-storm", action="store_true", help="skip the Storm reference")
    p.add_argument("--storm-max", type=int, default=30, help="largest N for the Storm reference (default 30)")
    p.add_argument("--mdp-max", type=int, default=30,
                   help="largest N for which symgame also builds the explicit world MDP (default 30)")
    p.add_argument("--precision", type=float, default=None,
                   help="width of the certified intervals (default: symgame's, 1e-6)")
    p.add_argument("--uncertified", type=Path, default=None,
                   help="a checkout of symgame from before certification: repeat the runs of --cost-sizes with it")
    p.add_argument("--cost-sizes", type=int, nargs="*", default=[50, 100],
                   help="sizes at which --uncertified repeats the end-to-end runs (default 50 100)")
    p.add_argument("--out", type=Path, help="also write the Markdown table here")
    p.add_argument("--plot", type=Path, help="write a PNG plot here")
    args = p.parse_args(argv)
    limits = Limits(args.timeout, args.mem_limit_gb * 1024.0)
    runs: list[Run] = []
    storm: list[Run] = []
    builds: list[Run] = []
    pairs: list[tuple[Run, Run]] = []

    def text_so_far() -> str:
        text = table(runs, storm, builds)
        if pairs:
            text += ("\n\nCost of certification: the same runs with the uncertified checkout "
                     f"{args.uncertified}, each right after the certified one:\n\n" + cost_table(pairs))
        return text

    def save() -> None:
        if args.out:  # keep what is measured so far, in case a large size does not finish
            args.out.write_text(text_so_far() + "\n")

    for n in args.sizes:
        for engine in args.engines:
            if engine == "symbolic" and n > args.symbolic_max:
                runs.append(Run(engine, n, False, 0.0, 0.0, error=f"not run: N > --symbolic-max {args.symbolic_max}"))
                continue
            # the end-to-end pipeline (game, strategy, lifting), and separately with the MDP bound
            print(f"bench: {engine} N={n} ...", file=sys.stderr, flush=True)
            runs.append(run_symgame(engine, n, args.refine, False, limits, args.precision))
            if args.uncertified is not None and n in args.cost_sizes and engine != "symbolic":
                print(f"bench: {engine} N={n} uncertified ({args.uncertified}) ...", file=sys.stderr, flush=True)
                pairs.append((runs[-1], run_symgame(engine, n, args.refine, False, limits, None, args.uncertified)))
            if n <= args.mdp_max and engine != "symbolic":
                print(f"bench: {engine} N={n} with the MDP ...", file=sys.stderr, flush=True)
                runs.append(run_symgame(engine, n, args.refine, True, limits, args.precision))
            save()
        if n in args.build_sizes:
            for kind in dict.fromkeys("explicit" if e == "explicit" else "symbolic" for e in args.engines):
                print(f"bench: {kind} construction N={n} ...", file=sys.stderr, flush=True)
                builds.append(run_build(kind, n, args.refine, limits))
                save()
        if not args.no_storm and n <= args.storm_max:
            print(f"bench: storm N={n} ...", file=sys.stderr, flush=True)
            storm.append(run_storm(n))
            save()
    text = text_so_far()
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    if args.plot:
        plot(runs, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
