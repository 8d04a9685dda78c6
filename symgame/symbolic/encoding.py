"""The bit encoding of symgame's symbolic models: the only module that knows bit names.

Implements the state, action and choice variables of docs/semantics.md sections 2, 5, 6 and 8
(paper Definitions "World MDP" and "Abstract PG") as bounded integers over BDD variables:

* R's position: ``rx`` (column), ``ry`` (row), ``rh`` (heading, `symgame.model.Heading`);
* the turn ``t`` (0 = R, ``i`` = mover ``i - 1``);
* per mover ``j``: ``mx<j>``, ``my<j>`` (a cell) and ``k<j>`` (status kind, `VISIBLE`,
  `KNOWN` or `FAR`; in a block the cell of a far mover is the canonical ``(0, 0)``, so a
  block has exactly one encoding; in a lifted state it is the concrete cell);
* per mover ``j``, the history of the refinement (section 7; `HistoryVars`, all 0 unless
  the mover is far): the bits ``h<j>_<b>`` of a region or component bitmask, or the
  multi-step history's move counter ``hm<j>`` and last known cell ``lx<j>``, ``ly<j>``;
* the action ``a`` (``0, 1, 2`` = R's movements, `MOVE`, `STAY`, as in the explicit engine);
* Player 2's choice ``cx<j>``, ``cy<j>``: the concrete cell picked for mover ``j``;
* next-state copies of the state variables, written with a prime: ``rx'``, ``k0'``, ...

Every integer is plain binary, most significant bit first. Values beyond a variable's
range (``rx`` on a 5-column grid has 3 bits and 3 unused values) are excluded by
`Encoding.in_range` and never occur in a relation built here.

Variable order (BDD level = dd index = ADD index; reordering is off). Current and next
bits are always adjacent (``rx_2 rx'_2``). The default order, ``"axis"``, puts the action,
the turn, the heading and the mover kinds on top, then interleaves bit by bit, most
significant first, every x-coordinate (R, then per mover its choice, cell and next cell),
then likewise every y-coordinate. History bits and counters sit below the kinds, a last
known cell's coordinates next to the mover's own (``lx<j>`` after ``mx<j>``). Visibility (``|dx| <= r`` and ``|dy| <= r`` plus line of
sight) and every movement relate coordinates of the same axis, which this order keeps
close; docs/symbolic.md gives the measurements against the other orders of `ORDERS`.

Conversions between numpy arrays and diagrams are vectorised:

* `Encoding.relation` / `Encoding.add_relation` build the BDD (ADD) of a set of tuples
  given as integer columns, bottom-up one level at a time (numpy per level, one CUDD call
  per created node, never a Python step per tuple);
* `Encoding.enumerate` lists the minterms of an ADD top-down, one level at a time over a
  precomputed node table (numpy per level), as packed integer keys per group of variables,
  which `Minterms.decode` turns back into integers.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import dd.cudd
import numpy as np

from symgame.symbolic._cudd import LIB
from symgame.symbolic.add import ADD, AddManager
from symgame.world.history import FAR, KNOWN, VISIBLE

# VISIBLE, KNOWN, FAR: the values of the status-kind variables ``k<j>`` (the observation kinds)

MOVE = 4
"""Action value of a mover's move (the paper's bottom action); above R's at most 4 actions."""
STAY = 5
"""Action value of the self-loop of an absorbing state."""
N_ACTIONS = 6

ORDERS = ("axis", "coords", "robot-first", "choice-top")
"""Variable orders `Encoding` can build; ``"axis"`` is the default (docs/symbolic.md)."""

MAX_KEY_BITS = 62
"""Largest group of bits `Encoding.enumerate` and `Encoding.pack` put into one int64 key."""


class EncodingError(ValueError):
    """A value, variable or key outside what the encoding declares."""


@dataclass(frozen=True)
class IntVar:
    """A bounded integer ``0 .. size - 1`` stored in ``width`` binary bits."""

    name: str
    size: int
    has_next: bool

    @property
    def width(self) -> int:
        """Return the number of bits (at least 1)."""
        return max(1, int(self.size - 1).bit_length())


def _split_ref(ref: str) -> tuple[str, bool]:
    """Return ``(base name, is next copy)`` of a variable reference like ``rx'``."""
    return (ref[:-1], True) if ref.endswith("'") else (ref, False)


def robot_vars() -> tuple[str, ...]:
    """Return the names of R's position variables."""
    return ("rx", "ry", "rh")


def mover_vars(j: int, kinds: bool = True) -> tuple[str, ...]:
    """Return the state variables of mover ``j`` (kind first, if ``kinds``)."""
    cell = (f"mx{j}", f"my{j}")
    return ((f"k{j}",) + cell) if kinds else cell


def choice_vars(j: int) -> tuple[str, str]:
    """Return Player 2's choice variables for mover ``j`` (the concrete cell)."""
    return (f"cx{j}", f"cy{j}")


