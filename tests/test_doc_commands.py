"""The shell blocks of README.md and docs/tutorial.md are executed, not only searched for strings.

Their commands come from tests/doc_commands.py. Every ``symgame`` command is parsed by the
CLI's own parser (a synopsis: every option it shows exists); install commands name extras
that pyproject.toml defines; the README's commands run as written, by the shell, in a
temporary folder holding a copy of examples/, with the checkout first on PYTHONPATH
(tests/conftest.py). The tutorial's commands run in order in tests/test_tutorial.py (slow).
Two commands are too long to run here: ``symgame paper --quick`` runs with ``-m slow``, and
the 25-minute benchmark ``python bench/run.py`` is checked against its ``--help``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib

import pytest

from doc_commands import ROOT, Command, commands, run_in_shell
from symgame.cli import build_parser

DOCS = ("README.md", "docs/tutorial.md")
ALL = [c for doc in DOCS for c in commands(doc)]
SLOW = {"symgame paper --quick --out paper-quick"}  # SC1-SC5 at small sizes: minutes
FORM_ONLY = {"python bench/run.py --out bench/results/latest.md --plot bench/results/latest.png"}  # 25 minutes
EXTRAS = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])


def of(kind: str, doc: str | None = None) -> list[Command]:
    return [c for c in ALL if c.kind == kind and (doc is None or c.where.startswith(doc + ":"))]


def _subparsers():
    return next(a for a in build_parser()._actions if a.dest == "command").choices


def test_the_docs_have_every_kind_of_command():
    assert len(of("install", "README.md")) >= 3 and len(of("pytest")) == 1
    assert len(of("synopsis", "README.md")) >= 10
    assert {c.argv[1] for c in of("synopsis")} == set(_subparsers())  # the synopsis covers every command
    assert len(of("run", "docs/tutorial.md")) >= 10 and of("run", "README.md")


@pytest.mark.parametrize("cmd", of("install"), ids=lambda c: c.where)
def test_install_commands_name_the_extras_of_pyproject(cmd):
    argv = cmd.argv
    assert argv[:2] == ["pip", "install"] and len(argv) == 3, cmd
    m = re.fullmatch(r"(\.|symgame)(?:\[([\w,]+)\])?", argv[2])
    assert m, cmd
    assert set((m.group(2) or "").split(",")) - {""} <= EXTRAS, cmd


def test_the_test_command_runs_the_test_folder_with_the_test_extra():
    (cmd,) = of("pytest")
    assert cmd.argv == ["pytest"]
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert project["tool"]["pytest"]["ini_options"]["testpaths"] == ["tests"]
    assert any(dep.startswith("pytest") for dep in project["project"]["optional-dependencies"]["test"])


@pytest.mark.parametrize("cmd", of("synopsis"), ids=lambda c: c.where)
def test_every_option_of_a_synopsis_exists(cmd):
    sub = _subparsers()
    name = cmd.argv[1]
    assert cmd.argv[0] == "symgame" and name in sub, cmd
    known = {s for a in sub[name]._actions for s in a.option_strings}
    shown = set(re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", cmd.text))
    assert shown and shown <= known, sorted(shown - known)


@pytest.mark.parametrize("cmd", [c for c in of("run") if c.argv[0] == "symgame"], ids=lambda c: c.where)
def test_every_symgame_command_parses(cmd):
    build_parser().parse_args(cmd.argv[1:])  # SystemExit (a failure) on an unknown option or value


@pytest.mark.parametrize("cmd", [pytest.param(c, id=c.where, marks=[pytest.mark.slow] if c.text in SLOW else [])
                                 for c in of("run", "README.md") if c.text not in FORM_ONLY])
def test_readme_commands_run(cmd, tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    done = run_in_shell(cmd, tmp_path)
    assert done.returncode == 0, (cmd, done.stderr[-2000:])
    assert "Traceback" not in done.stderr
    if cmd.argv[:2] == ["symgame", "solve"]:
        assert re.search(r"^game .*\d", done.stdout, re.M) and re.search(r"^lifted .*\d", done.stdout, re.M)
    if cmd.argv[:2] == ["symgame", "paper"]:
        out = tmp_path / cmd.argv[cmd.argv.index("--out") + 1]
        for name in ("paper.md", "paper.json", "values.png", "cost.png"):  # what the README says it writes
            assert (out / name).stat().st_size > 0, name


@pytest.mark.parametrize("text", sorted(FORM_ONLY))
def test_long_python_commands_use_existing_options(text):
    (cmd,) = [c for c in ALL if c.text == text]
    script = ROOT / cmd.argv[1]
    done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    for option in re.findall(r"(?<![\w-])(--[a-zA-Z][\w-]*)", text):
        assert option in done.stdout, option
