"""The errors of the scenario language: one hierarchy, every error with its position.

A `LanguageError` carries a message and, except for command-line overrides, the `Span`
of the offending text. `LanguageError.format` renders the classic compiler layout::

    file.sg:3:6: expected an integer, got 2.5
    grid 2.5 x 4;
         ^^^

``str(error)`` is the first line only.
"""

from __future__ import annotations

from lang.syntax import Span

COMMAND_LINE = "<command line>"
"""What an error without a source position (an override) names as its origin."""


class LanguageError(Exception):
    """An error in a scenario file or in its command-line overrides."""

    def __init__(self, message: str, span: Span | None = None, source: str | None = None):
        super().__init__(message)
        self.message = message
        self.span = span
        self.source = source
        """The whole source text, for quoting the offending line (set by the loader)."""

    @property
    def line(self) -> int | None:
        """Return the 1-based line of the error, or ``None`` for an override."""
        return None if self.span is None else self.span.line

    @property
    def column(self) -> int | None:
        """Return the 1-based column of the error, or ``None`` for an override."""
        return None if self.span is None else self.span.column

    def header(self) -> str:
        """Return ``file:line:col: message`` (``<command line>: message`` without span)."""
        if self.span is None:
            return f"{COMMAND_LINE}: {self.message}"
        return f"{self.span}: {self.message}"

    def __str__(self) -> str:
        return self.header()

    def format(self, source: str | None = None) -> str:
        """Return the header, then the source line and a caret line under the span.

        ``source`` (the whole text) defaults to the text the loader attached. Without a
        span or without source text only the header is returned. A span over several
        lines is marked from its column to the end of its first line.
        """
        text = source if source is not None else self.source
        if self.span is None or text is None:
            return self.header()
        lines = text.split("\n")
        if not 1 <= self.span.line <= len(lines):
            return self.header()
        line = lines[self.span.line - 1].rstrip("\r")
        start = self.span.column - 1
        if self.span.end_line == self.span.line:
            width = self.span.end_column - self.span.column
        else:
            width = len(line) - start
        width = max(width, 1)
        # Keep tabs as tabs so that the caret lines up whatever the tab width.
        pad = "".join("\t" if ch == "\t" else " " for ch in line[:start])
        return f"{self.header()}\n{line}\n{pad}{'^' * width}"


class ParseError(LanguageError):
    """The text does not follow the grammar (a syntax error)."""


class CheckError(LanguageError):
    """The text parses but means nothing valid: base of the checker's errors."""


class UnknownNameError(CheckError):
    """A name is used that was not declared before (or is not a constant)."""


class DuplicateNameError(CheckError):
    """A name is declared twice, or a name is a reserved keyword."""


class InvalidValueError(CheckError):
    """A value of the wrong kind or out of range: a decimal, a bad size, division by zero."""


class StructureError(CheckError):
    """A required statement is missing or a once-only statement is repeated."""


class PlacementError(CheckError):
    """A cell is off the grid, on an obstacle, unreachable, or shared by two regions."""


class OverrideError(LanguageError):
    """A command-line override ``-c NAME=VALUE`` is malformed or names no constant."""

    def __init__(self, name: str, value: object, message: str):
        super().__init__(f"-c {name}={value}: {message}")
        self.name = name
        self.value = value



class SourceFileError(LanguageError):
    """A scenario file cannot be used as text: not a regular file, too large, or not UTF-8."""

    def __init__(self, path: str, message: str, span: Span | None = None):
        super().__init__(message, span)
        self.path = path

    def header(self) -> str:
        """Return ``file:line:col: message``, or ``file: message`` without a position."""
        if self.span is None:
            return f"{self.path}: {self.message}"
        return super().header()
