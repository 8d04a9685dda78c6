"""The limits of the scenario language: what keeps hostile text from costing time or memory.

Each limit has its own message (raised by `lang.parse`, `lang.check` or the loader in
`lang`) and is documented in docs/limits.md. They are far above any scenario the engines
can solve, so they only ever stop input that would otherwise crash or hang the front end.
"""

from __future__ import annotations

MAX_SOURCE_BYTES = 16 * 1024 * 1024
"""Largest scenario file read (16 MiB): a larger one is refused before it is parsed."""

MAX_TOKENS = 100_000
"""Most tokens in a scenario (strings and comments count as one): lark parses about 25,000
tokens a second, so this bounds the parse to a few seconds. A map row is one token."""

MAX_NESTING_DEPTH = 100
"""Deepest nesting of one statement's syntax tree (operators, parentheses, braced cell groups).

The tree is walked recursively after parsing, so an unbounded depth would exhaust Python's
stack; ``1 + 1 + ... + 1`` with more terms than this must be split with constants.
"""

MAX_LITERAL_DIGITS = 15
"""Most digits in an integer literal (leading zeros not counted)."""

MAX_DECIMAL_CHARACTERS = 400
"""Most characters in a decimal literal such as ``0.95`` (leading zeros not counted).

Long enough for every double written without an exponent (the printer writes the smallest,
``5e-324``, as ``0.`` and 323 zeros and ``5``).
"""

MAX_MAGNITUDE = 10**12
"""Largest absolute value of any constant, expression or intermediate result."""

MAX_GRID_CELLS = 1_000_000
"""Most cells a grid may have (``width * height``, e.g. 1000 x 1000)."""
