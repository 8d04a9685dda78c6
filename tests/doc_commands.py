"""The shell commands of the documentation's fenced blocks, parsed once for every doc test.

A fenced block is a shell block when it is tagged ``console``, ``sh``, ``shell`` or ``bash``,
or untagged and every line starts with a command (``pip``, ``pytest``, ``python`` or
``symgame``). In a console block only ``$ `` lines are commands (the rest is output); in an
untagged block every line is, an indented line continuing the one before. ``a && b`` gives
two commands. A command is:

* ``install``: ``pip install ...`` (checked for form, not run);
* ``pytest``: the test command itself (checked for form: running it would recurse);
* ``synopsis``: a usage line with placeholders (``FILE``, ``[--opt X]``), checked against
  the parser of its subcommand;
* ``run``: a command to run as written.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHELL_TAGS = ("console", "sh", "shell", "bash")
COMMAND_WORDS = ("pip", "pytest", "python", "symgame")


@dataclass(frozen=True)
class Command:
    """One command of a doc: its text, its kind, and where it stands (``file:line``)."""

    text: str
    kind: str
    where: str

    @property
    def argv(self) -> list[str]:
        return shlex.split(self.text)


def _is_synopsis(text: str) -> bool:
    # placeholders: an optional part in brackets, or an upper-case word such as FILE or OUT.png
    return "[" in text or any(re.fullmatch(r"[A-Z][A-Z0-9_.|=/-]*", w) for w in text.split()[2:])


def _kind(text: str) -> str:
    if text.startswith("pip "):
        return "install"
    if text.split()[0] == "pytest":
        return "pytest"
    if text.startswith("symgame ") and _is_synopsis(text):
        return "synopsis"
    return "run"


def commands(doc: str) -> list[Command]:
    """Return the commands of the shell blocks of ``doc`` (a path relative to the checkout), in order."""
    text = (ROOT / doc).read_text()
    out: list[Command] = []
    for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
        tag, body = m.group(1), m.group(2)
        first = text[:m.start(2)].count("\n") + 1
        lines = body.splitlines()
        if tag in SHELL_TAGS:
            picked = [(i, line[2:]) for i, line in enumerate(lines) if line.startswith("$ ")]
        elif tag == "" and lines and all(line.split()[0] in COMMAND_WORDS for line in lines if line and line[0] != " "):
            picked = []
            for i, line in enumerate(lines):
                if line.startswith(" ") and picked:  # a continuation of the line before
                    picked[-1] = (picked[-1][0], picked[-1][1] + " " + line.strip())
                elif line.strip():
                    picked.append((i, line))
        else:
            continue
        for i, line in picked:
            for part in line.split("&&"):
                part = part.split("  #")[0].strip()
                out.append(Command(part, _kind(part), f"{doc}:{first + i}"))
    return out


def run_in_shell(cmd: Command, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run ``cmd`` as written with bash in ``cwd``; ``symgame`` is this interpreter's script.

    tests/conftest.py has put the checkout first on PYTHONPATH, so the script runs the
    checkout's code.
    """
    env = {**os.environ, "PATH": os.pathsep.join([os.path.dirname(sys.executable), os.environ.get("PATH", "")])}
    return subprocess.run(["bash", "-c", cmd.text], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
