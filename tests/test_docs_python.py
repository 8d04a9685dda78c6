"""docs/python.md runs: its command, its learning loop (fewer episodes) and the gym extra it names."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shlex

from conftest import ROOT
from symgame.cli import main
from symgame.env import ScenarioEnv, ShieldedEnv
from symgame.shield import Shield

DOC = (ROOT / "docs/python.md").read_text()


def test_doc_shield_command(tmp_path, capsys):
    block = re.findall(r"```\n(.*?)```", DOC, re.S)[0]
    lines = [line.split("#")[0].strip() for line in block.splitlines()]
    assert "pip install 'symgame[gym]'" in lines
    assert 'gym = ["gymnasium' in (ROOT / "pyproject.toml").read_text()
    command = next(line for line in lines if line.startswith("symgame shield"))
    argv = shlex.split(command)[1:]
    argv[argv.index("shield.json")] = str(tmp_path / "shield.json")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        assert main(argv) == 0
    finally:
        os.chdir(cwd)
    doc = json.loads((tmp_path / "shield.json").read_text())
    # the table of the doc quotes this shield's guarantee
    assert f"| sc1 5x5 | 0.8 | 0.9781 | {doc['guaranteed']:.4f} |" in DOC
    # the file drives an environment of the same scenario
    env = ShieldedEnv(ScenarioEnv(ROOT / "examples/sc1_grid.sg", constants={"W": 5, "H": 5}),
                      Shield.load(tmp_path / "shield.json"))
    obs, info = env.reset(seed=0)
    for _ in range(5):
        obs, _, term, trunc, info = env.step(1)
        assert info["shield"]["action"] in info["shield"]["allowed"]
        if term or trunc:
            break


def test_doc_learning_loop_runs():
    code = re.findall(r"```python\n(.*?)```", DOC, re.S)[0]
    assert "EPISODES = 2000" in code
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code.replace("EPISODES = 2000", "EPISODES = 15"), "docs/python.md", "exec"), {})
    finally:
        os.chdir(cwd)
    m = re.fullmatch(r"success rate (\S+), guaranteed (\S+)\n", out.getvalue())
    assert m and 0 <= float(m.group(1)) <= 1 and float(m.group(2)) >= 0.8