def primed(refs: Iterable[str]) -> tuple[str, ...]:
    """Return the next-state copies of current-state variable references."""
    return tuple(f"{r}'" for r in refs)


@dataclass(frozen=True)
class HistoryVars:
    """The per-mover history variables a refinement needs (docs/semantics.md section 7).

    ``none`` and ``one-step`` need none; the region and component refinements a bitmask
    of ``flags`` boolean variables; multi-step a move counter of ``counter`` values and a
    last known cell.
    """

    flags: int = 0
    """Boolean variables ``h<j>_<b>``, ``b < flags`` (one per region or component)."""
    counter: int = 0
    """Values of the move counter ``hm<j>`` (0: no counter)."""
    last_cell: bool = False
    """Whether each mover has a last known cell ``lx<j>``, ``ly<j>``."""

    def names(self, j: int) -> tuple[str, ...]:
        """Return the history variables of mover ``j``."""
        out = tuple(f"h{j}_{b}" for b in range(self.flags))
        if self.counter:
            out += (f"hm{j}",)
        if self.last_cell:
            out += (f"lx{j}", f"ly{j}")
        return out


def _order_groups(order: str, n_movers: int, history: HistoryVars = HistoryVars()) -> list[list[str]]:
    """Return the variable groups of ``order``, top first; a group is bit-interleaved."""
    groups = _base_groups(order, n_movers)
    if history == HistoryVars():
        return groups
    out: list[list[str]] = []
    for group in groups:
        if history.last_cell:  # a last known cell next to the mover's cell (same axis)
            group = [w for v in group for w in ((v, "l" + v[1:]) if v[:2] in ("mx", "my") else (v,))]
        out.append(group)
        if len(group) == 1 and group[0].startswith("k"):
            j = int(group[0][1:])
            out += [[f"h{j}_{b}"] for b in range(history.flags)]
            if history.counter:
                out.append([f"hm{j}"])
    return out


def _base_groups(order: str, n_movers: int) -> list[list[str]]:
    """Return the groups of ``order`` without history variables."""
    kinds = [f"k{j}" for j in range(n_movers)]
    xs = ["rx"] + [v for j in range(n_movers) for v in (f"cx{j}", f"mx{j}")]
    ys = ["ry"] + [v for j in range(n_movers) for v in (f"cy{j}", f"my{j}")]
    if order == "axis":
        return [["a"], ["t"], ["rh"], *[[k] for k in kinds], xs, ys]
    if order == "coords":
        # x and y bits of the same significance side by side
        inter = [v for pair in zip(xs, ys) for v in pair]
        return [["a"], ["t"], ["rh"], *[[k] for k in kinds], inter]
    if order == "robot-first":
        groups: list[list[str]] = [["a"], ["t"], ["rh"], ["rx", "ry"]]
        for j in range(n_movers):
            groups += [[f"k{j}"], [f"cx{j}", f"mx{j}", f"cy{j}", f"my{j}"]]
        return groups
    if order == "choice-top":
        choices = [[f"cx{j}", f"cy{j}"] for j in range(n_movers)]
        xs_state = ["rx"] + [f"mx{j}" for j in range(n_movers)]
        ys_state = ["ry"] + [f"my{j}" for j in range(n_movers)]
        return [["a"], *choices, ["t"], ["rh"], *[[k] for k in kinds], xs_state, ys_state]
    raise EncodingError(f"unknown variable order {order!r}; known orders: {', '.join(ORDERS)}")


