"""bench/run.py's cost table: certified against uncertified runs, wall and CPU seconds (issue 11)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _bench():
    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "bench" / "run.py")
    bench = importlib.util.module_from_spec(spec)
    sys.modules["bench_run"] = bench  # its dataclasses look their module up
    spec.loader.exec_module(bench)
    return bench


def test_cost_table_gives_cpu_seconds_and_their_ratio() -> None:
    bench = _bench()
    game = {"solve_seconds": 3.0, "lower": 0.5, "upper": 0.5000009, "iterations": 200, "upper_iterations": 50}
    old = {"solve_seconds": 2.0, "iterations": 180}
    cert = bench.Run("hybrid", 50, True, 12.0, 100.0, {"game": game}, cpu=9.0)
    uncert = bench.Run("hybrid", 50, True, 10.0, 100.0, {"game": old}, cpu=6.0)
    text = bench.cost_table([(cert, uncert)])
    header = [c.strip() for c in text.splitlines()[0].split("|")]
    row = [c.strip() for c in text.splitlines()[2].split("|")]
    assert len(row) == len(header)
    cpu = header.index("end to end CPU s certified")
    assert row[cpu:cpu + 3] == ["9.00", "6.00", "1.50"]
    assert row[header.index("engine")] == "hybrid"


def test_measure_reports_the_child_cpu_time() -> None:
    bench = _bench()
    code, out, _, wall, _, cpu = bench.measure([sys.executable, "-c", "s = 0\nfor i in range(3_000_000): s += i\nprint(s)"])
    assert code == 0 and out.strip() == str(sum(range(3_000_000)))
    assert 0.0 < cpu <= wall + 0.5
