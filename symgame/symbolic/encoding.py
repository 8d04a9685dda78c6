"""The bit encoding of symgame's symbolic models: the only module that knows bit names.

Implements the state, action and choice variables of docs/semantics.md sections 2, 5, 6 and 8
(paper Definitions "World MDP" and "Abstract PG") as bounded integers over BDD variables.
`symgame.symbolic.variables` declares the variables and lays their bits out in levels (its
docstring lists them and the order); `Encoding` owns the dd BDD manager and the ADD
manager of one scenario's models and offers the operations the constructions need, on
variable names (``"rx"``, ``"k0'"``), never on bits:

* BDDs of values and equalities (`Encoding.eq`, `Encoding.same`, `Encoding.in_range`, ...),
  quantification, renaming, cofactors, minterm counting and canonical representatives;
* conversions between numpy arrays and diagrams, vectorised in `symgame.symbolic.minterms`:
  `Encoding.relation` / `Encoding.add_relation` build the BDD (ADD) of a set of tuples
  given as integer columns, `Encoding.enumerate` lists the minterms of a diagram as packed
  integer keys per group of variables, which `Minterms.decode` turns back into integers.

The names of `symgame.symbolic.variables` (`MOVE`, `STAY`, `HistoryVars`, `primed`, ...)
are re-exported here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import dd.cudd
import numpy as np

from symgame.symbolic.add import ADD, AddManager, bdd_to_add
from symgame.symbolic.dd_adapter import swap, var_index
from symgame.symbolic.minterms import (
    Minterms,
    NodeTable,
    add_table,
    bdd_table,
    build_bottom_up,
    enumerate_top_down,
    unique_rows,
)
from symgame.symbolic.variables import (
    FAR,
    KNOWN,
    MAX_KEY_BITS,
    MOVE,
    N_ACTIONS,
    STAY,
    VISIBLE,
    EncodingError,
    GroupOrder,
    HistoryVars,
    IntVar,
    bit_layout,
    choice_vars,
    declare,
    mover_vars,
    primed,
    robot_vars,
    split_ref,
)

__all__ = [
    "FAR",
    "KNOWN",
    "MAX_KEY_BITS",
    "MOVE",
    "N_ACTIONS",
    "STAY",
    "VISIBLE",
    "Encoding",
    "EncodingError",
    "GroupOrder",
    "HistoryVars",
    "IntVar",
    "Minterms",
    "choice_vars",
    "mover_vars",
    "primed",
    "robot_vars",
]


class Encoding:
    """The BDD/ADD variables of one scenario's models and conversions to and from arrays.

    ``width`` x ``height`` is the grid, ``n_movers`` the number of movers. The dd manager
    ``bdd`` (reordering off) and the ADD manager ``adds`` share variable indices: dd index
    ``i`` is ADD variable ``i``, and index order is level order.
    """

    def __init__(self, width: int, height: int, n_movers: int, order: str | GroupOrder = "axis",
                 history: HistoryVars = HistoryVars()) -> None:
        self.vars: dict[str, IntVar] = declare(width, height, n_movers, history)
        self.width, self.height, self.n_movers, self.order = width, height, n_movers, order
        self.history = history
        layout = bit_layout(self.vars, order, n_movers, history)
        names = layout.names
        self._names = names
        self._bits = layout.bits  # MSB first
        self.bdd = dd.cudd.BDD()
        self.bdd.configure(reordering=False)
        for name in names:  # declared in index order: index == level
            self.bdd.add_var(name)
        if [var_index(self.bdd, n) for n in names] != list(range(len(names))):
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
        return self.vars[split_ref(ref)[0]].size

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

    def bit(self, index: int) -> Any:
        """Return the BDD of the single variable with index ``index``."""
        return self._var_fn(index)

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
        return swap(self.bdd, u, pairs)

    def next_to_current(self, u: Any, refs: Iterable[str], check: bool = True) -> Any:
        """Return ``u`` over next-state copies ``v'`` renamed to current ``v`` (for ``refs``)."""
        return self.rename(u, {r + "'": r for r in refs}, check)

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
        support = {var_index(self.bdd, n) for n in self.bdd.support(u)}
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
        matrix = unique_rows(matrix)
        leaves = [self.bdd.false, self.bdd.true]
        leaf_ids = np.ones(matrix.shape[0], dtype=np.int64)
        var_fns = {i: self._var_fn(i) for i in bits}
        return build_bottom_up(bits, matrix, leaf_ids, leaves,
                                lambda i, lo, hi: self.bdd.ite(var_fns[i], hi, lo))

    def add_relation(self, columns: Mapping[str, np.ndarray], values: np.ndarray) -> ADD:
        """Return the ADD that is ``values[i]`` on tuple ``i`` (duplicates add up), else 0."""
        bits, matrix, n = self._bit_columns(columns)
        vals = np.asarray(values, dtype=np.float64).reshape(-1)
        if vals.size != n:
            raise EncodingError(f"{vals.size} values for {n} tuples")
        if n == 0:
            return self.adds.zero
        matrix, inverse = unique_rows(matrix, return_inverse=True)
        summed = np.zeros(matrix.shape[0])
        np.add.at(summed, inverse, vals)
        keep = summed != 0.0
        matrix, summed = matrix[keep], summed[keep]
        if matrix.shape[0] == 0:
            return self.adds.zero
        leaf_values, leaf_ids = np.unique(summed, return_inverse=True)
        leaves = [self.adds.zero] + [self.adds.constant(float(v)) for v in leaf_values]
        var_adds = {i: self.adds.var(i) for i in bits}
        return build_bottom_up(bits, matrix, leaf_ids.reshape(-1) + 1, leaves,
                                lambda i, lo, hi: var_adds[i].ite(hi, lo))

    def to_add(self, u: Any) -> ADD:
        """Return the 0/1 ADD of BDD ``u`` (`symgame.symbolic.add.bdd_to_add`)."""
        return bdd_to_add(self.adds, u)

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

    def node_table(self, f: ADD | Any) -> NodeTable:
        """Return the node table of ADD or BDD ``f`` that `enumerate` lists (one Python step per node)."""
        return add_table(f) if isinstance(f, ADD) else bdd_table(f)

    def enumerate(self, f: ADD | Any, groups: Sequence[Sequence[str]], fixed: Mapping[int, bool] | None = None,
                  table: NodeTable | None = None) -> "Minterms":
        """Return every assignment where ``f`` is non-zero, as packed keys per group.

        ``f`` is an ADD or a BDD (converted to its 0/1 ADD); its support must lie within
        the groups' variables. Top-down over a node table, one numpy step per level.
        ``fixed`` (bit index -> value) lists only the assignments with those bits (a chunk:
        `symgame.symbolic.sparse_convert` streams a model by prefixes of its state key);
        ``table`` is ``f``'s node table from `node_table`, to list several chunks of one
        diagram without walking it again.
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
        else:
            support = [var_index(self.bdd, v) for v in self.bdd.support(f)]
        outside = [i for i in support if i not in owner]
        if outside:
            raise EncodingError(f"the diagram depends on {self._names_of(outside)}, outside the groups")
        if fixed and any(b not in owner for b in fixed):
            raise EncodingError(f"fixed bits {self._names_of(b for b in fixed if b not in owner)} are outside the groups")
        if table is None:
            table = self.node_table(f)
        packed, values = enumerate_top_down(table, sorted(owner), owner, len(words), fixed)
        keys = []
        for gi, layout in enumerate(layouts):
            w, base = placement[gi]
            mask = (1 << len(layout)) - 1
            keys.append((packed[w] >> base) & mask if (base or len(layout) < 63) else packed[w])
        return Minterms(self, [tuple(g) for g in groups], keys, values)