class Encoding:
    """The BDD/ADD variables of one scenario's models and conversions to and from arrays.

    ``width`` x ``height`` is the grid, ``n_movers`` the number of movers. The dd manager
    ``bdd`` (reordering off) and the ADD manager ``adds`` share variable indices: dd index
    ``i`` is ADD variable ``i``, and index order is level order.
    """

    def __init__(self, width: int, height: int, n_movers: int, order: str = "axis",
                 history: HistoryVars = HistoryVars()) -> None:
        if width < 1 or height < 1 or n_movers < 1:
            raise EncodingError(
                f"grid {width}x{height} with {n_movers} movers; need width, height, movers >= 1")
        self.width, self.height, self.n_movers, self.order = width, height, n_movers, order
        self.history = history
        decl = [IntVar("rx", width, True), IntVar("ry", height, True), IntVar("rh", 4, True),
                IntVar("t", n_movers + 1, True), IntVar("a", N_ACTIONS, False)]
        for j in range(n_movers):
            decl += [IntVar(f"k{j}", 3, True), IntVar(f"mx{j}", width, True),
                     IntVar(f"my{j}", height, True), IntVar(f"cx{j}", width, False),
                     IntVar(f"cy{j}", height, False)]
            decl += [IntVar(f"h{j}_{b}", 2, True) for b in range(history.flags)]
            if history.counter:
                decl.append(IntVar(f"hm{j}", history.counter, True))
            if history.last_cell:
                decl += [IntVar(f"lx{j}", width, True), IntVar(f"ly{j}", height, True)]
        self.vars: dict[str, IntVar] = {v.name: v for v in decl}
        names: list[str] = []
        self._bits: dict[str, tuple[int, ...]] = {}
        per_ref: dict[str, list[int]] = {}
        for group in _order_groups(order, n_movers, history):
            depth = max(self.vars[v].width for v in group)
            for level in range(depth - 1, -1, -1):  # bit significance, MSB first
                for v in group:
                    var = self.vars[v]
                    if level >= var.width:
                        continue
                    refs = (v, v + "'") if var.has_next else (v,)
                    for ref in refs:
                        per_ref.setdefault(ref, []).append(len(names))
                        names.append(f"{ref}_{level}")
        self._names = names
        self._bits = {ref: tuple(ix) for ref, ix in per_ref.items()}  # MSB first
        self.bdd = dd.cudd.BDD()
        self.bdd.configure(reordering=False)
        for name in names:  # declared in index order: index == level
            self.bdd.add_var(name)
        if [self.bdd._index_of_var[n] for n in names] != list(range(len(names))):
            raise EncodingError("dd did not assign variable indices in declaration order")
        self.adds = AddManager(len(names))
        self._domain: dict[str, Any] = {}

    # -- variables and bits ---------------------------------------------------

    @property
    def n_bits(self) -> int:
        """Return the number of BDD variables."""
        return len(self._names)

    def bits(self, *refs: str) -> tuple[int, ...]:
        """Return the variable indices of ``refs`` (each MSB first, in the given order)."""
        out: list[int] = []
        for ref in refs:
            if ref not in self._bits:
                raise EncodingError(f"unknown variable {ref!r}; known: {', '.join(sorted(self._bits))}")
            out.extend(self._bits[ref])
        return tuple(out)

    def size(self, ref: str) -> int:
        """Return the number of values of variable ``ref``."""
        return self.vars[_split_ref(ref)[0]].size

    def state_vars(self, kinds: bool = True) -> tuple[str, ...]:
        """Return the state variables: R, turn, movers (with status kinds and histories if ``kinds``)."""
        out = robot_vars() + ("t",)
        for j in range(self.n_movers):
            out += mover_vars(j, kinds) + (self.history_vars(j) if kinds else ())
        return out

    def history_vars(self, j: int) -> tuple[str, ...]:
        """Return the history variables of mover ``j`` (empty for ``none`` and ``one-step``)."""
        return self.history.names(j)

    def choice_vars(self) -> tuple[str, ...]:
        """Return every Player-2 choice variable."""
        return tuple(v for j in range(self.n_movers) for v in choice_vars(j))

    def _names_of(self, bits: Iterable[int]) -> list[str]:
        return [self._names[i] for i in bits]

    def _var_fn(self, index: int) -> Any:
        return self.bdd.var(self._names[index])

    # -- BDD helpers ----------------------------------------------------------

    @property
    def true(self) -> Any:
        """Return the BDD true."""
        return self.bdd.true

    @property
    def false(self) -> Any:
        """Return the BDD false."""
        return self.bdd.false

    def eq(self, ref: str, value: int) -> Any:
        """Return the BDD of ``ref == value``; ``value`` must be in the variable's range."""
        size = self.size(ref)
        if not 0 <= int(value) < size:
            raise EncodingError(f"value {value} of {ref!r} out of range 0 .. {size - 1}")
        bits = self.bits(ref)
        u = self.bdd.true
        w = len(bits)
        for pos in range(w - 1, -1, -1):  # bottom bit first: each AND adds one node on top
            lit = self._var_fn(bits[pos])
            u = u & (lit if (int(value) >> (w - 1 - pos)) & 1 else ~lit)
        return u

    def eq_vars(self, left: str, right: str) -> Any:
        """Return the BDD of ``left == right`` (two variables of the same width)."""
        lb, rb = self.bits(left), self.bits(right)
        if len(lb) != len(rb):
            raise EncodingError(f"{left!r} has {len(lb)} bits, {right!r} has {len(rb)}")
        u = self.bdd.true
        for i, j in sorted(zip(lb, rb), key=max, reverse=True):
            u = u & self._var_fn(i).equiv(self._var_fn(j))
        return u

    def same(self, refs: Iterable[str]) -> Any:
        """Return the BDD of ``v == v'`` for every current-state variable ``v`` of ``refs``."""
        u = self.bdd.true
        for ref in refs:
            u = u & self.eq_vars(ref, ref + "'")
        return u

    def in_range(self, ref: str) -> Any:
        """Return the domain BDD of ``ref``: its bits encode a value below its size."""
        if ref not in self._domain:
            size, bits = self.size(ref), self.bits(ref)
            if size == 1 << len(bits):
                self._domain[ref] = self.bdd.true
            else:
                self._domain[ref] = self._less_than(bits, size)
        return self._domain[ref]

    def _less_than(self, bits: Sequence[int], bound: int) -> Any:
        # value < bound, scanning from the least significant bit upwards
        w = len(bits)
        u = self.bdd.false  # "the suffix so far is >= the bound's suffix" negated below
        for pos in range(w - 1, -1, -1):
            b = (bound >> (w - 1 - pos)) & 1
            x = self._var_fn(bits[pos])
            # value[pos:] < bound[pos:]  iff  (x < b) or (x == b and value[pos+1:] < bound[pos+1:])
            u = (~x & u) if b == 0 else (~x | u)
        return u

    def domain(self, refs: Iterable[str]) -> Any:
        """Return the conjunction of `in_range` over ``refs``."""
        u = self.bdd.true
        for ref in refs:
            u = u & self.in_range(ref)
        return u

    def exist(self, refs: Iterable[str], u: Any) -> Any:
        """Return ``u`` with the variables ``refs`` existentially quantified."""
        names = self._names_of(self.bits(*refs))
        return self.bdd.exist(names, u) if names else u

    def and_exist(self, u: Any, v: Any, refs: Iterable[str]) -> Any:
        """Return ``exists refs . u & v`` in one CUDD call (relational product)."""
        names = self._names_of(self.bits(*refs))
        return dd.cudd.and_exists(u, v, names)

    def rename(self, u: Any, mapping: Mapping[str, str], check: bool = True) -> Any:
        """Return ``u`` with each variable ``k`` of ``mapping`` replaced by ``mapping[k]``.

        The targets must not occur in ``u`` (a plain renaming, done as a variable swap);
        ``check=False`` skips verifying that (a support computation) on hot paths.
        """
        pairs: dict[str, str] = {}
        for src, dst in mapping.items():
            sb, db = self.bits(src), self.bits(dst)
            if len(sb) != len(db):
                raise EncodingError(f"cannot rename {src!r} ({len(sb)} bits) to {dst!r} ({len(db)} bits)")
            pairs.update(zip(self._names_of(sb), self._names_of(db)))
        if not pairs:
            return u
        clash = set(pairs.values()) & set(self.bdd.support(u)) if check else set()
        if clash:
            raise EncodingError(f"rename targets {sorted(clash)} already occur in the BDD")
        return self.bdd._swap(u, pairs)

    def next_to_current(self, u: Any, refs: Iterable[str], check: bool = True) -> Any:
        """Return ``u`` over next-state copies ``v'`` renamed to current ``v`` (for ``refs``)."""
        return self.rename(u, {r + "'": r for r in refs}, check)

    def current_to_next(self, u: Any, refs: Iterable[str]) -> Any:
        """Return ``u`` over current-state variables renamed to their next copies."""
        return self.rename(u, {r: r + "'" for r in refs})

    def cofactor(self, u: Any, values: Mapping[str, int]) -> Any:
        """Return ``u`` with variables fixed to values (``{"mx0": 0}``)."""
        assignment: dict[str, bool] = {}
        for ref, value in values.items():
            bits = self.bits(ref)
            w = len(bits)
            for pos, i in enumerate(bits):
                assignment[self._names[i]] = bool((int(value) >> (w - 1 - pos)) & 1)
        return self.bdd.let(assignment, u) if assignment else u

    def count(self, u: Any, refs: Iterable[str]) -> int:
        """Return the number of assignments to ``refs`` satisfying ``u`` (support inside refs)."""
        bits = self.bits(*refs)
        support = {self.bdd._index_of_var[n] for n in self.bdd.support(u)}
        outside = support - set(bits)
        if outside:
            raise EncodingError(f"BDD depends on bits {sorted(self._names_of(outside))} outside {list(refs)}")
        if u == self.bdd.false:
            return 0
        return int(round(self.bdd.count(u, nvars=len(bits))))

    def lex_min(self, u: Any, refs: Iterable[str]) -> Any:
        """Return ``u`` keeping, for each assignment of the other variables, one of ``refs``.

        The kept assignment is the lexicographically least in level order (a canonical
        representative), found bit by bit: a bit is forced to 0 wherever 0 is possible.
        """
        bits = sorted(self.bits(*refs))
        for k, b in enumerate(bits):
            x = self._var_fn(b)
            rest = self._names_of(bits[k:])
            zero_possible = self.bdd.exist(rest, u & ~x)
            u = u & (~x | ~zero_possible)
        return u

    def node_count(self, u: Any) -> int:
        """Return the number of BDD nodes of ``u``."""
        return int(u.dag_size)

    # -- arrays -> diagrams ---------------------------------------------------

    def _bit_columns(self, columns: Mapping[str, np.ndarray]) -> tuple[list[int], np.ndarray, int]:
        """Return (bit indices sorted by level, (N, k) uint8 bit matrix, N) of integer columns."""
        cols: list[tuple[int, np.ndarray]] = []
        n = None
        for ref, values in columns.items():
            v = np.asarray(values, dtype=np.int64).reshape(-1)
            if n is None:
                n = v.size
            elif v.size != n:
                raise EncodingError(f"column {ref!r} has {v.size} entries, expected {n}")
            size = self.size(ref)
            if v.size and (v.min() < 0 or v.max() >= size):
                bad = int(v[(v < 0) | (v >= size)][0])
                raise EncodingError(f"value {bad} of {ref!r} out of range 0 .. {size - 1}")
            bits = self.bits(ref)
            w = len(bits)
            for pos, i in enumerate(bits):
                cols.append((i, ((v >> (w - 1 - pos)) & 1).astype(np.uint8)))
        cols.sort(key=lambda c: c[0])
        if len({i for i, _ in cols}) != len(cols):
            raise EncodingError("a variable is given twice")
        n = n or 0
        matrix = np.stack([c for _, c in cols], axis=1) if cols else np.zeros((n, 0), np.uint8)
        return [i for i, _ in cols], matrix, n

    def relation(self, columns: Mapping[str, np.ndarray]) -> Any:
        """Return the BDD of the set of tuples ``{(columns[v][i] for v) : i}``.

        Variables not named are unconstrained. Cost: O(N k) numpy work (N tuples, k bits)
        plus one ``bdd.ite`` per BDD node created.
        """
        bits, matrix, n = self._bit_columns(columns)
        if n == 0:
            return self.bdd.false
        matrix = _unique_rows(matrix)
        leaves = [self.bdd.false, self.bdd.true]
        leaf_ids = np.ones(matrix.shape[0], dtype=np.int64)
        var_fns = {i: self._var_fn(i) for i in bits}
        return _build_bottom_up(bits, matrix, leaf_ids, leaves,
                                lambda i, lo, hi: self.bdd.ite(var_fns[i], hi, lo))

    def add_relation(self, columns: Mapping[str, np.ndarray], values: np.ndarray) -> ADD:
        """Return the ADD that is ``values[i]`` on tuple ``i`` (duplicates add up), else 0."""
        bits, matrix, n = self._bit_columns(columns)
        vals = np.asarray(values, dtype=np.float64).reshape(-1)
        if vals.size != n:
            raise EncodingError(f"{vals.size} values for {n} tuples")
        if n == 0:
            return self.adds.zero
        matrix, inverse = _unique_rows(matrix, return_inverse=True)
        summed = np.zeros(matrix.shape[0])
        np.add.at(summed, inverse, vals)
        keep = summed != 0.0
        matrix, summed = matrix[keep], summed[keep]
        if matrix.shape[0] == 0:
            return self.adds.zero
        leaf_values, leaf_ids = np.unique(summed, return_inverse=True)
        leaves = [self.adds.zero] + [self.adds.constant(float(v)) for v in leaf_values]
        var_adds = {i: self.adds.var(i) for i in bits}
        return _build_bottom_up(bits, matrix, leaf_ids.reshape(-1) + 1, leaves,
                                lambda i, lo, hi: var_adds[i].ite(hi, lo))

    def to_add(self, u: Any) -> ADD:
        """Return the 0/1 ADD of BDD ``u`` (`bdd_to_add_fast`)."""
        return bdd_to_add_fast(self.adds, u)

    # -- keys: packed groups of variables ---------------------------------------

    def pack(self, group: Sequence[str], values: Mapping[str, np.ndarray]) -> np.ndarray:
        """Return int64 keys of rows given per variable, packed as in `enumerate`'s ``group``.

        Variables of the group that are not given are 0.
        """
        layout = self.bits(*group)
        if len(layout) > MAX_KEY_BITS:
            raise EncodingError(f"group of {len(layout)} bits does not fit an int64 key (max {MAX_KEY_BITS})")
        pos_of = {b: len(layout) - 1 - p for p, b in enumerate(layout)}
        key: np.ndarray | None = None
        for ref, v in values.items():
            if ref not in group:
                raise EncodingError(f"variable {ref!r} is not in the key group {list(group)}")
            v = np.asarray(v, dtype=np.int64)
            bits = self.bits(ref)
            w = len(bits)
            part = np.zeros(v.shape, dtype=np.int64)
            for p, b in enumerate(bits):
                part |= ((v >> (w - 1 - p)) & 1) << pos_of[b]
            key = part if key is None else key | part
        return key if key is not None else np.zeros(0, dtype=np.int64)

    def decode(self, ref: str, keys: np.ndarray, group: Sequence[str]) -> np.ndarray:
        """Return the values of ``ref`` in int64 ``keys`` packed over ``group``."""
        layout = self.bits(*group)
        pos_of = {b: len(layout) - 1 - p for p, b in enumerate(layout)}
        keys = np.asarray(keys, dtype=np.int64)
        bits = self.bits(ref)
        w = len(bits)
        out = np.zeros(keys.shape, dtype=np.int64)
        for p, b in enumerate(bits):
            if b not in pos_of:
                raise EncodingError(f"variable {ref!r} is not in the key group {list(group)}")
            out |= ((keys >> pos_of[b]) & 1) << (w - 1 - p)
        return out

    # -- diagrams -> arrays ---------------------------------------------------

    def enumerate(self, f: ADD | Any, groups: Sequence[Sequence[str]]) -> "Minterms":
        """Return every assignment where ``f`` is non-zero, as packed keys per group.

        ``f`` is an ADD or a BDD (converted to its 0/1 ADD); its support must lie within
        the groups' variables. Top-down over a node table, one numpy step per level.
        """
        layouts = [self.bits(*g) for g in groups]
        for g, layout in zip(groups, layouts):
            if len(layout) > MAX_KEY_BITS:
                raise EncodingError(f"group {list(g)} has {len(layout)} bits; at most {MAX_KEY_BITS} fit a key")
        # groups share 63-bit words (first fit), so each level moves fewer arrays
        words: list[int] = []  # bits used per word
        placement: list[tuple[int, int]] = []  # (word, offset of the group's lowest bit)
        for layout in layouts:
            for w, used in enumerate(words):
                if used + len(layout) <= 63:
                    break
            else:
                w = len(words)
                words.append(0)
            placement.append((w, words[w]))
            words[w] += len(layout)
        owner: dict[int, tuple[int, int]] = {}
        for gi, layout in enumerate(layouts):
            w, base = placement[gi]
            for p, b in enumerate(layout):
                if b in owner:
                    raise EncodingError(f"bit {self._names[b]} is in two groups")
                owner[b] = (w, base + len(layout) - 1 - p)
        if isinstance(f, ADD):
            support = f.support()
            table = _add_table(f)
        else:
            support = [self.bdd._index_of_var[v] for v in self.bdd.support(f)]
            table = _bdd_table(f)
        outside = [i for i in support if i not in owner]
        if outside:
            raise EncodingError(f"the diagram depends on {self._names_of(outside)}, outside the groups")
        packed, values = _enumerate_top_down(table, sorted(owner), owner, len(words))
        keys = []
        for gi, layout in enumerate(layouts):
            w, base = placement[gi]
            mask = (1 << len(layout)) - 1
            keys.append((packed[w] >> base) & mask if (base or len(layout) < 63) else packed[w])
        return Minterms(self, [tuple(g) for g in groups], keys, values)


