"""The outputs of a sweep: a markdown summary and PNG plots, written from its table.

``summary.md``: per refinement, how many cases ran and failed and the mean / min / max of
the game, lifted and MDP values (docs/semantics.md section 8: game <= lifted <= MDP); then one
line per case. ``values.png``: the distribution of each value per refinement.
``cost.png``: wall time and peak memory of each case against its game's states.
"""

from __future__ import annotations

import os
from typing import Any

__all__ = ["PLOTS", "SUMMARY", "summary_markdown", "write_report"]

SUMMARY = "summary.md"
PLOTS = ("values.png", "cost.png")
_VALUES = ("game", "lifted", "mdp")


def _refinement(row: dict[str, Any]) -> str:
    if row["status"] == "ok":
        return row["result"]["refinement"]
    return str(row["options"].get("refine", "default"))


def _value(row: dict[str, Any], model: str) -> float | None:
    m = row["result"].get(model) if row["status"] == "ok" else None
    return None if m is None else m["value"]


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.4f}"


def summary_markdown(table: list[dict[str, Any]], title: str = "Sweep summary") -> str:
    """Return the markdown summary of ``table`` (the list `symgame.sweep.run` returns)."""
    ok = [r for r in table if r["status"] == "ok"]
    lines = [f"# {title}", "", f"{len(table)} cases: {len(ok)} ok, {len(table) - len(ok)} failed.", ""]
    refinements = sorted({_refinement(r) for r in table})
    lines += ["| refinement | cases | failed | " + " | ".join(f"{v} mean (min - max)" for v in _VALUES) + " |",
              "|---|---:|---:|" + "---|" * len(_VALUES)]
    for ref in refinements:
        rows = [r for r in table if _refinement(r) == ref]
        cells = []
        for model in _VALUES:
            xs = [x for x in (_value(r, model) for r in rows) if x is not None]
            cells.append("-" if not xs else f"{sum(xs) / len(xs):.4f} ({min(xs):.4f} - {max(xs):.4f})")
        failed = sum(r["status"] != "ok" for r in rows)
        lines.append(f"| {ref} | {len(rows)} | {failed} | " + " | ".join(cells) + " |")
    secs = [r["seconds"] for r in table if r.get("seconds") is not None]
    if secs:
        lines += ["", f"Case wall time: total {sum(secs):.1f} s, mean {sum(secs) / len(secs):.2f} s, "
                      f"max {max(secs):.1f} s."]
    lines += ["", "| scenario | constants | options | status | game | lifted | mdp | game states | seconds | "
                  "peak MiB |", "|---|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in table:
        consts = ", ".join(f"{k}={v}" for k, v in r["constants"].items()) or "-"
        opts = ", ".join(f"{k}={v}" for k, v in r["options"].items()) or "-"
        status = "ok" if r["status"] == "ok" else f"failed: {r.get('reason', '')}".replace("|", "/")
        states = f"{r['result']['game']['states']:,}" if r["status"] == "ok" and r["result"].get("game") else "-"
        secs_ = "-" if r.get("seconds") is None else f"{r['seconds']:.1f}"
        mem = "-" if not r.get("peak_memory") else f"{r['peak_memory'] / 2**20:.0f}"
        lines.append(f"| {r['source']} | {consts} | {opts} | {status} | {_fmt(_value(r, 'game'))} | "
                     f"{_fmt(_value(r, 'lifted'))} | {_fmt(_value(r, 'mdp'))} | {states} | {secs_} | {mem} |")
    return "\n".join(lines) + "\n"


def write_report(table: list[dict[str, Any]], out: str | os.PathLike[str], title: str = "Sweep summary") -> list[str]:
    """Write ``summary.md``, ``values.png`` and ``cost.png`` into ``out``; return their paths."""
    from symgame.sweep import require

    os.makedirs(out, exist_ok=True)
    paths = [os.path.join(out, SUMMARY)]
    with open(paths[0], "w") as fh:
        fh.write(summary_markdown(table, title))
    require("matplotlib")
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    ok = [r for r in table if r["status"] == "ok"]
    refinements = sorted({_refinement(r) for r in ok})
    fig, axes = plt.subplots(1, len(_VALUES), figsize=(4 * len(_VALUES), 3.6), sharey=True)
    for ax, model in zip(axes, _VALUES):
        data = [[x for x in (_value(r, model) for r in ok if _refinement(r) == ref) if x is not None]
                for ref in refinements]
        shown = [(ref, d) for ref, d in zip(refinements, data) if d]
        if shown:
            ax.boxplot([d for _, d in shown], tick_labels=[ref for ref, _ in shown])
        ax.set_title(f"{model} value")
        ax.tick_params(axis="x", labelrotation=30)
    axes[0].set_ylabel("P [ !collision U goal ]")
    fig.tight_layout()
    paths.append(os.path.join(out, PLOTS[0]))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(9, 3.6))
    for ref in refinements:
        rows = [r for r in ok if _refinement(r) == ref and r["result"].get("game")]
        states = [r["result"]["game"]["states"] for r in rows]
        ax_t.scatter(states, [r["seconds"] for r in rows], s=12, label=ref)
        ax_m.scatter(states, [(r["peak_memory"] or 0) / 2**20 for r in rows], s=12, label=ref)
    for ax, label in ((ax_t, "wall time per case [s]"), (ax_m, "peak memory per case [MiB]")):
        ax.set_xlabel("game states")
        ax.set_ylabel(label)
        if ok:
            ax.set_xscale("log")
    if refinements:
        ax_t.legend(fontsize=8)
    fig.tight_layout()
    paths.append(os.path.join(out, PLOTS[1]))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
