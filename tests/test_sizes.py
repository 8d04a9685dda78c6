"""The size guard (symgame/sizes.py, docs/limits.md): memory estimates, --max-memory, refusals."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import lang
from symgame import sizes
from symgame.cli import main
from symgame.engines import choose_engine
from symgame.errors import ModelTooLarge
from symgame.explicit.engine import ExplicitEngine
from symgame.progress import silent
from symgame.results import SolveOptions

ROOT = Path(__file__).resolve().parent.parent
SC1 = str(ROOT / "examples" / "sc1_grid.sg")

# Runs one symgame command in a child and prints its exit status, wall and CPU seconds and peak
# RSS in bytes (ru_maxrss of that child alone, in KiB on Linux), so other tests' children do not
# count. Time limits are on CPU seconds: the wall time of a shared machine varies with its load.
_MEASURE = """
import json, resource, subprocess, sys, time
start = time.monotonic()
proc = subprocess.run([sys.executable, "-m", "symgame.cli", *sys.argv[1:]], capture_output=True, text=True)
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"code": proc.returncode, "seconds": time.monotonic() - start, "out": proc.stdout,
                  "err": proc.stderr, "peak": usage.ru_maxrss * 1024, "cpu": usage.ru_utime + usage.ru_stime}))
"""


def measure(*argv: str) -> dict:
    """Return exit status, wall and CPU time, stdout, stderr and peak memory of ``symgame argv``."""
    proc = subprocess.run([sys.executable, "-c", _MEASURE, *argv], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    return json.loads(proc.stdout)


def sc1(n: int) -> lang.Scenario:
    return lang.load_file(SC1, {"W": str(n), "H": str(n)})


@pytest.mark.parametrize("text,expected", [("4G", 4 * 1024**3), ("512M", 512 * 1024**2), ("2.5GB", int(2.5 * 1024**3)),
                                           ("1e9", 10**9), ("64KiB", 64 * 1024), ("1T", 1024**4)])
def test_parse_memory(text, expected):
    assert sizes.parse_memory(text) == expected


@pytest.mark.parametrize("text", ["", "abc", "-1G", "0", "nan", "inf", "G", "1e30"])
def test_parse_memory_refuses(text):
    with pytest.raises(ValueError, match="--max-memory"):
        sizes.parse_memory(text)


def test_percentage_is_of_the_available_memory(monkeypatch):
    monkeypatch.setattr(sizes, "available_memory", lambda: 1000)
    assert sizes.parse_memory("50%") == 500
    assert sizes.default_max_memory() == 800


def test_available_memory_takes_the_smallest_limit(monkeypatch):
    total = sizes.available_memory()
    assert 0 < total
    with open("/proc/meminfo") as f:
        mem_total = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemTotal:"))
    assert total <= mem_total
    room = {"/sys/fs/cgroup/memory.max": 3 * 1024**3, "/sys/fs/cgroup/memory.current": 1024**3}
    monkeypatch.setattr(sizes, "_read_int", lambda path: room.get(path))
    assert sizes.available_memory() == min(total, 2 * 1024**3)  # the cgroup's room: 3 GB - 1 GB used
    room["/sys/fs/cgroup/memory.max"] = None  # 'max': no limit
    assert sizes.available_memory() <= mem_total


@pytest.mark.parametrize("n", [6, 9])
def test_estimates_are_above_the_counts_of_sc1(n):
    scenario = sc1(n)
    result = ExplicitEngine().solve(scenario, SolveOptions(mdp=True, naive=False), silent())
    est = sizes.estimate_memory(scenario, "explicit", naive=False)
    assert result.game.states <= est.game_states <= 3 * result.game.states
    assert result.lifted.states <= est.lifted_states
    assert result.mdp.states <= est.mdp_states <= 3 * result.mdp.states
    without = sizes.estimate_memory(scenario, "explicit", lift=False, mdp=False, naive=False)
    assert without.lifted_states == without.mdp_states == without.naive_states == 0
    assert without.peak_bytes <= est.peak_bytes


def test_memory_estimate_grows_with_the_grid_and_refinement():
    small, large = sc1(20), sc1(100)
    assert sizes.estimate_memory(small, "explicit").peak_bytes < sizes.estimate_memory(large, "explicit").peak_bytes
    one = sizes.estimate_memory(small, "explicit", refinement="one-step")
    multi = sizes.estimate_memory(small, "explicit", refinement="multi-step", history_cap=5)
    assert multi.game_states > one.game_states


def test_check_memory_refuses_with_the_estimate_and_what_to_change():
    est = sizes.estimate_memory(sc1(100), "explicit", naive=False)
    with pytest.raises(ModelTooLarge) as info:
        sizes.check_memory(est, 4 * 1024**3, from_default=False)
    message = str(info.value)
    assert "game ~" in message and "4.0 GB" in message and "--max-memory" in message
    assert "--no-mdp" in message and "--no-lift" in message and "smaller grid" in message
    sizes.check_memory(est, est.peak_bytes)  # exactly at the limit: accepted


def test_auto_picks_by_the_memory_estimate():
    scenario = sc1(10)
    engine, reason = choose_engine("auto", scenario, SolveOptions(), 10 * 1024**3)
    assert engine.name == "explicit" and "estimate" in reason
    engine, reason = choose_engine("auto", scenario, SolveOptions(), 1024)
    assert engine.name == "explicit" and "no engine's estimate" in reason
    explicit = sizes.estimate_memory(scenario, "explicit").peak_bytes
    hybrid = sizes.estimate_memory(scenario, "hybrid").peak_bytes
    if hybrid < explicit:  # the hybrid engine is chosen exactly when only its estimate fits
        engine, _ = choose_engine("auto", scenario, SolveOptions(), (hybrid + explicit) // 2)
        assert engine.name == "hybrid"


def test_cli_refuses_sc1_1000_fast_and_small():
    r = measure("solve", SC1, "-c", "W=1000", "-c", "H=1000")
    assert r["code"] == 2, r["err"]
    assert "too large" in r["err"] and "Traceback" not in r["err"]
    assert r["cpu"] < 10 and r["peak"] < 1024**3, r


def test_cli_refuses_by_memory_estimate_with_exit_2():
    r = measure("solve", SC1, "-c", "W=100", "-c", "H=100")  # the world MDP alone would need > 100 GB
    assert r["code"] == 2, r["err"]
    assert r["err"].startswith("symgame: estimate: game ~"), r["err"]
    assert "--no-mdp" in r["err"] and "too large" in r["err"]
    assert r["cpu"] < 10 and r["peak"] < 1024**3, r


def test_cli_max_memory(capsys):
    assert main(["solve", SC1, "--max-memory", "1M", "-q"]) == 2
    err = capsys.readouterr().err
    assert "more than the limit of 1 MB (--max-memory)" in err and not err.startswith("symgame: estimate")
    assert main(["solve", SC1, "--max-memory", "lots"]) == 2
    assert "--max-memory lots: expected a positive size" in capsys.readouterr().err
    assert main(["solve", SC1, "--max-memory", "8G", "--no-mdp", "--no-naive"]) == 0
    out, err = capsys.readouterr()
    assert "game" in out and "limit 8.0 GB" in err.splitlines()[0]


def test_check_says_the_size_before_allocating_per_cell_arrays():
    r = measure("check", SC1, "-c", "W=100000")
    assert r["out"].startswith(f"{SC1}: size: up to 8,000,000,000,000 world states"), r["out"]
    assert r["code"] == 2 and "visible cell pairs" in r["err"]
    assert r["peak"] < 400 * 1024**2 and r["cpu"] < 10, r
    r = measure("check", SC1, "--json")
    assert r["code"] == 0
    estimate = json.loads(r["out"])["size_estimate"]
    assert estimate["world_states_bound"] == 100 * 4 * 100 * 2 and estimate["game_states"] > 0


def test_estimates_are_above_every_baseline_count():
    """Every example and refinement of tests/baselines/solve.json: each estimate is at least the real count."""
    from tests.solve_dump import SMALL

    baseline = json.loads((ROOT / "tests" / "baselines" / "solve.json").read_text())
    checked = 0
    for key, result in baseline.items():
        example, refinement, engine = key.split("/")
        if engine != "explicit":
            continue
        path = ROOT / "examples" / example
        names = {n for n, _ in lang.load_file(path).constants}
        scenario = lang.load_file(path, {k: v for k, v in SMALL.items() if k in names})
        est = sizes.estimate_memory(scenario, "explicit", refinement=refinement, history_cap=scenario.history_cap)
        assert result["game"]["states"] <= est.game_states, key
        assert result["lifted"]["states"] <= est.lifted_states, key
        assert result["mdp"]["states"] <= est.mdp_states, key
        assert result["naive"]["states"] <= est.naive_states, key
        checked += 1
    assert checked >= 10