@dataclass(eq=False)
class Minterms:
    """Assignments listed by `Encoding.enumerate`: one int64 key per group and row."""

    enc: Encoding
    groups: list[tuple[str, ...]]
    keys: list[np.ndarray]
    values: np.ndarray
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.values.size)

    def key(self, group_index: int) -> np.ndarray:
        """Return the keys of group ``group_index``."""
        return self.keys[group_index]

    def decode(self, ref: str) -> np.ndarray:
        """Return the integer values of variable ``ref`` per row."""
        if ref not in self._cache:
            for g, k in zip(self.groups, self.keys):
                if ref in g:
                    self._cache[ref] = self.enc.decode(ref, k, g)
                    break
            else:
                raise EncodingError(f"variable {ref!r} is in none of the groups {self.groups}")
        return self._cache[ref]


# -- the two array algorithms --------------------------------------------------


def _unique_rows(matrix: np.ndarray, return_inverse: bool = False):
    """Return the distinct rows of a 0/1 matrix, sorted lexicographically (column 0 first)."""
    n, k = matrix.shape
    if k == 0:
        uniq = matrix[:1]
        return (uniq, np.zeros(n, dtype=np.int64)) if return_inverse else uniq
    packed = np.packbits(matrix, axis=1)  # column 0 is the most significant bit of byte 0
    width = packed.shape[1]
    pad = (-width) % 8
    if pad:
        packed = np.concatenate([packed, np.zeros((n, pad), np.uint8)], axis=1)
    words = packed.view(">u8")  # big-endian words: numeric order == lexicographic order
    order = np.lexsort(words.T[::-1])
    w_sorted = words[order]
    change = np.ones(n, dtype=bool)
    if n > 1:
        change[1:] = np.any(w_sorted[1:] != w_sorted[:-1], axis=1)
    uniq = matrix[order[change]]
    if not return_inverse:
        return uniq
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.cumsum(change) - 1
    return uniq, inverse


