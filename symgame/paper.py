"""``symgame paper``: the paper's experiment tables for SC1 to SC5, regenerated in one command.

docs/semantics.md section 9 describes the five scenarios; `CASES` lists the sizes run here
(the paper's sizes up to 50 x 50). Every case is one ``symgame solve --json`` in a fresh
process, so its peak memory (``ru_maxrss`` of that process, from ``os.wait4``) and wall
time are its own, and the table holds exactly what ``symgame solve --json`` prints for it.
The result is ``paper.md`` (a markdown report), ``paper.json`` (every row) and two PNG
plots: ``values.png`` (game, lifted, MDP and naive value against the grid size, one panel
per scenario) and ``cost.png`` (time and peak memory against the game's states, log-log).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from symgame.errors import UnsupportedError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@dataclass(frozen=True)
class Case:
    """One experiment: a scenario file, constant overrides, the refinement and whether to build the MDP."""

    model: str
    label: str
    file: str
    constants: tuple[tuple[str, int], ...] = ()
    refinement: str = "one-step"
    mdp: bool = True
    quick: bool = False
    size: int = 0
    """Grid cells (width x height), the x axis of the value plot."""

    def argv(self) -> list[str]:
        """Return the ``symgame solve`` arguments of this case."""
        out = ["solve", str(EXAMPLES / self.file), "--refine", self.refinement, "--json", "-q"]
        for name, value in self.constants:
            out += ["-c", f"{name}={value}"]
        if not self.mdp:
            out.append("--no-mdp")
        return out

    def command(self) -> str:
        """Return the case as a ``symgame solve`` command line a reader can run."""
        return "symgame " + " ".join(a if a != str(EXAMPLES / self.file) else f"examples/{self.file}"
                                     for a in self.argv())


MDP_MAX_CELLS = 625
"""The fully observable MDP is built up to 625 cells (25 x 25; keeps every process near 1 GB); above, no MDP value."""


def _cases() -> tuple[Case, ...]:
    out: list[Case] = []
    for n in (3, 4, 5, 10, 20, 30, 50):
        out.append(Case("SC1", f"SC1 {n}x{n}", "sc1_grid.sg", (("W", n), ("H", n)), mdp=n * n <= MDP_MAX_CELLS,
                        quick=n <= 10, size=n * n))
    for n in (12, 20, 30):
        out.append(Case("SC2", f"SC2 {n}x{n}", "sc2_cross.sg", (("N", n),), mdp=n * n <= MDP_MAX_CELLS,
                        quick=n == 12, size=n * n))
    for seed in (1, 2, 3):
        out.append(Case("SC3", f"SC3 25x25 seed {seed}", f"sc3_random_s{seed}.sg", size=625))
    out.append(Case("SC4", "SC4 10x20", "sc4_rooms.sg", quick=True, size=200))
    out.append(Case("SC4", "SC4 10x20 cameras", "sc4_rooms_cameras.sg", quick=True, size=200))
    for length in (12, 24, 48):
        out.append(Case("SC5", f"SC5 4x{length} bands", "sc5_corridor.sg", (("L", length),), "regions",
                        quick=length == 12, size=4 * length))
        out.append(Case("SC5", f"SC5 4x{length} components", "sc5_corridor_components.sg", (("L", length),),
                        "components", quick=length == 12, size=4 * length))
    return tuple(out)


CASES: tuple[Case, ...] = _cases()


def run_case_measured(case: Case, timeout: float) -> dict:
    """Run ``case`` in a fresh process; return its ``solve --json`` object, wall time and peak memory.

    The peak resident set is that process's own ``ru_maxrss`` (``os.wait4``). The child
    imports this checkout's symgame (its root first on ``PYTHONPATH``).
    """
    argv = [sys.executable, "-m", "symgame.cli", *case.argv()]
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(
        os.pathsep) if p]))
    row = {"case": case.label, "model": case.model, "refinement": case.refinement, "size": case.size,
           "command": case.command()}
    start = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out_fh, tempfile.TemporaryFile("w+") as err_fh:
        proc = subprocess.Popen(argv, stdout=out_fh, stderr=err_fh, env=env)
        while True:
            pid, status, rusage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - start > timeout:
                proc.kill()
                os.wait4(proc.pid, 0)
                row["error"] = f"stopped after {timeout:g} s"
                return row
            time.sleep(0.02)
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped by wait4: tell Popen
        row["wall_seconds"] = time.perf_counter() - start
        row["peak_mb"] = rusage.ru_maxrss / 1024.0  # Linux reports kilobytes
        out_fh.seek(0)
        err_fh.seek(0)
        text, err = out_fh.read(), err_fh.read()
    if proc.returncode != 0:
        row["error"] = (err.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        return row
    row["solve"] = json.loads(text)
    return row


def _v(m: dict | None) -> str:
    return "-" if m is None else f"{m['value']:.6f}"


def _n(m: dict | None, key: str) -> str:
    return "-" if m is None or m.get(key) is None else f"{m[key]:,}"


def markdown(rows: list[dict], quick: bool, seconds: float, load: float | None = None) -> str:
    """Return the markdown report of ``rows`` (``load``: the machine's 1-minute load average at the start)."""
    lines = ["# symgame: the paper's experiments (SC1-SC5)", "",
             f"{'Quick run (small sizes)' if quick else 'Full run'} of `symgame paper`, {len(rows)} cases, "
             f"{seconds:.0f} s in all. Each case is one `symgame solve --json` in a fresh process (explicit "
             f"engine); times are that process's, memory its peak resident set. Values: game = guaranteed "
             f"lower bound, lifted = exact safety of the game's strategy on the POMDP, MDP = fully observable "
             f"upper bound (built up to {MDP_MAX_CELLS} cells), naive = shortest route ignoring the mover. "
             f"States, choices and transitions are the game's (docs/counting.md)."
             + ("" if load is None else f" Load average of the machine ({os.cpu_count()} cores) when the run "
                f"started: {load:.1f}; times grow with the load, values and sizes do not."), "",
             "| case | refinement | game | lifted | MDP | naive | states | choices | transitions | "
             "game build s | game solve s | wall s | peak MB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "solve" not in r:
            lines.append(f"| {r['case']} | {r.get('refinement', '')} | {r.get('error', '')} |"
                         + " |" * 10)
            continue
        s = r["solve"]
        g = s["game"]
        lines.append(f"| {r['case']} | {r['refinement']} | {_v(g)} | {_v(s['lifted'])} | {_v(s['mdp'])} | "
                     f"{_v(s['naive'])} | {_n(g, 'states')} | {_n(g, 'choices')} | {_n(g, 'transitions')} | "
                     f"{g['build_seconds']:.2f} | {g['solve_seconds']:.2f} | {r['wall_seconds']:.1f} | "
                     f"{r['peak_mb']:.0f} |")
    lines += ["", "Plots: [values.png](values.png) (value against grid cells per scenario), "
              "[cost.png](cost.png) (wall time and peak memory against game states, log-log).", "",
              "Every row can be re-run alone:", "", "```"]
    lines += [r["command"] for r in rows if "command" in r]
    lines += ["```", ""]
    return "\n".join(lines)


def plots(rows: list[dict], out: Path) -> None:
    """Write ``values.png`` and ``cost.png`` for ``rows`` into ``out``."""
    from symgame.viz import require

    mpl = require("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if "solve" in r]
    models = sorted({r["model"] for r in ok})
    fig, axes = plt.subplots(1, len(models), figsize=(3.2 * len(models), 3.4), squeeze=False, dpi=110)
    styles = {"game": ("o-", "0.0"), "lifted": ("s--", "0.35"), "mdp": ("^:", "0.55"), "naive": ("x-.", "0.7")}
    for ax, model in zip(axes[0], models):
        mine = [r for r in ok if r["model"] == model]
        refinements = sorted({r["refinement"] for r in mine})
        categorical = len({r["size"] for r in mine}) == 1  # one grid, several variants (SC3 seeds, SC4 cameras)
        labels = [r["case"].removeprefix(model).strip() for r in mine]
        for k, refinement in enumerate(refinements):
            sel = sorted((r for r in mine if r["refinement"] == refinement), key=lambda r: r["size"])
            for key, (style, colour) in styles.items():
                pts = [((mine.index(r) if categorical else r["size"]), r["solve"][key]["value"])
                       for r in sel if r["solve"].get(key)]
                if not pts:
                    continue
                xs, ys = zip(*pts)
                label = key if len(refinements) == 1 else f"{key} ({refinement})"
                fmt = style[0] if categorical else style
                ax.plot(xs, ys, fmt, color=colour, label=label, markersize=5 if k == 0 else 7,
                        fillstyle="full" if k == 0 else "none", linewidth=1.2 if k == 0 else 0.8)
        if categorical:
            ax.set_xticks(range(len(mine)))
            ax.set_xticklabels(labels, fontsize=7, rotation=20)
            ax.set_xlim(-0.5, len(mine) - 0.5)
            ax.set_xlabel(f"variant ({mine[0]['size']} cells)")
        else:
            ax.set_xscale("log")
            sizes = sorted({r["size"] for r in mine})
            ax.set_xticks(sizes)
            ax.set_xticklabels([str(v) for v in sizes], fontsize=6, rotation=45)
            ax.minorticks_off()
            ax.set_xlabel("grid cells (W x H, log scale)")
        ax.set_title(model)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    axes[0][0].set_ylabel("P [ !collision U goal ]")
    fig.suptitle("Values against grid size (game <= lifted <= MDP)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "values.png")
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.4), dpi=110)
    markers = dict(zip(models, "osD^v"))
    for model in models:
        mine = [r for r in ok if r["model"] == model]
        xs = [r["solve"]["game"]["states"] for r in mine]
        a1.loglog(xs, [r["wall_seconds"] for r in mine], markers[model], color="0.2", label=model, fillstyle="none")
        a2.loglog(xs, [r["peak_mb"] for r in mine], markers[model], color="0.2", label=model, fillstyle="none")
    a1.set_xlabel("game states")
    a1.set_ylabel("wall time of `symgame solve` (s)")
    a2.set_xlabel("game states")
    a2.set_ylabel("peak memory (MB)")
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
    fig.suptitle("Cost against model size (one process per case, log-log)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "cost.png")
    plt.close(fig)


def add_parser(sub) -> None:
    """Register ``symgame paper`` on the CLI's subparsers."""
    p = sub.add_parser("paper", help="regenerate the paper's experiment tables (SC1-SC5) with plots",
                       description="Run symgame solve for the paper's scenarios SC1-SC5 (sizes up to 50 x 50) "
                                   "and write a markdown report, the rows as JSON and PNG plots of values and "
                                   "cost. --quick runs the small sizes only (under two minutes). Needs the viz "
                                   "extra for the plots.")
    p.add_argument("--out", default="paper-results", help="output folder (default: paper-results)")
    p.add_argument("--quick", action="store_true", help="small sizes only")
    p.add_argument("--only", default=None, metavar="TEXT", help="only the cases whose name contains TEXT, e.g. SC1")
    p.add_argument("--timeout", type=float, default=900.0, help="stop a case after this many seconds (default 900)")
    p.add_argument("--replot", action="store_true",
                   help="run nothing: rewrite the report and plots from the paper.json already in --out")


def run(args: argparse.Namespace) -> int:
    """Run ``symgame paper``."""
    from symgame.viz import require

    require("matplotlib")
    if not EXAMPLES.is_dir():
        raise UnsupportedError(f"symgame paper runs the example scenarios of a source checkout, and there is no "
                               f"examples/ folder beside this symgame ({EXAMPLES.parent}): run it from a checkout")
    cases = [c for c in CASES if (c.quick or not args.quick) and (args.only is None or args.only in c.label)]
    if not cases:
        raise UnsupportedError(f"--only {args.only!r}: no case matches; cases: {', '.join(c.label for c in CASES)}")
    out = Path(args.out)
    if args.replot:
        try:
            doc = json.loads((out / "paper.json").read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise UnsupportedError(f"--replot: cannot read {out / 'paper.json'}: {err}") from None
        (out / "paper.md").write_text(markdown(doc["rows"], doc["quick"], doc["seconds"], doc.get("load")))
        plots(doc["rows"], out)
        print(f"rewrote {out / 'paper.md'}, {out / 'values.png'}, {out / 'cost.png'} from {out / 'paper.json'}")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0]
    start = time.perf_counter()
    rows = []
    for case in cases:
        row = run_case_measured(case, args.timeout)
        rows.append(row)
        if "solve" in row:
            g = row["solve"]["game"]
            print(f"{case.label:<26} {case.refinement:<10} game {g['value']:.6f}  lifted "
                  f"{_v(row['solve']['lifted'])}  states {g['states']:>10,}  {row['wall_seconds']:6.1f} s  "
                  f"{row['peak_mb']:7.0f} MB", flush=True)
        else:
            print(f"{case.label:<26} {case.refinement:<10} {row['error']}", flush=True)
    seconds = time.perf_counter() - start
    doc = {"quick": args.quick, "seconds": seconds, "load": load, "rows": rows}
    (out / "paper.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "paper.md").write_text(markdown(rows, args.quick, seconds, load))
    plots(rows, out)
    print(f"wrote {out / 'paper.md'}, {out / 'paper.json'}, {out / 'values.png'}, {out / 'cost.png'} "
          f"({seconds:.0f} s)")
    return 0 if all("solve" in r for r in rows) else 2
