"""The symgame scenario language: text in, checked `symgame.model.Scenario` out.

A scenario file describes the grid world of docs/semantics.md sections 1-4 and 7 (grid,
obstacles, the robot and its goals, the movers, view range, cameras, regions, the
refinement) and the specification of section 3; docs/language.md is the reference.

Pipeline: ``grammar.lark`` -> `lang.parse` (syntax tree of `lang.syntax`, with spans)
-> `lang.check` (constants, names, meaning) -> `symgame.model.Scenario`. Every error is a
`LanguageError`; ``error.format()`` renders ``file:line:col: message`` with the source
line and a caret. `format_scenario` prints a scenario back; printing and loading again
gives an equal scenario.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from lang.check import check
from lang.errors import (
    CheckError,
    DuplicateNameError,
    InvalidValueError,
    LanguageError,
    OverrideError,
    ParseError,
    PlacementError,
    StructureError,
    UnknownNameError,
)
from lang.parse import parse_text
from lang.printer import format_scenario
from lang.syntax import Span
from symgame.model import Scenario

__all__ = [
    "CheckError",
    "DuplicateNameError",
    "InvalidValueError",
    "LanguageError",
    "OverrideError",
    "ParseError",
    "PlacementError",
    "Span",
    "StructureError",
    "UnknownNameError",
    "format_scenario",
    "load_file",
    "load_string",
]


def load_string(
    text: str,
    filename: str = "<string>",
    overrides: Mapping[str, int | str] | None = None,
) -> Scenario:
    """Parse and check scenario ``text``; ``filename`` is what error positions name.

    ``overrides`` replace constants' values: ``{"W": "50"}`` (strings as given with
    ``-c W=50`` on the command line) or ``{"W": 50}``. Raise `LanguageError`, with the
    source text attached so that ``error.format()`` can quote the offending line.
    """
    try:
        return check(parse_text(text, filename), overrides)
    except LanguageError as error:
        if error.source is None:
            error.source = text
        raise


def load_file(
    path: str | os.PathLike[str],
    overrides: Mapping[str, int | str] | None = None,
) -> Scenario:
    """Read the scenario file at ``path`` and return its checked `Scenario`.

    The file is read as UTF-8, with or without a byte-order mark.

    Errors name the file as ``path`` was given. Raise `LanguageError` for a bad
    scenario and `OSError` when the file cannot be read.
    """
    with open(path, encoding="utf-8-sig") as handle:  # tolerate a BOM
        text = handle.read()
    return load_string(text, os.fspath(path), overrides)