def _build_bottom_up(bits: list[int], matrix: np.ndarray, leaf_ids: np.ndarray,
                     leaves: list[Any], make_node) -> Any:
    """Return the diagram of distinct sorted rows ``matrix`` (columns = ``bits``, top first).

    Row ``r`` leads to leaf ``leaves[leaf_ids[r]]``; ``leaves[0]`` is the false/zero leaf.
    Groups of rows sharing a prefix are contiguous; going up one level, the two groups that
    differ only in that level's bit become one node ``make_node(bit, lo, hi)``, created once
    per distinct ``(lo, hi)`` (node ids stay canonical, so equal ids mean equal functions).
    """
    n, k = matrix.shape
    nodes: list[Any] = list(leaves)
    if k == 0:
        return nodes[int(leaf_ids[0])]
    if n > 1:
        diff = matrix[1:] != matrix[:-1]
        first_diff = np.concatenate([[-1], np.argmax(diff, axis=1)])  # row 0 starts every group
    else:
        first_diff = np.array([-1])
    # groups of prefix length L start where first_diff < L
    starts = np.arange(n)  # length k: every row is its own group
    ids = np.asarray(leaf_ids, dtype=np.int64)
    for level in range(k - 1, -1, -1):
        parent_starts = np.flatnonzero(first_diff < level)
        parent = np.searchsorted(parent_starts, starts, side="right") - 1
        bit = matrix[starts, level].astype(bool)
        lo = np.zeros(parent_starts.size, dtype=np.int64)
        hi = np.zeros(parent_starts.size, dtype=np.int64)
        lo[parent[~bit]] = ids[~bit]
        hi[parent[bit]] = ids[bit]
        new_ids = lo.copy()
        split = lo != hi
        if split.any():
            width = len(nodes)
            codes, inverse = np.unique(lo[split] * width + hi[split], return_inverse=True)
            base = len(nodes)
            b = bits[level]
            for code in codes.tolist():
                lo_id, hi_id = divmod(code, width)
                nodes.append(make_node(b, nodes[lo_id], nodes[hi_id]))
            new_ids[split] = base + inverse.reshape(-1)
        starts, ids = parent_starts, new_ids
    return nodes[int(ids[0])]


