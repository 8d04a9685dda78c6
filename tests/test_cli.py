"""The ``symgame`` command line: every example checks, solve/strategy output, error handling."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from symgame.cli import main

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.sg"))


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_there_are_examples():
    assert len(EXAMPLES) >= 8


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_passes_check(capsys, path):
    code, out, err = run(capsys, "check", str(path), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["free_cells"] > 0 and summary["visible_pairs"] > 0
    assert summary["movers"] and summary["goal_cells"] >= 1


def test_check_text_summary(capsys):
    code, out, _ = run(capsys, "check", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=7", "-c", "H=5")
    assert code == 0
    assert "7 x 5 (35 free cells" in out
    assert re.search(r"visible pairs\s+\d+", out)


def test_solve_json_has_every_model(capsys):
    code, out, err = run(capsys, "solve", str(ROOT / "examples/tiny_3x3.sg"), "--json", "-q")
    assert code == 0, err
    doc = json.loads(out)
    for key in ("states", "player1_states", "player2_states", "choices", "transitions", "value"):
        assert key in doc["game"]
    for key in ("states", "transitions", "value"):
        assert key in doc["lifted"]
    for key in ("states", "choices", "transitions", "value"):
        assert key in doc["mdp"]
    assert "value" in doc["naive"]
    assert doc["mdp"]["states"] == 290 and doc["mdp"]["choices"] == 506
    assert doc["game"]["value"] == pytest.approx(0.832264, abs=1e-6)
    assert set(doc["times"]) >= {"build game", "solve game", "build mdp", "solve mdp"}
    assert doc["engine"] == "explicit"


def test_solve_without_optional_models_reports_null(capsys):
    code, out, _ = run(capsys, "solve", str(ROOT / "examples/tiny_3x3.sg"), "--json", "-q", "--no-lift", "--no-mdp",
                       "--no-naive", "--refine", "none")
    assert code == 0
    doc = json.loads(out)
    assert doc["lifted"] is None and doc["mdp"] is None and doc["naive"] is None
    assert doc["refinement"] == "none"


def test_solve_table(capsys):
    code, out, _ = run(capsys, "solve", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=4", "-c", "H=4", "-q",
                       "--precision", "1e-8")
    assert code == 0
    assert re.search(r"^game\s+[\d,]+\s+[\d,]+\s+[\d,]+\s+0\.955596 \[0\.955595\d, 0\.955595\d\]", out, re.M)
    assert "stopping rule:" in out and "check: game.lower <= lifted.upper" in out


def test_strategy_file(tmp_path, capsys):
    out_file = tmp_path / "s.json"
    code, out, err = run(capsys, "strategy", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=5", "-c", "H=5",
                         "-o", str(out_file), "-q", "--format", "table")
    assert code == 0, err
    doc = json.loads(out_file.read_text())
    assert doc["format"] == "symgame-strategy/1"
    assert doc["entries"] and {e["action"] for e in doc["entries"]} <= {"fwd", "left", "right"}
    from symgame.strategy import ObservationStrategy

    strat = ObservationStrategy.from_json(doc)
    assert strat.action(((0, 0, "E"), ("far",))) in ("fwd", "left", "right")


@pytest.mark.parametrize("text, where, message", [
    ("grid 3 x 3;\nrobot at (0,0) facing E;\ngoal (5,2);\nmover V at (2,2);\n", ":3:6:", "outside the 3 x 3 grid"),
    ("grid 3 x 3\nrobot at (0,0) facing E;\n", ":2:1:", "expected"),
])
def test_bad_input_exits_2_with_position(tmp_path, capsys, text, where, message):
    f = tmp_path / "bad.sg"
    f.write_text(text)
    code, out, err = run(capsys, "solve", str(f))
    assert code == 2
    assert f"{f}{where}" in err and message in err
    assert "Traceback" not in err
    assert "^" in err


def test_bad_override_exits_2(capsys):
    code, _, err = run(capsys, "check", str(ROOT / "examples/sc1_grid.sg"), "-c", "Q=3")
    assert code == 2 and "unknown constant 'Q'" in err
    code, _, err = run(capsys, "check", str(ROOT / "examples/sc1_grid.sg"), "-c", "W")
    assert code == 2 and "expected NAME=VALUE" in err


def test_missing_file_exits_2(capsys, tmp_path):
    code, _, err = run(capsys, "check", str(tmp_path / "nope.sg"))
    assert code == 2 and "nope.sg" in err


def test_help_explains_the_values():
    out = subprocess.run([sys.executable, "-m", "symgame.cli", "solve", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    assert "guaranteed lower bound" in out.stdout and "--engine" in out.stdout


def test_progress_lines_for_long_phases(capsys, monkeypatch):
    import symgame.cli as cli
    from symgame.progress import Progress

    monkeypatch.setattr(cli, "Progress", lambda stream: Progress(stream=stream, threshold=0.0))
    code, _, err = run(capsys, "solve", str(ROOT / "examples/tiny_3x3.sg"), "--no-mdp")
    assert code == 0
    assert "symgame: build game" in err


def test_strategy_table_refuses_memoryful_refinements(tmp_path, capsys):
    code, _, err = run(capsys, "strategy", str(ROOT / "examples/tiny_3x3.sg"), "-o", str(tmp_path / "t.json"),
                       "--format", "table", "--refine", "multi-step", "-q")
    assert code == 2 and "memoryless" in err


def test_controller_export_and_evaluation_from_the_file_alone(tmp_path, capsys):
    path = tmp_path / "c.json"
    code, out, err = run(capsys, "strategy", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=5", "-c", "H=5",
                         "--refine", "one-step", "-o", str(path), "-q")
    assert code == 0, err
    doc = json.loads(path.read_text())
    assert doc["format"] == "symgame-controller/1" and doc["scenario"].strip()
    code, out, err = run(capsys, "evaluate", str(path), "--json")
    assert code == 0, err
    ev = json.loads(out)
    # both are certified lower bounds: the recorded one to the default precision 1e-6
    assert ev["value"] == pytest.approx(doc["lifted_value"], abs=1e-6)
    assert doc["game_value"] <= ev["value"] + 1e-9


def test_controller_runs_in_a_robot_loop(tmp_path, capsys):
    from symgame.controller import Controller, ControllerError, Observation

    path = tmp_path / "c.json"
    assert run(capsys, "strategy", str(ROOT / "examples/tiny_3x3.sg"), "-o", str(path), "-q")[0] == 0
    c = Controller.load(path)
    first = c.tables.observations[c.tables.initial_observation]
    action = c.step(first)
    assert action in ("fwd", "left", "right")
    with pytest.raises(ControllerError, match="not expected|unknown observation"):
        c.step(Observation((0, 0, "N"), 0, ((1, 1),)))


def test_synthesize_refines_until_the_threshold_is_met(capsys):
    # SC1 6x6 with view 1: the plain game guarantees less than the one-step game
    args = ["synthesize", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=6", "-c", "H=6", "--json", "-q"]
    base = json.loads(run(capsys, "solve", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=6", "-c", "H=6", "--json",
                          "-q", "--refine", "none", "--no-lift", "--no-naive")[1])
    fine = json.loads(run(capsys, "solve", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=6", "-c", "H=6", "--json",
                          "-q", "--refine", "one-step", "--no-lift", "--no-mdp", "--no-naive")[1])
    assert fine["game"]["value"] > base["game"]["value"]
    p = (fine["game"]["value"] + base["game"]["value"]) / 2
    code, out, err = run(capsys, *args, "--threshold", str(p))
    assert code == 0, err
    doc = json.loads(out)
    assert doc["status"] == "found"
    assert doc["steps"][0]["refinement"] == "none" and doc["steps"][0]["game_value"] < p
    assert doc["chosen"]["refinement"] == "one-step" and doc["chosen"]["game_value"] >= p
    assert doc["chosen"]["lifted_value"] >= doc["chosen"]["game_value"] - 1e-9


def test_synthesize_reports_a_threshold_above_the_mdp_value(capsys):
    code, out, _ = run(capsys, "synthesize", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=6", "-c", "H=6",
                       "--threshold", "0.999999", "--json", "-q")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "impossible" and doc["mdp_value"] < 0.999999


def test_synthesize_uses_components_in_the_corridor_and_its_controller_checks_out(tmp_path, capsys):
    # SC5 with L = 24: one-step guarantees about 0.950, components about 0.974
    path = tmp_path / "c.json"
    code, out, err = run(capsys, "synthesize", str(ROOT / "examples/sc5_corridor.sg"), "-c", "L=24",
                         "--threshold", "0.97", "--json", "-q", "-o", str(path))
    assert code == 0, err
    doc = json.loads(out[out.index("{"):])
    assert doc["status"] == "found" and doc["chosen"]["refinement"] == "components"
    assert [s["refinement"] for s in doc["steps"]] == ["none", "one-step", "components"]
    assert all(s["game_value"] < 0.97 for s in doc["steps"][:2])
    code, out, err = run(capsys, "evaluate", str(path), "--json")
    assert code == 0, err
    # both are certified lower bounds: the recorded one to the default precision 1e-6
    assert json.loads(out)["value"] == pytest.approx(doc["chosen"]["lifted_value"], abs=1e-6)


def test_synthesize_respects_the_state_limit(capsys):
    code, out, err = run(capsys, "synthesize", str(ROOT / "examples/sc5_corridor.sg"), "-c", "L=12",
                         "--threshold", "0.995", "--json", "-q", "--max-states", "30000")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["status"] == "not found" and doc["mdp_value"] > 0.995
    assert any(s["refinement"] == "multi-step" and "limit" in (s["skipped"] or "") for s in doc["steps"])
    assert all(s["states"] is None or s["states"] <= 30000 for s in doc["steps"])
    assert doc["chosen"]["game_value"] == max(s["game_value"] for s in doc["steps"] if s["game_value"] is not None)
    assert "undecidable" in doc["message"]


def test_evaluate_rejects_a_broken_file_with_its_position(tmp_path, capsys):
    bad = tmp_path / "c.json"
    bad.write_text('{"format": ')
    code, _, err = run(capsys, "evaluate", str(bad))
    assert code == 2 and f"{bad}:1:" in err and "not JSON" in err


def test_synthesize_with_the_hybrid_engine_takes_the_explicit_engines_steps(capsys, tmp_path):
    args = ["synthesize", str(ROOT / "examples/sc5_corridor.sg"), "-c", "L=12", "--threshold", "0.995", "--json",
            "-q", "--max-states", "30000"]
    docs = {}
    for engine in ("explicit", "hybrid"):
        code, out, err = run(capsys, *args, "--engine", engine)
        assert code == 0, err
        docs[engine] = json.loads(out)
    ex, hy = docs["explicit"], docs["hybrid"]
    assert hy["status"] == ex["status"]
    assert [s["refinement"] for s in hy["steps"]] == [s["refinement"] for s in ex["steps"]]
    for a, b in zip(hy["steps"], ex["steps"]):
        assert (a["game_value"] is None) == (b["game_value"] is None)
        if a["game_value"] is not None:
            assert a["game_value"] == pytest.approx(b["game_value"], abs=1e-6)
            assert a["lifted_value"] == pytest.approx(b["lifted_value"], abs=1e-6)
    out = tmp_path / "c.json"  # -o works with the hybrid engine too: its controller evaluates to its lifted value
    code, _, err = run(capsys, *args[:-2], "--engine", "hybrid", "-o", str(out))
    assert code == 0, err
    code, text, _ = run(capsys, "evaluate", str(out), "--json")
    doc = json.loads(text)
    assert code == 0 and doc["value"] == pytest.approx(doc["recorded_lifted_value"], abs=1e-6)


def test_a_model_above_the_hybrid_memory_limit_is_bad_input_not_a_bug(capsys, monkeypatch):
    import symgame.engines
    from symgame.sizes import resident_memory
    from symgame.symbolic.hybrid import HybridEngine

    # the limit passes the CLI's estimate from the scenario, not the exact counts of the game
    monkeypatch.setattr(symgame.engines, "get_engine",
                        lambda name, limit=None: HybridEngine(max_memory=resident_memory() + 1000))
    code, _, err = run(capsys, "solve", str(ROOT / "examples/tiny_3x3.sg"), "--engine", "hybrid", "-q")
    assert code == 2
    assert "too large" in err and "exact counts of its symbolic construction" in err and "--max-memory" in err


def test_a_hybrid_solve_over_the_memory_limit_is_refused_quickly(capsys):
    import time

    start = time.perf_counter()
    code, _, err = run(capsys, "solve", str(ROOT / "examples/sc1_grid.sg"), "-c", "W=100", "-c", "H=100",
                       "--engine", "hybrid", "--no-mdp", "--no-naive", "--max-memory", "1G", "-q")
    assert code == 2 and time.perf_counter() - start < 10
    assert "hybrid engine" in err and "limit of 1.0 GB (--max-memory)" in err and "--no-lift" in err
