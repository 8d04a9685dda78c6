"""Sweep specifications: a TOML file naming scenarios, constants, options and limits.

A spec describes the product of its value lists; each element of the product is one *case*,
one ``symgame solve --json`` run (docs/semantics.md section 8 for what a run computes,
section 7 for the refinements, section 9 for the SC3 maps of the generator)::

    scenario = "examples/sc1_grid.sg"      # or a list of files (relative to the working directory)
    [generator]                            # and/or generated SC3 maps
    name = "sc3"
    seed = "1..200"                        # an integer, a list, or an inclusive range "a..b"
    [constants]                            # overrides of the scenarios' constants
    W = [4, 5, 6]
    [options]                              # options of `symgame solve`, each a value or a list
    refine = ["none", "one-step"]
                                           # or groups of options, each its own product:
                                           # [[options]] refine = ["one-step", "components"]
                                           # [[options]] refine = "regions"  regions = "9x9"
    [limits]                               # per case
    seconds = 600
    memory = "2 GB"

Everything is checked before any case starts: an unknown key, an empty range, a missing
file, a bad constant or option, or a combination of options ``symgame solve`` refuses (e.g.
``regions`` with a refinement other than regions) is a `SpecError` that names its line and
column in the TOML file (tomllib gives positions only for syntax errors, so `_Locator` finds
a key's line itself).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import tomllib
from dataclasses import dataclass, field
from typing import Any

import lang
from lang.syntax import Span
from symgame.model import Refinement

__all__ = ["Case", "Limits", "SpecError", "SweepSpec", "load_spec", "parse_spec"]

TOP_KEYS = ("scenario", "generator", "constants", "options", "limits")
GENERATOR_KEYS = ("name", "seed", "obstacles", "size")
LIMIT_KEYS = ("seconds", "memory")
OPTION_KEYS = ("engine", "refine", "cap", "regions", "precision", "lift", "mdp", "naive")
"""Options of `symgame solve` a spec may set (``lift`` etc. are the negations of ``--no-lift``)."""

DEFAULT_SECONDS = 3600.0
DEFAULT_MEMORY = 4 * 2**30

_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "kib": 2**10, "mib": 2**20, "gib": 2**30}


class SpecError(lang.LanguageError):
    """A malformed sweep spec; ``format()`` gives ``file:line:col: message`` and the line with a caret."""


@dataclass(frozen=True)
class Limits:
    """Per-case limits: wall-clock seconds and memory in bytes (see `symgame.sweep.case`)."""

    seconds: float = DEFAULT_SECONDS
    memory: int = DEFAULT_MEMORY


@dataclass(frozen=True)
class Case:
    """One run of the sweep: a scenario text, constant overrides and solve options."""

    source: str
    """Where the scenario comes from: the file as named in the spec, or ``sc3 seed N``."""
    text: str
    constants: dict[str, int] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def scenario_hash(self) -> str:
        """Return the SHA-256 of the scenario text (before constants are applied)."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    @property
    def key(self) -> str:
        """Return the case's identity in the results store: a hash of scenario, constants and options."""
        doc = {"scenario": self.scenario_hash, "constants": self.constants, "options": self.options}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:20]

    def solve_argv(self) -> list[str]:
        """Return the ``symgame solve`` arguments of this case (after the file name)."""
        argv: list[str] = []
        for name, value in self.constants.items():
            argv += ["-c", f"{name}={value}"]
        for name, value in self.options.items():
            if name in ("lift", "mdp", "naive"):
                argv += [] if value else [f"--no-{name}"]
            else:
                argv += [f"--{name}", str(value)]
        return argv + ["--json", "-q"]


@dataclass(frozen=True)
class SweepSpec:
    """A checked spec: its cases in a fixed order and the per-case limits."""

    path: str
    cases: list[Case]
    limits: Limits