_CONST_INDEX = 1 << 31
"""Index given to constant nodes in node tables: below every variable."""


@dataclass(frozen=True, eq=False)
class _Table:
    """A decision diagram as arrays over *signed states* ``2 * node + parity``.

    For an ADD the parity is always 0. For a BDD (complemented else-edges, CUDD style) the
    state ``2 * node + 1`` is the complement of the node's function. ``then``/``else_`` are
    the successor states, ``zero`` marks states denoting the constant 0/false, ``value``
    the constant of leaf states.
    """

    index: np.ndarray
    then: np.ndarray
    else_: np.ndarray
    zero: np.ndarray
    value: np.ndarray
    root: int


def _add_table(f: ADD) -> _Table:
    """Return the table of ADD ``f`` (one Python step per node, raw CUDD reads)."""
    lib = LIB
    root = f.node
    ids: dict[int, int] = {root: 0}
    order = [root]
    index: list[int] = []
    then_: list[int] = []
    else_: list[int] = []
    value: list[float] = []
    k = 0
    while k < len(order):
        node = order[k]
        k += 1
        if lib.Cudd_IsConstant(node):
            index.append(_CONST_INDEX)
            then_.append(0)
            else_.append(0)
            value.append(lib.Cudd_V(node))
            continue
        index.append(lib.Cudd_NodeReadIndex(node))
        value.append(0.0)
        for child, out in ((lib.Cudd_T(node), then_), (lib.Cudd_E(node), else_)):
            cid = ids.get(child)
            if cid is None:
                cid = ids[child] = len(order)
                order.append(child)
            out.append(cid)
    idx = np.repeat(np.array(index, dtype=np.int64), 2)
    t = 2 * np.repeat(np.array(then_, dtype=np.int64), 2)
    e = 2 * np.repeat(np.array(else_, dtype=np.int64), 2)
    val = np.repeat(np.array(value, dtype=np.float64), 2)
    zero = (idx == _CONST_INDEX) & (val == 0.0)
    return _Table(idx, t, e, zero, val, 0)


