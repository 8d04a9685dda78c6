"""Parse scenario text into the syntax tree of `lang.syntax` (first pass, no meaning yet).

The grammar is ``grammar.lark`` (shipped with the package), parsed LALR(1) with lark's
contextual lexer and position propagation. lark's own exceptions never escape: syntax
errors become `lang.errors.ParseError` with a plain-words list of what was expected, and
errors raised inside the transformer are unwrapped from lark's ``VisitError``.
"""

from __future__ import annotations

import functools
import re
from fractions import Fraction
from importlib import resources
from typing import Any

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken, VisitError
from lark.lexer import PatternStr

from lang import syntax as S
from lang.errors import LanguageError, ParseError
from lang.limits import MAX_DECIMAL_CHARACTERS, MAX_LITERAL_DIGITS, MAX_NESTING_DEPTH, MAX_TOKENS
from symgame.model import Comparison, Heading, Movement, Refinement, ViewShape

STATEMENT_KEYWORDS: tuple[str, ...] = (
    "camera", "const", "goal", "grid", "map", "mover", "obstacle",
    "refine", "region", "robot", "scenario", "spec", "view",
)
"""The words that start a statement."""

_EXPRESSION_START = frozenset({"DECIMAL", "INT", "LPAR", "MINUS", "NAME"})
_OPERATORS = frozenset({"PLUS", "MINUS", "STAR", "SLASH"})
_TERMINAL_WORDS = {
    "NAME": "a name",
    "INT": "an integer",
    "DECIMAL": "a decimal number",
    "STRING": 'a quoted string "..."',
    "HEADING": "a heading (N, E, S or W)",
    "$END": "the end of the input",
}


@functools.lru_cache(maxsize=1)
def parser() -> Lark:
    """Return the LALR parser for ``grammar.lark``, built once per process."""
    grammar = resources.files("lang").joinpath("grammar.lark").read_text(encoding="utf-8")
    return Lark(
        grammar,
        parser="lalr",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=True,
    )


@functools.lru_cache(maxsize=1)
def keywords() -> frozenset[str]:
    """Return the grammar's word-like keywords, which cannot be used as names.

    The heading letters ``N``, ``E``, ``S``, ``W`` are not among them: they are only read
    after ``facing``, so ``const W = 10;`` is fine.
    """
    word = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
    return frozenset(
        t.pattern.value
        for t in parser().terminals
        if isinstance(t.pattern, PatternStr) and word.match(t.pattern.value)
    )


def parse_text(text: str, filename: str = "<string>") -> S.ScenarioFile:
    """Parse ``text`` into a `ScenarioFile`, raising `ParseError` on a syntax error."""
    _check_token_count(text, filename)
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, filename) from None
    _check_depth(tree, filename)
    try:
        statements = _ToSyntax(filename).transform(tree)
    except VisitError as exc:
        if isinstance(exc.orig_exc, LanguageError):
            raise exc.orig_exc from None
        raise
    return S.ScenarioFile(tuple(statements), end_span(text, filename))


_OPAQUE = re.compile(r'"(?:[^"\\\n]|\\.)*"|//[^\n]*|/\*.*?\*/', re.S)
_TOKENISH = re.compile(r"[A-Za-z0-9_.]+|\S")


def _check_token_count(text: str, filename: str) -> None:
    """Raise `ParseError` if ``text`` has more than about `MAX_TOKENS` tokens.

    Counted with two regular expressions (C speed): strings and comments become one
    token each, then every word, number or other character counts once.
    """
    count = 0
    for match in _TOKENISH.finditer(_OPAQUE.sub("s", text)):
        count += 1
        if count > MAX_TOKENS:
            raise ParseError(
                f"more than {MAX_TOKENS:,} tokens (the limit for a scenario); split long "
                "expressions with constants or use map blocks",
                S.Span(filename, 1, 1, 1, 2),
            )


