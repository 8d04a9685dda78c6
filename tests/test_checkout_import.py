"""The test command tests the working tree: the package and the CLI subprocesses import it."""

import subprocess
import sys
from pathlib import Path

import lang
import symgame

ROOT = Path(__file__).resolve().parent.parent


def test_package_is_imported_from_the_checkout():
    assert Path(symgame.__file__).resolve().parent == ROOT / "symgame"
    assert Path(lang.__file__).resolve().parent == ROOT / "lang"


def test_cli_subprocess_imports_the_checkout():
    out = subprocess.run([sys.executable, "-c", "import symgame; print(symgame.__file__)"],
                         capture_output=True, text=True, check=True)
    assert Path(out.stdout.strip()).resolve().parent == ROOT / "symgame"