def _bdd_nodes(u: Any) -> tuple[list[int], list[int], list[int], list[int], int]:
    """Return (index, then id, else id, else complemented) per regular node of dd BDD ``u``.

    Raw reads of the CUDD nodes (dd's ``int(u)`` is the node pointer plus 2); the root
    pointer's complement bit is returned last. ``u`` stays referenced meanwhile.
    """
    lib = LIB
    ptr = int(u) - 2
    root = ptr & ~1
    ids: dict[int, int] = {root: 0}
    order = [root]
    index: list[int] = []
    then_: list[int] = []
    else_: list[int] = []
    neg: list[int] = []
    k = 0
    while k < len(order):
        node = order[k]
        k += 1
        if lib.Cudd_IsConstant(node):
            index.append(_CONST_INDEX)
            then_.append(0)
            else_.append(0)
            neg.append(0)
            continue
        index.append(lib.Cudd_NodeReadIndex(node))
        t = lib.Cudd_T(node)  # CUDD keeps then-edges regular
        e = lib.Cudd_E(node)
        for child, out in ((t, then_), (e & ~1, else_)):
            cid = ids.get(child)
            if cid is None:
                cid = ids[child] = len(order)
                order.append(child)
            out.append(cid)
        neg.append(e & 1)
    return index, then_, else_, neg, ptr & 1


def _bdd_table(u: Any) -> _Table:
    """Return the table of dd BDD ``u`` over signed states (see `_Table`)."""
    index, then_, else_, neg, root_neg = _bdd_nodes(u)
    n = len(index)
    idx = np.repeat(np.array(index, dtype=np.int64), 2)
    parity = np.tile(np.array([0, 1], dtype=np.int64), n)
    t = 2 * np.repeat(np.array(then_, dtype=np.int64), 2) + parity
    e = 2 * np.repeat(np.array(else_, dtype=np.int64), 2) + (parity ^ np.repeat(np.array(neg, dtype=np.int64), 2))
    const = idx == _CONST_INDEX
    zero = const & (parity == 1)  # the only constant node is TRUE; its complement is FALSE
    val = np.where(const & (parity == 0), 1.0, 0.0)
    return _Table(idx, t, e, zero, val, int(root_neg))