class _Locator:
    """Find the line and column of a key (``("constants", "W")``) in TOML text.

    It follows ``[table]`` headers and ``key = value`` lines, dotted keys included; inside a
    multi-line array it finds nothing, which is fine: every key starts a line of its own. The
    i-th ``[[name]]`` header (from 0) is the table ``(name, "#i")``.
    """

    _HEADER = re.compile(r'^\s*\[\s*([^\[\]]+?)\s*\]')
    _ARRAY_HEADER = re.compile(r'^\s*\[\[\s*([^\[\]]+?)\s*\]\]')
    _KEY = re.compile(r'^(\s*)((?:[A-Za-z0-9_-]+|"[^"]*"|\'[^\']*\')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|\'[^\']*\'))*)\s*=')

    def __init__(self, text: str, filename: str):
        self.text = text
        self.filename = filename
        self.keys: dict[tuple[str, ...], Span] = {}
        table: tuple[str, ...] = ()
        arrays: dict[tuple[str, ...], int] = {}
        for number, line in enumerate(text.split("\n"), start=1):
            array = self._ARRAY_HEADER.match(line)
            if array:
                name = self._parts(array.group(1))
                table = name + (f"#{arrays.get(name, 0)}",)
                arrays[name] = arrays.get(name, 0) + 1
                col = line.index("[") + 1
                self.keys.setdefault(table, Span(filename, number, col, number, col + len(line.strip())))
                continue
            header = self._HEADER.match(line)
            if header:
                table = self._parts(header.group(1))
                col = line.index("[") + 1
                self.keys.setdefault(table, Span(filename, number, col, number, col + len(line.strip())))
                continue
            key = self._KEY.match(line)
            if key:
                path = table + self._parts(key.group(2))
                col = len(key.group(1)) + 1
                value_col = key.end() + 1 + (len(line[key.end():]) - len(line[key.end():].lstrip()))
                end = len(line.rstrip()) + 1
                self.keys.setdefault(path, Span(filename, number, value_col, number, max(end, value_col + 1)))
                self.keys.setdefault(path + ("<key>",), Span(filename, number, col, number, col + len(key.group(2))))

    @staticmethod
    def _parts(dotted: str) -> tuple[str, ...]:
        return tuple(p.strip().strip("\"'") for p in re.findall(r'"[^"]*"|\'[^\']*\'|[^.]+', dotted))

    def value(self, *path: str) -> Span | None:
        """Return the span of the value of ``path`` (``None`` if not found)."""
        return self.keys.get(path)

    def key(self, *path: str) -> Span | None:
        """Return the span of the key ``path`` itself (the table header for a table)."""
        return self.keys.get(path + ("<key>",)) or self.keys.get(path)

    def error(self, message: str, span: Span | None) -> SpecError:
        """Return a `SpecError` at ``span`` (the file's first line if the key was not found)."""
        return SpecError(message, span or Span(self.filename, 1, 1, 1, 2), self.text)


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and check the spec file at ``path``; raise `SpecError` (or `OSError`) if it is bad."""
    with open(path, encoding="utf-8-sig") as handle:
        text = handle.read()
    return parse_spec(text, os.fspath(path))


def parse_spec(text: str, filename: str = "<spec>") -> SweepSpec:
    """Check spec ``text`` and expand it into its cases; raise `SpecError` with a position."""
    loc = _Locator(text, filename)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        # tomllib puts the position only into the message: "... (at line 3, column 7)"
        msg = str(err)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        line, col = (int(m.group(1)), int(m.group(2))) if m else (1, 1)
        msg = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", msg)
        raise SpecError(f"invalid TOML: {msg}", Span(filename, line, col, line, col + 1), text) from None
    for key in doc:
        if key not in TOP_KEYS:
            raise loc.error(f"unknown key {key!r}; expected one of: {', '.join(TOP_KEYS)}", loc.key(key))
    for table in ("generator", "constants", "options", "limits"):
        if table in doc and not isinstance(doc[table], dict) and not (table == "options" and _is_groups(doc[table])):
            also = " or tables [[options]]" if table == "options" else ""
            raise loc.error(f"{table!r} must be a table ([{table}]){also}", loc.value(table))
    sources = _scenario_files(doc, loc) + _generated(doc.get("generator"), loc)
    if not sources:
        raise loc.error("the spec names no scenario: give 'scenario = \"FILE.sg\"' or a [generator] table", None)
    constants = _constants(doc.get("constants", {}), loc)
    groups = _option_groups(doc.get("options", {}), loc)
    limits = _limits(doc.get("limits", {}), loc)
    cases: list[Case] = []
    checked: set[tuple[str, ...]] = set()
    for source, text_ in sources:
        for values in _product(constants):
            case_constants = dict(values)
            scenario = _check_loads(source, text_, case_constants, loc)
            for where, options in groups:
                for opts in _product(options):
                    case = Case(source=source, text=text_, constants=case_constants, options=dict(opts))
                    argv = tuple(case.solve_argv())
                    if argv not in checked:  # the same options on another map: checked once
                        _check_options(case, scenario, where, loc)
                        checked.add(argv)
                    cases.append(case)
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):
        raise loc.error("the spec names the same case twice (a repeated file, seed or value)", None)
    return SweepSpec(path=filename, cases=cases, limits=limits)


def _product(values: dict[str, list[Any]]) -> list[list[tuple[str, Any]]]:
    """Return every combination of ``values`` (names in spec order, the last varying fastest)."""
    names = list(values)
    return [list(zip(names, combo)) for combo in itertools.product(*(values[n] for n in names))]


def _as_list(value: Any, where: tuple[str, ...], loc: _Locator, kind: str) -> list[Any]:
    """Return ``value`` as a non-empty list; an ``"a..b"`` string is an inclusive integer range."""
    if isinstance(value, str) and re.fullmatch(r"\s*-?\d+\s*\.\.\s*-?\d+\s*", value):
        lo, hi = (int(p) for p in value.split(".."))
        if lo > hi:
            raise loc.error(f"{'.'.join(where)}: empty range {value!r} (the first bound exceeds the second)",
                            loc.value(*where))
        return list(range(lo, hi + 1))
    values = value if isinstance(value, list) else [value]
    if not values:
        raise loc.error(f"{'.'.join(where)}: empty list; give at least one {kind}", loc.value(*where))
    return values


def _scenario_files(doc: dict[str, Any], loc: _Locator) -> list[tuple[str, str]]:
    if "scenario" not in doc:
        return []
    files = _as_list(doc["scenario"], ("scenario",), loc, "file")
    out = []
    for name in files:
        if not isinstance(name, str):
            raise loc.error(f"scenario: expected a file name (a string), got {name!r}", loc.value("scenario"))
        try:
            with open(name, encoding="utf-8-sig") as handle:
                out.append((name, handle.read()))
        except OSError as err:
            raise loc.error(f"scenario {name!r}: {err.strerror or err} (relative names are read from the "
                            f"working directory)", loc.value("scenario")) from None
    return out


def _generated(gen: dict[str, Any] | None, loc: _Locator) -> list[tuple[str, str]]:
    if gen is None:
        return []
    from symgame.generators import sc3_scenario

    for key in gen:
        if key not in GENERATOR_KEYS:
            raise loc.error(f"generator: unknown key {key!r}; expected one of: {', '.join(GENERATOR_KEYS)}",
                            loc.key("generator", key))
    if gen.get("name", "sc3") != "sc3":
        raise loc.error(f"generator.name: unknown generator {gen['name']!r}; known: 'sc3'", loc.value("generator", "name"))
    if "seed" not in gen:
        raise loc.error("generator: missing 'seed' (an integer, a list or a range \"1..200\")", loc.key("generator"))
    lists = {k: _ints(_as_list(gen[k], ("generator", k), loc, "integer"), ("generator", k), loc)
             for k in ("seed", "obstacles", "size") if k in gen}
    out = []
    for size in lists.get("size", [25]):
        for obstacles in lists.get("obstacles", [70]):
            for seed in lists["seed"]:
                try:
                    text = sc3_scenario(seed, obstacles, size)
                except ValueError as err:
                    key = "size" if "size" in str(err) and "size" in gen else "obstacles" if "obstacles" in gen else "seed"
                    raise loc.error(f"generator: {err}", loc.value("generator", key)) from None
                label = f"sc3 seed {seed}" + ("" if obstacles == 70 else f" obstacles {obstacles}") \
                    + ("" if size == 25 else f" size {size}")
                out.append((label, text))
    return out


def _ints(values: list[Any], where: tuple[str, ...], loc: _Locator) -> list[int]:
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int):
            raise loc.error(f"{'.'.join(where)}: expected integers, got {v!r}", loc.value(*where))
    return values


def _constants(table: dict[str, Any], loc: _Locator) -> dict[str, list[int]]:
    out = {}
    for name, value in table.items():
        out[name] = _ints(_as_list(value, ("constants", name), loc, "value"), ("constants", name), loc)
    return out


def _is_groups(value: Any) -> bool:
    """Return whether ``value`` is what ``[[options]]`` tables parse to (a list of tables)."""
    return isinstance(value, list) and all(isinstance(v, dict) for v in value)


def _option_groups(value: dict[str, Any] | list[dict[str, Any]], loc: _Locator,
                   ) -> list[tuple[tuple[str, ...], dict[str, list[Any]]]]:
    """Return the option groups of the spec: ``[options]`` is one, each ``[[options]]`` one more.

    Each group is (its table's path for `_Locator`, its option lists); the cases of a group are
    the product of its lists, and the groups follow one another in the file's order.
    """
    if isinstance(value, dict):
        return [(("options",), _options(value, loc, ("options",)))]
    if not value:
        raise loc.error("options: empty list of [[options]] tables", loc.value("options"))
    return [((("options", f"#{i}")), _options(group, loc, ("options", f"#{i}"))) for i, group in enumerate(value)]


def _options(table: dict[str, Any], loc: _Locator, at: tuple[str, ...] = ("options",)) -> dict[str, list[Any]]:
    from symgame.engines import ENGINE_NAMES

    allowed: dict[str, tuple[type, ...] | tuple[str, ...]] = {
        "engine": ENGINE_NAMES + ("auto",), "refine": tuple(r.value for r in Refinement)}
    out: dict[str, list[Any]] = {}
    for name, value in table.items():
        where = at + (name,)
        if name not in OPTION_KEYS:
            raise loc.error(f"options: unknown option {name!r}; expected one of: {', '.join(OPTION_KEYS)}",
                            loc.key(*where))
        values = _as_list(value, where, loc, "value")
        for v in values:
            ok = {"engine": lambda v: v in allowed["engine"], "refine": lambda v: v in allowed["refine"],
                  "cap": lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
                  "regions": lambda v: isinstance(v, str) and re.fullmatch(r"\d+x\d+|\d+", v) is not None,
                  "precision": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < 1,
                  }.get(name, lambda v: isinstance(v, bool))(v)
            if not ok:
                expected = {"engine": "one of " + ", ".join(allowed["engine"]),
                            "refine": "one of " + ", ".join(allowed["refine"]),
                            "cap": "a positive integer", "regions": "a block size \"KxK\"",
                            "precision": "a number strictly between 0 and 1"}.get(name, "true or false")
                raise loc.error(f"options.{name}: bad value {v!r}; expected {expected}", loc.value(*where))
        out[name] = values
    return out


def _limits(table: dict[str, Any], loc: _Locator) -> Limits:
    for key in table:
        if key not in LIMIT_KEYS:
            raise loc.error(f"limits: unknown key {key!r}; expected one of: {', '.join(LIMIT_KEYS)}",
                            loc.key("limits", key))
    seconds = table.get("seconds", DEFAULT_SECONDS)
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or seconds <= 0:
        raise loc.error(f"limits.seconds: expected a positive number of seconds, got {seconds!r}",
                        loc.value("limits", "seconds"))
    memory = table.get("memory", DEFAULT_MEMORY)
    nbytes = parse_memory(memory)
    if nbytes is None:
        raise loc.error(f"limits.memory: expected a size such as \"2 GB\" or \"500 MiB\", got {memory!r}",
                        loc.value("limits", "memory"))
    return Limits(seconds=float(seconds), memory=nbytes)


def parse_memory(value: Any) -> int | None:
    """Return ``value`` ("2 GB", "500MiB", or a number of bytes) in bytes, ``None`` if it is not a size."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value if value > 0 else None
    if not isinstance(value, str):
        return None
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([A-Za-z]*)\s*", value)
    if not m or m.group(2).lower() not in _UNITS or float(m.group(1)) <= 0:
        return None
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def _check_options(case: Case, scenario: Any, where: tuple[str, ...], loc: _Locator) -> None:
    """Check ``case``'s options as ``symgame solve`` does before it computes, so that a combination it
    refuses (``regions`` without the regions refinement, ``cap`` without multi-step) stops the sweep
    before it starts instead of failing every case; the error is shown at the options' table."""
    from symgame.cli import _options as solve_options, build_parser
    from symgame.errors import UnsupportedError

    args = build_parser().parse_args(["solve", case.source, *case.solve_argv()])
    try:
        solve_options(args, scenario)
    except (UnsupportedError, ValueError) as err:
        what = ", ".join(f"{k}={v}" for k, v in case.options.items())
        raise loc.error(f"options {what}: {err}", loc.key(*where)) from None


def _check_loads(source: str, text: str, constants: dict[str, int], loc: _Locator) -> Any:
    """Load the scenario with ``constants`` now, so that a bad constant stops the sweep before it starts;
    return the loaded scenario."""
    try:
        return lang.load_string(text, source, constants)
    except lang.LanguageError as err:
        # an override error reads "-c NAME=VALUE: ..." and names its constant; any other error is the
        # combination's (e.g. a grid too small for the goal), shown at the [constants] table
        named = re.match(r"-c ([^=\s]+)=\S*: ", err.message)
        message = err.message[named.end():] if named else err.header()
        span = loc.key("constants", named.group(1)) if named else (loc.key("constants") or loc.value("scenario"))
        values = ", ".join(f"{k}={v}" for k, v in constants.items())
        raise loc.error(f"{source}{' with ' + values if values else ''}: {message}", span) from None
