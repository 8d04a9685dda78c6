"""The README's scenario block loads and its commands are the tested ones (its shell blocks run in tests/test_doc_commands.py)."""

from __future__ import annotations

import re
from pathlib import Path

import lang

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_readme_scenario_block_loads():
    blocks = [b for b in re.findall(r"```\n(.*?)```", README, re.S) if b.lstrip().startswith("// SC1")]
    assert blocks, "the README shows a scenario"
    s = lang.load_string(blocks[0], "README.md")
    assert s.width == 10 and s.cameras and s.regions


def test_readme_quick_start_and_test_commands():
    assert "pip install . && symgame solve examples/sc1_grid.sg" in README
    assert "pip install '.[test]' && pytest" in README
    assert "pip install '.[test]' && pytest" in (ROOT / ".ci" / "run").read_text()


def test_architecture_names_files_that_exist():
    """docs/architecture.md stays true: every file or folder it names is in the repository."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    named = set(re.findall(r"`((?:symgame|lang|tests)/[\w/.]+?)(?:::\w+)?`", text))
    assert len(named) >= 10
    missing = sorted(n for n in named if not (ROOT / n).exists())
    assert missing == []
