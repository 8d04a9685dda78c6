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
import stat
from collections.abc import Mapping

from lang.check import check
from lang.limits import MAX_SOURCE_BYTES
from lang.errors import (
    CheckError,
    DuplicateNameError,
    InvalidValueError,
    LanguageError,
    OverrideError,
    ParseError,
    PlacementError,
    SourceFileError,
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
    "SourceFileError",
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

    The file is read as UTF-8, with or without a byte-order mark. Only a regular file is
    read (a FIFO or a device could block or never end), of at most
    `lang.limits.MAX_SOURCE_BYTES`.

    Errors name the file as ``path`` was given. Raise `LanguageError` for a bad
    scenario (`SourceFileError` for a file that is not usable text) and `OSError` when
    the file cannot be read.
    """
    name = os.fspath(path)
    return load_string(read_source(name), name, overrides)


def read_source(path: str) -> str:
    """Return the text of the scenario file ``path``, refusing what is not UTF-8 text.

    Raise `SourceFileError` for a special file, a file above the size limit or bytes
    that are not UTF-8 (with the line and column of the first bad byte), `OSError` when
    the file cannot be opened or read.
    """
    info = os.stat(path)
    if not stat.S_ISREG(info.st_mode):
        kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise SourceFileError(path, f"{kind}; expected a scenario file (.sg)")
    with open(path, "rb") as handle:
        data = handle.read(MAX_SOURCE_BYTES + 1)
    if len(data) > MAX_SOURCE_BYTES:
        raise SourceFileError(path, f"larger than {MAX_SOURCE_BYTES:,} bytes (the limit for a scenario file)")
    try:
        return data.decode("utf-8-sig")  # tolerate a BOM
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        line_start = data.rfind(b"\n", 0, err.start) + 1
        column = len(data[line_start:err.start].decode("utf-8", errors="replace")) + 1  # in characters
        bad = SourceFileError(
            path, f"byte 0x{data[err.start]:02x} is not UTF-8 text; a scenario file must be UTF-8",
            Span(path, line, column, line, column + 1),
        )
        bad.source = data.decode("utf-8", errors="replace")
        raise bad from None