def _check_depth(tree: Tree, filename: str) -> None:
    """Raise `ParseError` if ``tree`` nests deeper than `MAX_NESTING_DEPTH` below a statement.

    The walk is iterative (an explicit stack): the transformer and the checker that follow
    are recursive, and this is what keeps them within Python's stack.
    """
    stack: list[tuple[Tree, int]] = [(child, 0) for child in tree.children if isinstance(child, Tree)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_NESTING_DEPTH:
            meta = node.meta
            span = S.Span(filename, meta.line, meta.column, meta.end_line, meta.end_column) \
                if not meta.empty else S.Span(filename, 1, 1, 1, 2)
            raise ParseError(
                f"nested more than {MAX_NESTING_DEPTH} levels deep (operators, parentheses or "
                "braced cell groups); split the expression with constants",
                span,
            )
        stack.extend((child, depth + 1) for child in node.children if isinstance(child, Tree))


def end_span(text: str, filename: str) -> S.Span:
    """Return the empty span just after the last non-blank character of ``text``."""
    line, column = _line_column(text, len(text.rstrip()))
    return S.Span(filename, line, column, line, column)


def _line_column(text: str, offset: int) -> tuple[int, int]:
    """Return the 1-based (line, column) of character ``offset`` of ``text``."""
    line = text.count("\n", 0, offset) + 1
    column = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return line, column


# ----- syntax errors -------------------------------------------------------------------


def _describe_terminal(name: str) -> str:
    """Return how an expected terminal is named in a message."""
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    try:
        pattern = parser().get_terminal(name).pattern
    except KeyError:
        return name
    return f"'{pattern.value}'" if isinstance(pattern, PatternStr) else name


def describe_expected(expected: set[str] | frozenset[str]) -> str:
    """Return ``expected`` (lark terminal names) in plain words, e.g. ``';'``."""
    names = set(expected)
    parts: list[str] = []
    statement_terminals = {k.upper() for k in STATEMENT_KEYWORDS}
    if statement_terminals <= names:
        names -= statement_terminals
        names.discard("$END")  # "a statement" says it: the file may also just end here
        parts.append("a statement (" + ", ".join(STATEMENT_KEYWORDS) + ")")
    if _EXPRESSION_START <= names:
        names -= _EXPRESSION_START
        parts.append("an expression")
    if names - _OPERATORS or parts:
        # After a complete expression an operator is always possible; listing the four of
        # them hides what the statement needs next (usually ';').
        names -= _OPERATORS
    parts.extend(sorted(_describe_terminal(n) for n in names))
    if not parts:
        return "nothing"
    if len(parts) == 1:
        return parts[0]
    return "one of " + ", ".join(parts[:-1]) + " or " + parts[-1]


def _describe_token(token: Token) -> str:
    """Return how an unexpected token is named in a message."""
    if token.type == "$END":
        return "the end of the input"
    if token.type == "NAME":
        return f"the name '{token.value}'"
    if token.type in ("INT", "DECIMAL"):
        return f"the number {token.value}"
    if token.type == "STRING":
        return f"the string {token.value}"
    return f"'{token.value}'"


def _accepts_at(text: str, offset: int, fallback: set[str] | None) -> set[str]:
    """Return the terminals the parser accepts after ``text[:offset]``.

    The lexer's own list is the parser state's before default reductions, so it names
    tokens that could never come next; replaying the prefix gives the exact set.
    """
    try:
        interactive = parser().parse_interactive(text[:offset])
        interactive.exhaust_lexer()
        return set(interactive.accepts())
    except UnexpectedInput:
        return set(fallback or ())


def _syntax_error(exc: UnexpectedInput, text: str, filename: str) -> ParseError:
    """Translate lark's exception into a `ParseError` with a plain-words message."""
    if isinstance(exc, UnexpectedToken):
        token = exc.token
        expected = describe_expected(exc.accepts or exc.expected)
        if token.type == "$END":
            span = end_span(text, filename)
            return ParseError(f"unexpected end of input, expected {expected}", span)
        span = S.Span(
            filename, token.line, token.column,
            token.end_line or token.line, token.end_column or token.column + 1,
        )
        if token.type == "SLASH" and text.startswith("/*", token.start_pos or 0):
            return ParseError("unterminated block comment '/*'", span)
        return ParseError(f"expected {expected}, got {_describe_token(token)}", span)
    if isinstance(exc, UnexpectedCharacters):
        span = S.Span(filename, exc.line, exc.column, exc.line, exc.column + 1)
        char = exc.char
        if char == '"':
            return ParseError("unterminated string: a string must end on its line", span)
        if text.startswith("/*", exc.pos_in_stream):
            return ParseError("unterminated block comment '/*'", span)
        expected = describe_expected(_accepts_at(text, exc.pos_in_stream, exc.allowed))
        return ParseError(f"unexpected character {char!r}, expected {expected}", span)
    line, column = exc.line, exc.column  # pragma: no cover - lark raises no other kinds
    return ParseError(str(exc), S.Span(filename, line, column, line, column + 1))


# ----- tree to syntax ------------------------------------------------------------------


def _unescape(token: Token, filename: str) -> str:
    """Return the contents of a STRING token, resolving ``\\"`` and ``\\\\``."""
    body = token.value[1:-1]
    out: list[str] = []
    i = 0
    while i < len(body):
        ch = body[i]
        if ch == "\\":
            nxt = body[i + 1]  # the STRING pattern guarantees a character follows
            if nxt not in '"\\':
                col = token.column + 1 + i
                raise ParseError(
                    f"unknown escape '\\{nxt}' in a string, expected '\\\"' or '\\\\'",
                    S.Span(filename, token.line, col, token.line, col + 2),
                )
            out.append(nxt)
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


@v_args(meta=True, inline=True)
class _ToSyntax(Transformer[Token, list[S.Statement]]):
    """Build `lang.syntax` nodes from lark's parse tree, with spans."""

    def __init__(self, filename: str):
        super().__init__()
        self.filename = filename

    def _span(self, meta: Any) -> S.Span:
        return S.Span(self.filename, meta.line, meta.column, meta.end_line, meta.end_column)

    def _tspan(self, token: Token) -> S.Span:
        return S.Span(self.filename, token.line, token.column, token.end_line, token.end_column)

    def _name(self, token: Token) -> S.Name:
        return S.Name(str(token), self._tspan(token))

    # statements
    def start(self, meta: Any, *statements: S.Statement) -> list[S.Statement]:
        return list(statements)

    def scenario_stmt(self, meta: Any, string: Token) -> S.ScenarioStmt:
        return S.ScenarioStmt(_unescape(string, self.filename), self._span(meta))

    def const_stmt(self, meta: Any, name: Token, default: S.Expr | None) -> S.ConstStmt:
        return S.ConstStmt(self._name(name), default, self._span(meta))

    def grid_stmt(self, meta: Any, width: S.Expr, height: S.Expr) -> S.GridStmt:
        return S.GridStmt(width, height, self._span(meta))

    def obstacle_stmt(self, meta: Any, cells: S.CellSet) -> S.ObstacleStmt:
        return S.ObstacleStmt(cells, self._span(meta))

    def map_stmt(self, meta: Any, origin: S.CellExpr | None, *rest: Token | None) -> S.MapStmt:
        rows = tuple(
            S.MapRow(_unescape(tok, self.filename), self._tspan(tok))
            for tok in rest
            if tok is not None and tok.type == "STRING"
        )
        return S.MapStmt(origin, rows, self._span(meta))

    def robot_stmt(
        self, meta: Any, name: Token | None, start: S.CellExpr, heading: Token,
        movement: Movement | None, slip: S.ProbLit | None,
    ) -> S.RobotStmt:
        robot_name = None if name is None else self._name(name)
        return S.RobotStmt(robot_name, start, Heading[str(heading)], self._span(meta),
                           movement or Movement.HEADING, slip)

    def moves_heading(self, meta: Any) -> Movement:
        return Movement.HEADING

    def moves_compass(self, meta: Any) -> Movement:
        return Movement.COMPASS

    def robot_slip(self, meta: Any, prob: S.ProbLit) -> S.ProbLit:
        return prob

    def prob_ratio(self, meta: Any, num: Token, den: Token) -> S.ProbLit:
        self._check_literal(num, "integer literal", MAX_LITERAL_DIGITS)
        self._check_literal(den, "integer literal", MAX_LITERAL_DIGITS)
        if int(den) == 0:
            raise ParseError(f"probability {num}/{den} divides by zero", self._span(meta))
        return S.ProbLit(f"{num}/{den}", Fraction(int(num), int(den)), self._span(meta))

    def prob_decimal(self, meta: Any, token: Token) -> S.ProbLit:
        self._check_literal(token, "decimal literal", MAX_DECIMAL_CHARACTERS)
        return S.ProbLit(str(token), Fraction(str(token)), self._tspan(token))

    def prob_int(self, meta: Any, token: Token) -> S.ProbLit:
        self._check_literal(token, "integer literal", MAX_LITERAL_DIGITS)
        return S.ProbLit(str(token), Fraction(int(token)), self._tspan(token))

    def goal_stmt(self, meta: Any, cells: S.CellSet) -> S.GoalStmt:
        return S.GoalStmt(cells, self._span(meta))

    def mover_stmt(self, meta: Any, name: Token, start: S.CellExpr, *clauses: S.MoverClause) -> S.MoverStmt:
        return S.MoverStmt(self._name(name), start, self._span(meta), tuple(clauses))

    def clause_stay(self, meta: Any, value: S.Expr) -> S.MoverClause:
        return S.MoverClause("stay", value, None, self._span(meta))

    def clause_chase(self, meta: Any, value: S.Expr) -> S.MoverClause:
        return S.MoverClause("chase", value, None, self._span(meta))

    def clause_avoid(self, meta: Any, value: S.Expr) -> S.MoverClause:
        return S.MoverClause("avoid", value, None, self._span(meta))

    def clause_toward(self, meta: Any, target: S.CellExpr, value: S.Expr) -> S.MoverClause:
        return S.MoverClause("toward", value, target, self._span(meta))

    def view_stmt(self, meta: Any, value: S.Expr, shape: ViewShape | None,
                  fov: S.Expr | None) -> S.ViewStmt:
        return S.ViewStmt(value, self._span(meta), shape, fov)

    def shape_square(self, meta: Any) -> ViewShape:
        return ViewShape.SQUARE

    def shape_diamond(self, meta: Any) -> ViewShape:
        return ViewShape.DIAMOND

    def shape_disc(self, meta: Any) -> ViewShape:
        return ViewShape.DISC

    def fov(self, meta: Any, value: S.Expr) -> S.Expr:
        return value

    def camera_stmt(self, meta: Any, cells: S.CellSet) -> S.CameraStmt:
        return S.CameraStmt(cells, self._span(meta))

    def region_stmt(self, meta: Any, name: Token, cells: S.CellSet) -> S.RegionStmt:
        return S.RegionStmt(self._name(name), cells, self._span(meta))

    def refine_stmt(
        self, meta: Any, kind: tuple[Refinement, S.Expr | None]
    ) -> S.RefineStmt:
        return S.RefineStmt(kind[0], kind[1], self._span(meta))

    def spec_stmt(
        self, meta: Any, bound: tuple[Comparison, S.Expr | None]
    ) -> S.SpecStmt:
        return S.SpecStmt(bound[0], bound[1], self._span(meta))

    # refinements and bounds
    def refine_none(self, meta: Any) -> tuple[Refinement, None]:
        return (Refinement.NONE, None)

    def refine_one_step(self, meta: Any) -> tuple[Refinement, None]:
        return (Refinement.ONE_STEP, None)

    def refine_multi_step(self, meta: Any, cap: S.Expr | None) -> tuple[Refinement, S.Expr | None]:
        return (Refinement.MULTI_STEP, cap)

    def refine_regions(self, meta: Any) -> tuple[Refinement, None]:
        return (Refinement.REGIONS, None)

    def refine_components(self, meta: Any) -> tuple[Refinement, None]:
        return (Refinement.COMPONENTS, None)

    def bound_geq(self, meta: Any, value: S.Expr) -> tuple[Comparison, S.Expr]:
        return (Comparison.GEQ, value)

    def bound_gt(self, meta: Any, value: S.Expr) -> tuple[Comparison, S.Expr]:
        return (Comparison.GT, value)

    def bound_query(self, meta: Any) -> tuple[Comparison, None]:
        return (Comparison.QUERY, None)

    # cells
    def cells(self, meta: Any, *items: S.CellExpr | S.RectExpr | S.CellSet) -> S.CellSet:
        flat: list[S.CellItem] = []
        for item in items:
            # A braced group only groups: splice its items in.
            flat.extend(item.items if isinstance(item, S.CellSet) else (item,))
        return S.CellSet(tuple(flat), self._span(meta))

    def rect(self, meta: Any, corner1: S.CellExpr, corner2: S.CellExpr) -> S.RectExpr:
        return S.RectExpr(corner1, corner2, self._span(meta))

    def cell(self, meta: Any, x: S.Expr, y: S.Expr) -> S.CellExpr:
        return S.CellExpr(x, y, self._span(meta))

    # expressions
    def _binary(self, op: S.BinaryOperator, meta: Any, left: S.Expr, right: S.Expr) -> S.BinOp:
        return S.BinOp(op, left, right, self._span(meta))

    def add(self, meta: Any, left: S.Expr, right: S.Expr) -> S.BinOp:
        return self._binary("+", meta, left, right)

    def sub(self, meta: Any, left: S.Expr, right: S.Expr) -> S.BinOp:
        return self._binary("-", meta, left, right)

    def mul(self, meta: Any, left: S.Expr, right: S.Expr) -> S.BinOp:
        return self._binary("*", meta, left, right)

    def div(self, meta: Any, left: S.Expr, right: S.Expr) -> S.BinOp:
        return self._binary("/", meta, left, right)

    def neg(self, meta: Any, operand: S.Expr) -> S.Neg:
        return S.Neg(operand, self._span(meta))

    def _check_literal(self, token: Token, what: str, limit: int) -> None:
        # int() of a very long digit string is slow (and refused beyond 4300 digits)
        if len(token.value.lstrip("0")) > limit:
            raise ParseError(
                f"{what} {token.value[:20]}... is longer than {limit} digits (the limit)",
                self._tspan(token),
            )

    def int_lit(self, meta: Any, token: Token) -> S.IntLit:
        self._check_literal(token, "integer literal", MAX_LITERAL_DIGITS)
        return S.IntLit(int(token), self._tspan(token))

    def decimal_lit(self, meta: Any, token: Token) -> S.DecimalLit:
        self._check_literal(token, "decimal literal", MAX_DECIMAL_CHARACTERS)
        return S.DecimalLit(str(token), self._tspan(token))

    def name_ref(self, meta: Any, token: Token) -> S.NameRef:
        return S.NameRef(str(token), self._tspan(token))