def bdd_to_add_fast(mgr: AddManager, u: Any) -> ADD:
    """Return the 0/1 ADD of dd BDD ``u`` (dd index i = ADD variable i).

    Same result as `symgame.symbolic.add.bdd_to_add`, faster: the BDD is read through raw
    CUDD node pointers, and one raw ``Cudd_addIte`` is made per needed (node, polarity),
    bottom level first. Every intermediate result is referenced straight away (CUDD may
    collect garbage inside any call) and released once the root is wrapped as an `ADD`,
    so the one-reference-per-ADD discipline of `symgame.symbolic.add` holds on return.
    """
    index, then_, else_, neg, root_neg = _bdd_nodes(u)
    n = len(index)
    need = [0] * n  # bit q set: the polarity-q function of node i is needed
    need[0] = 1 << root_neg
    by_level = sorted(range(n), key=index.__getitem__)
    for i in by_level:  # parents before children
        m = need[i]
        if m and index[i] != _CONST_INDEX:
            need[then_[i]] |= m
            need[else_[i]] |= (((m & 1) << 1) | (m >> 1)) if neg[i] else m
    lib = LIB
    dd_ptr = mgr.ptr
    pos = [0] * n  # raw ADD node of polarity 0 / 1
    inv = [0] * n
    owned: list[int] = []
    variables: dict[int, int] = {}
    try:
        for i in reversed(by_level):
            m = need[i]
            if not m:
                continue
            if index[i] == _CONST_INDEX:
                pos[i] = lib.Cudd_ReadOne(dd_ptr)
                inv[i] = lib.Cudd_ReadZero(dd_ptr)
                continue
            var = variables.get(index[i])
            if var is None:
                var = lib.Cudd_addIthVar(dd_ptr, index[i])
                if not var:
                    raise EncodingError("Cudd_addIthVar returned NULL")
                lib.Cudd_Ref(var)
                owned.append(var)
                variables[index[i]] = var
            t, e = then_[i], else_[i]
            if neg[i]:
                children = ((pos, pos, inv), (inv, inv, pos))
            else:
                children = ((pos, pos, pos), (inv, inv, inv))
            for q, (out, hi_tab, lo_tab) in enumerate(children):
                if m >> q & 1:
                    r = lib.Cudd_addIte(dd_ptr, var, hi_tab[t], lo_tab[e])
                    if not r:
                        raise EncodingError("Cudd_addIte returned NULL (out of memory?)")
                    lib.Cudd_Ref(r)
                    owned.append(r)
                    out[i] = r
        root = inv[0] if root_neg else pos[0]
        return mgr._wrap(root, "Cudd_addIte")
    finally:
        for r in owned:
            lib.Cudd_RecursiveDeref(dd_ptr, r)


def _enumerate_top_down(table: _Table, levels: list[int], owner: dict[int, tuple[int, int]],
                        n_groups: int) -> tuple[list[np.ndarray], np.ndarray]:
    """Return the keys per group and the values of every non-zero path of a diagram.

    Paths are expanded level by level over ``levels`` (sorted variable indices): a path
    whose state tests this level's variable splits into its non-zero children; a path whose
    state lies lower (the variable is a don't-care) is duplicated.
    """
    index, then_, else_, is_zero = table.index, table.then, table.else_, table.zero
    node = np.zeros(0 if is_zero[table.root] else 1, dtype=np.int64) + table.root
    keys = [np.zeros(node.size, dtype=np.int64) for _ in range(n_groups)]
    for var in levels:
        g, shift = owner[var]
        here = index[node] == var
        if here.all():
            hi, lo = then_[node], else_[node]
            lo_keep = ~is_zero[lo]
            hi_keep = ~is_zero[hi]
            new_node = np.concatenate([lo[lo_keep], hi[hi_keep]])
            new_keys = [np.concatenate([k[lo_keep], k[hi_keep]]) for k in keys]
            n_lo = int(lo_keep.sum())
        else:
            skip = ~here
            hi, lo = then_[node[here]], else_[node[here]]
            lo_keep = ~is_zero[lo]
            hi_keep = ~is_zero[hi]
            skip_nodes = node[skip]
            new_node = np.concatenate([lo[lo_keep], skip_nodes, hi[hi_keep], skip_nodes])
            new_keys = [np.concatenate([k[here][lo_keep], k[skip], k[here][hi_keep], k[skip]]) for k in keys]
            n_lo = int(lo_keep.sum()) + skip_nodes.size
        new_keys[g][n_lo:] |= np.int64(1) << shift
        node, keys = new_node, new_keys
    return keys, table.value[node]
