"""docs/tutorial.md runs: every ``$ symgame`` command in it, in order, in an empty folder, and its Python block.

The scenario block is saved as the file its first line names; the commands (parsed by
tests/doc_commands.py) run as written, by the shell, with the checkout first on PYTHONPATH,
and must exit 0; the Python block (Storm) must print the lifted value that ``symgame
solve`` printed.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from doc_commands import commands, run_in_shell

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = (ROOT / "docs" / "tutorial.md").read_text()


def _interval(table: str, model: str) -> tuple[float, float]:
    """Return ``(lower, upper)`` of ``model``'s row of a ``symgame solve`` table (``value [lower, upper]``)."""
    m = re.search(rf"^{model} .* [0-9.]+ \[([0-9.]+), ([0-9.]+)\]", table, re.M)
    assert m, table
    return float(m.group(1)), float(m.group(2))


def _within(rounded: float, interval: tuple[float, float]) -> bool:
    """Whether a number printed with 6 decimals is a rounding of a point of ``interval``."""
    return interval[0] - 5e-7 <= rounded <= interval[1] + 5e-7


@pytest.mark.slow  # eleven commands, among them a refinement loop: 6 minutes on the loaded 2-core machine (2026-12-18)
def test_tutorial_commands_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenarios = re.findall(r"```sg\n(.*?)```", TUTORIAL, re.S)
    assert len(scenarios) == 1
    name = re.match(r"// (\S+\.sg):", scenarios[0]).group(1)
    Path(name).write_text(scenarios[0])
    runs = [c for c in commands("docs/tutorial.md") if c.kind == "run"]
    assert len(runs) >= 10
    outputs = {}
    for command in runs:
        assert command.argv[0] == "symgame", command
        done = run_in_shell(command, tmp_path)
        assert done.returncode == 0, (command, done.stderr[-2000:])
        outputs[command.text] = done.stdout
    for produced in ("aisle.png", "aisle-view.png", "aisle-values.png", "aisle-strategy.png",
                     "aisle-controller.json", "aisle-run.gif", "aisle.dtmc.prism"):
        assert Path(produced).stat().st_size > 0, produced
    solve = next(out for cmd, out in outputs.items() if cmd.startswith("symgame solve"))
    lifted, game = _interval(solve, "lifted"), _interval(solve, "game")
    (code,) = re.findall(r"```python\n(.*?)```", TUTORIAL, re.S)
    capsys.readouterr()
    exec(compile(code, "docs/tutorial.md", "exec"), {})
    storm = re.fullmatch(r"Storm: ([0-9.]+)", capsys.readouterr().out.strip())
    assert storm and _within(float(storm.group(1)), lifted), (storm, lifted)
    # the numbers the prose quotes lie in the intervals the commands print (to their 6 decimals)
    quoted = re.search(r"refinement: ([0-9.]+)\);", TUTORIAL), re.search(r"real POMDP \(([0-9.]+)\)", TUTORIAL)
    assert quoted[0] and _within(float(quoted[0].group(1)), game), (quoted[0], game)
    assert quoted[1] and _within(float(quoted[1].group(1)), lifted), (quoted[1], lifted)
    synth = next(out for cmd, out in outputs.items() if cmd.startswith("symgame synthesize"))
    assert "found: " in synth and "multi-step (cap 2)" in synth


def test_tutorial_pictures_exist():
    for image in re.findall(r"\]\((images/[^)]+)\)", TUTORIAL):
        assert (ROOT / "docs" / image).is_file(), image
