"""Dump the counts and values `symgame solve` reports, for every example and engine.

The restructuring of issue 10 must keep every number: this module computes, for each
example (with small constants) and each engine, the JSON of `SolveResult.to_json` without
the timings, and `test_solve_regression.py` compares it bit for bit with the dump written
before the restructuring (``python tests/solve_dump.py > tests/baselines/solve.json``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import lang
from symgame.engines import get_engine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions

ROOT = Path(__file__).resolve().parent.parent
SMALL = {"W": 4, "H": 4, "N": 6, "L": 5}
"""Constants small enough that every engine (the pure MTBDD one too) runs in a second."""

CASES: list[tuple[str, str]] = [
    (example, refinement)
    for example in ("tiny_3x3.sg", "sc1_grid.sg", "sc2_cross.sg", "sc5_corridor.sg")
    for refinement in ("none", "one-step")
] + [("tiny_3x3.sg", "multi-step"), ("sc5_corridor_components.sg", "components"),
     ("sc5_corridor.sg", "regions")]
ENGINES = ("explicit", "symbolic", "hybrid")


def _strip(d: Any) -> Any:
    """Drop timings (which change run to run) from a `to_json` dict, recursively."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if k != "times" and not k.endswith("_seconds")}
    return d


def dump_case(example: str, refinement: str, engine: str) -> dict[str, Any]:
    """Return the timing-free JSON result of one example under one refinement and engine."""
    path = ROOT / "examples" / example
    names = {n for n, _ in lang.load_file(path).constants}
    scenario = lang.load_file(path, {k: v for k, v in SMALL.items() if k in names})
    opts = SolveOptions(refinement=Refinement(refinement))
    return _strip(get_engine(engine).solve(scenario, opts, silent()).to_json())


def dump_all() -> dict[str, Any]:
    """Return ``{"example/refinement/engine": result}`` for every case."""
    return {f"{ex}/{ref}/{eng}": dump_case(ex, ref, eng) for ex, ref in CASES for eng in ENGINES}


if __name__ == "__main__":
    json.dump(dump_all(), sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
