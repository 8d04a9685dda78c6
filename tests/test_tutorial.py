"""docs/tutorial.md runs: every ``$ symgame`` command in it, in order, in an empty folder, and its Python block.

The scenario block is saved as the file its first line names; the commands run in-process
(`symgame.cli.main`) and must exit 0; the Python block (Storm) must print the lifted value
that ``symgame solve`` printed.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from symgame.cli import main

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = (ROOT / "docs" / "tutorial.md").read_text()


@pytest.mark.slow  # about 10 s of CPU: twelve commands, among them a refinement loop
def test_tutorial_commands_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenarios = re.findall(r"```sg\n(.*?)```", TUTORIAL, re.S)
    assert len(scenarios) == 1
    name = re.match(r"// (\S+\.sg):", scenarios[0]).group(1)
    Path(name).write_text(scenarios[0])
    commands = [line[2:] for block in re.findall(r"```console\n(.*?)```", TUTORIAL, re.S)
                for line in block.splitlines() if line.startswith("$ ")]
    assert len(commands) >= 10
    outputs = {}
    for command in commands:
        argv = shlex.split(command)
        assert argv[0] == "symgame", command
        capsys.readouterr()
        assert main(argv[1:]) == 0, command
        outputs[command] = capsys.readouterr().out
    for produced in ("aisle.png", "aisle-view.png", "aisle-values.png", "aisle-strategy.png",
                     "aisle-controller.json", "aisle-run.gif", "aisle.dtmc.prism"):
        assert Path(produced).stat().st_size > 0, produced
    solve = next(out for cmd, out in outputs.items() if cmd.startswith("symgame solve"))
    lifted = re.search(r"^lifted .* ([0-9.]+) +[0-9.]+ +[0-9.]+$", solve, re.M).group(1)
    (code,) = re.findall(r"```python\n(.*?)```", TUTORIAL, re.S)
    exec(compile(code, "docs/tutorial.md", "exec"), {})
    assert capsys.readouterr().out.strip() == f"Storm: {lifted}"
    # the numbers the prose quotes are the ones the commands print
    assert f"({lifted})" in TUTORIAL
    game = re.search(r"^game .* ([0-9.]+) +[0-9.]+ +[0-9.]+$", solve, re.M).group(1)
    assert f"{game})" in TUTORIAL
    synth = next(out for cmd, out in outputs.items() if cmd.startswith("symgame synthesize"))
    assert "found: " in synth and "multi-step (cap 2)" in synth


def test_tutorial_pictures_exist():
    for image in re.findall(r"\]\((images/[^)]+)\)", TUTORIAL):
        assert (ROOT / "docs" / image).is_file(), image
