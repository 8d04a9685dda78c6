"""``symgame paper``: its table holds what ``symgame solve --json`` prints for the same cases."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from symgame.cli import main
from symgame.paper import CASES

ROOT = Path(__file__).resolve().parent.parent


def _solve_json(case, capsys) -> dict:
    capsys.readouterr()
    assert main(case.argv()) == 0
    return json.loads(capsys.readouterr().out)


def _check_rows(rows: list[dict], capsys, cases) -> None:
    assert [r["case"] for r in rows] == [c.label for c in cases]
    for row, case in zip(rows, cases):
        want = _solve_json(case, capsys)
        got = row["solve"]
        for model in ("game", "lifted", "mdp", "naive"):
            if want[model] is None:
                assert got[model] is None, (case.label, model)
                continue
            for key in ("states", "choices", "transitions"):
                assert got[model][key] == want[model][key], (case.label, model, key)
            assert got[model]["value"] == pytest.approx(want[model]["value"], abs=1e-12), (case.label, model)
        assert row["peak_mb"] > 10 and row["wall_seconds"] > 0


def test_paper_quick_one_case_matches_solve(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--quick", "--only", "SC1 3x3", "--out", str(out)]) == 0
    doc = json.loads((out / "paper.json").read_text())
    cases = [c for c in CASES if c.label == "SC1 3x3"]
    _check_rows(doc["rows"], capsys, cases)
    report = (out / "paper.md").read_text()
    row = doc["rows"][0]["solve"]
    assert f"| SC1 3x3 | one-step | {row['game']['value']:.6f} | {row['lifted']['value']:.6f} |" in report
    from PIL import Image

    for name in ("values.png", "cost.png"):
        assert Image.open(out / name).size[0] > 300
    # --replot redraws from the JSON alone
    (out / "paper.md").unlink()
    assert main(["paper", "--replot", "--out", str(out)]) == 0
    assert (out / "paper.md").read_text() == report


def test_paper_bad_only_is_exit_2(tmp_path, capsys):
    assert main(["paper", "--only", "SC9", "--out", str(tmp_path)]) == 2
    assert "no case matches" in capsys.readouterr().err


@pytest.mark.slow
def test_paper_quick_matches_solve(tmp_path, capsys, monkeypatch):
    # the README's command, in an empty folder
    monkeypatch.chdir(tmp_path)
    readme = (ROOT / "README.md").read_text()
    assert "symgame paper --quick --out paper-quick" in readme
    out = tmp_path / "paper-quick"
    assert main(["paper", "--quick", "--out", "paper-quick"]) == 0
    doc = json.loads((out / "paper.json").read_text())
    assert doc["seconds"] < 120 * 3  # two minutes on an idle machine; the shared test machine is slower
    _check_rows(doc["rows"], capsys, [c for c in CASES if c.quick])


def test_committed_full_run_is_linked_and_complete():
    results = ROOT / "bench" / "results" / "paper-2026-12-18"
    doc = json.loads((results / "paper.json").read_text())
    assert not doc["quick"] and [r["case"] for r in doc["rows"]] == [c.label for c in CASES]
    assert all("solve" in r for r in doc["rows"])
    readme = (ROOT / "README.md").read_text()
    assert "bench/results/paper-2026-12-18/paper.md" in readme
