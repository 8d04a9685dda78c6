"""Copy the outputs of an SC3 study sweep into bench/results/ (issue 16, docs/sweep.md).

    python bench/sc3_study_report.py STUDY_DIR [--spec bench/sweeps/sc3_study.toml]

reads STUDY_DIR/results.sqlite (the store of ``symgame sweep bench/sweeps/sc3_study.toml
--out STUDY_DIR``, finished or not), keeps the rows of the spec's cases, and writes
``sc3-sweep-summary.md``, ``sc3-sweep-values.png`` and ``sc3-sweep-cost.png`` into
bench/results/ with `symgame.sweep.report.write_report`; it prints the per-map markdown table
(game / lifted value per refinement) of the maps whose three cases are all stored, for
bench/results/sc3-sweep.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile

from symgame.sweep import load_spec, table_row
from symgame.sweep.report import PLOTS, SUMMARY, write_report
from symgame.sweep.store import ResultStore

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", help="output directory of the study sweep")
    parser.add_argument("--spec", default="bench/sweeps/sc3_study.toml")
    parser.add_argument("--results", default=RESULTS, help="where to write (default: bench/results)")
    args = parser.parse_args()
    spec = load_spec(args.spec)
    keys = {c.key for c in spec.cases}
    store = ResultStore(args.study)
    table = [table_row(r) for r in store.rows() if r["key"] in keys]
    store.close()
    with tempfile.TemporaryDirectory() as tmp:
        write_report(table, tmp, title=f"SC3 study: {len(table)} of {len(spec.cases)} cases stored")
        for name in (SUMMARY, *PLOTS):
            shutil.copy(os.path.join(tmp, name), os.path.join(args.results, f"sc3-sweep-{name}"))
    by_map: dict[str, dict[str, dict]] = {}
    for row in table:
        by_map.setdefault(row["source"], {})[row["options"]["refine"]] = row
    print("| map | one-step | components | regions 9x9 | MDP |")
    print("|---|---|---|---|---:|")
    for source, rows in by_map.items():
        if len(rows) < 3:
            continue
        cells = []
        for ref in ("one-step", "components", "regions"):
            r = rows[ref]
            cells.append(f"failed: {r['reason']}" if r["status"] != "ok" else
                         f"{r['result']['game']['value']:.4f} / {r['result']['lifted']['value']:.4f}")
        mdp = rows["one-step"]["result"]["mdp"]["value"] if rows["one-step"]["status"] == "ok" else float("nan")
        print(f"| {source} | " + " | ".join(cells) + f" | {mdp:.4f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
