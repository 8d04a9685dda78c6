"""Shared test set-up: test the checkout, not an installed copy.

pytest's ``pythonpath = ["."]`` (pyproject.toml) puts the checkout first on ``sys.path`` for the
tests themselves; the same root is put first on ``PYTHONPATH`` for the ``python -m symgame.cli``
subprocesses that some tests start, so they run the edited code too.
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

sys.path.insert(0, str(Path(__file__).parent))  # the test helpers in this folder
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
