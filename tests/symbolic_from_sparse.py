"""Test helper: convert an explicit `SparseGame` into a `SymbolicModel`, and decode results back.

Test infrastructure for the symbolic solvers (`symgame.symbolic.qualitative`,
`symgame.symbolic.value_iteration`, `symgame.symbolic.interval_iteration`): random explicit
games (paper section 2, Definition "Probabilistic Game") become symbolic models whose
values can be compared with `symgame.solving.solve_game` state by state; its own "minterm
arrays -> diagram" builder (`add_from_minterms`, `bdd_from_minterms`) is independent of
`symgame.symbolic.minterms`, so the two check each other.

**Mapping (collapsed form, the default).** The `SymbolicModel` has Player-1 states only;
Player 2's states are folded into the pairs ``(x, a)``:

* the symbolic states are the SparseGame's Player-1 states, numbered ``0, 1, ...`` in
  increasing SparseGame index; a state number is written in binary on the x bits, most
  significant bit first (``x_bits[0]``); codes ``>= n`` are unused and lie outside
  ``reachable``;
* action ``a`` of a state is the position of a choice row within its state's rows
  (``row = row_start[s] + a``), binary on the a bits (most significant first);
* a Player-1 row that leads with probability 1 to a Player-2 state ``p`` offers Player 2
  the choices ``c = 0, 1, ...``: the positions of ``p``'s rows within ``p``; each such row
  must lead to Player-1 states only;
* any other Player-1 row (a self-loop of an absorbing state, a distribution over Player-1
  states) is one choice ``c = 0``; it must not put probability on a Player-2 state other
  than by the Dirac case above;
* Player-2 states reached by no Player-1 row disappear; a Player-2 state that is reached
  must be neither goal nor bad (it has no symbolic state to carry the label).

With ``collapse=False`` every SparseGame state gets a code instead: a Player-1 state has
actions = its rows (each with the single choice 0), a Player-2 state the single action 0
whose choices are its rows. This accepts every SparseGame.

Every encoded state counts as reachable (whether or not the initial state reaches it), so
values can be compared at all states. The kind is ``"game"`` when some ``(x, a)`` offers
Player 2 two or more choices (there are c bits), else ``"mdp"`` when some state has two or
more actions, else ``"chain"``.

**Variable order.** dd and ADD variable ``i`` are the same variable: the a bits first
(``a0, a1, ...``, top of the order), then the c bits, then the state bits interleaved
``x0, y0, x1, y1, ...`` (``y_i`` the next-state copy of ``x_i``).

The decoders (`dense_state_values`, `dense_state_set`, `dense_relation`,
`decode_strategy`) expand diagrams into dense tables: for small models (tests) only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import dd.cudd
import numpy as np
import scipy.sparse as sp

from symgame.solving.qualitative import ChoiceGraph
from symgame.solving.sparse import PLAYER1, SparseGame
from symgame.symbolic.add import ADD, AddManager, bdd_to_add
from symgame.symbolic.dd_adapter import var_names_by_index
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.qualitative import SymbolicSolvingError

__all__ = [
    "SparseInputError",
    "SparseSymbolicModel",
    "add_from_minterms",
    "bdd_from_minterms",
    "decode_strategy",
    "dense_relation",
    "dense_state_set",
    "dense_state_values",
    "symbolic_from_sparse",
]

Column = tuple[Sequence[int], np.ndarray]
"""A group of variables (indices, most significant bit first) and one integer per minterm."""

MAX_CODE_BITS = 63
"""Most variables a minterm builder can pack into one ``uint64`` level code."""


class SparseInputError(SymbolicSolvingError):
    """A SparseGame that cannot be written in the requested symbolic form."""


# ---------------------------------------------------------------------------------------
# minterm arrays -> diagrams


def _level_codes(
    columns: Sequence[Column], level_of: Callable[[int], int]
) -> tuple[np.ndarray, list[int]]:
    """Return one ``uint64`` code per minterm (top level = highest bit) and the level order.

    The code concatenates every variable's bit in level order, so sorting the codes sorts
    the minterms in diagram order and the minterms below one node are contiguous.
    """
    entries: list[tuple[int, int, int, int]] = []
    sizes = {len(np.asarray(values)) for _, values in columns}
    if len(sizes) > 1:
        raise SparseInputError(f"all columns need one entry per minterm, got lengths {sizes}")
    n = sizes.pop() if sizes else 0
    arrays = []
    for k, (bits, values) in enumerate(columns):
        values = np.asarray(values, dtype=np.int64)
        width = len(bits)
        if values.size and (values.min() < 0 or values.max() >= 2**width):
            raise SparseInputError(
                f"column {k} holds values {values.min()}..{values.max()}, allowed are "
                f"0..{2**width - 1} on its {width} bit(s)"
            )
        arrays.append(values.astype(np.uint64))
        for j, var in enumerate(bits):
            entries.append((level_of(var), var, k, width - 1 - j))
    entries.sort()
    if len({var for _, var, _, _ in entries}) != len(entries):
        raise SparseInputError(f"a variable appears twice among the columns {entries}")
    if len(entries) > MAX_CODE_BITS:
        raise SparseInputError(
            f"{len(entries)} variables do not fit a uint64 code, at most {MAX_CODE_BITS}"
        )
    total = len(entries)
    codes = np.zeros(n, dtype=np.uint64)
    for pos, (_, _, k, shift) in enumerate(entries):
        bit = (arrays[k] >> np.uint64(shift)) & np.uint64(1)
        codes |= bit << np.uint64(total - 1 - pos)
    return codes, [var for _, var, _, _ in entries]


def _reduce_bottom_up(
    codes: np.ndarray,
    ids: np.ndarray,
    n_levels: int,
    n_ids: int,
    make_node: Callable[[int, int, int], None],
) -> int:
    """Return the id of the root of the reduced diagram over sorted unique ``codes``.

    ``ids[k]`` is the leaf id of minterm ``k``; id 0 is the zero leaf (minterms absent
    from ``codes`` lead there) and ids ``< n_ids`` exist. Level by level from the bottom,
    sibling pairs ``(lo, hi)`` are formed by dropping the lowest code bit; pairs with
    ``lo == hi`` need no node, the others are deduplicated with `np.unique` and each
    distinct pair becomes one node, ``make_node(level, lo, hi)`` (which must append it
    as id ``n_ids``, ``n_ids + 1``, ...). Python work is one call per diagram node; the
    minterms are handled by numpy.
    """
    if codes.size == 0:
        return 0
    for level in reversed(range(n_levels)):
        bit = (codes & np.uint64(1)).astype(bool)
        parent = codes >> np.uint64(1)
        first = np.ones(codes.size, dtype=bool)
        first[1:] = parent[1:] != parent[:-1]
        group = np.cumsum(first) - 1
        n_groups = int(group[-1]) + 1
        lo = np.zeros(n_groups, dtype=np.int64)
        hi = np.zeros(n_groups, dtype=np.int64)
        lo[group[~bit]] = ids[~bit]
        hi[group[bit]] = ids[bit]
        new_ids = lo.copy()
        split = lo != hi
        if split.any():
            width = n_ids  # every id is < width: (lo, hi) packs into one int64
            keys, inverse = np.unique(lo[split] * width + hi[split], return_inverse=True)
            for key in keys.tolist():
                lo_id, hi_id = divmod(key, width)
                make_node(level, lo_id, hi_id)
            new_ids[split] = n_ids + inverse.reshape(-1)
            n_ids += keys.size
        codes, ids = parent[first], new_ids
    return int(ids[0])


def add_from_minterms(
    mgr: AddManager, columns: Sequence[Column], values: np.ndarray
) -> ADD:
    """Return the ADD that is ``values[k]`` on minterm ``k`` and 0 elsewhere.

    ``columns`` gives the variables: each entry is (variable indices, most significant
    first; one integer per minterm). The result does not depend on variables outside
    ``columns``. Values of repeated minterms are summed. Cost:
    ``O(minterms * variables)`` numpy work plus one CUDD call per ADD node.
    """
    values = np.asarray(values, dtype=np.float64)
    if np.isnan(values).any():
        raise SparseInputError("ADD values must not be NaN")
    codes, order = _level_codes(columns, mgr.level_of)
    if codes.size != values.size:
        raise SparseInputError(f"{values.size} values for {codes.size} minterms")
    codes, inverse = np.unique(codes, return_inverse=True)
    sums = np.bincount(inverse.reshape(-1), weights=values, minlength=codes.size)
    keep = sums != 0
    codes, sums = codes[keep], sums[keep]
    leaves, leaf_ids = np.unique(sums, return_inverse=True)
    owned: list[ADD] = [mgr.zero] + [mgr.constant(v) for v in leaves.tolist()]
    variables = [mgr.var(i) for i in order]

    def make_node(level: int, lo: int, hi: int) -> None:
        owned.append(variables[level].ite(owned[hi], owned[lo]))

    root = _reduce_bottom_up(codes, leaf_ids.reshape(-1) + 1, len(order), len(owned), make_node)
    return owned[root]


def bdd_from_minterms(bdd: dd.cudd.BDD, columns: Sequence[Column]) -> Any:
    """Return the dd.cudd BDD of the set of minterms given by ``columns``.

    ``columns`` as in `add_from_minterms`; variable ``i`` is the dd variable with CUDD
    index ``i``. One ``bdd.ite`` per BDD node.
    """
    names = var_names_by_index(bdd)
    codes, order = _level_codes(columns, lambda i: bdd.level_of_var(names[i]))
    codes = np.unique(codes)
    owned = [bdd.false, bdd.true]
    variables = [bdd.var(names[i]) for i in order]

    def make_node(level: int, lo: int, hi: int) -> None:
        owned.append(bdd.ite(variables[level], owned[hi], owned[lo]))

    root = _reduce_bottom_up(codes, np.ones(codes.size, dtype=np.int64), len(order), 2,
                             make_node)
    return owned[root]


# ---------------------------------------------------------------------------------------
# SparseGame -> SymbolicModel


def _bits_for(count: int) -> int:
    """Return the number of bits that encode ``0 .. count - 1`` (0 for a single value)."""
    return max(0, math.ceil(math.log2(count))) if count > 1 else 0


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Return the concatenation of ``arange(start, start + length)`` over all pairs."""
    total = int(lengths.sum())
    shift = np.repeat(starts - (np.cumsum(lengths) - lengths), lengths)
    return np.arange(total, dtype=np.int64) + shift


def _triples(
    game: SparseGame, matrix: sp.csr_array, collapse: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(kept, state, action, choice, row)``: the encoded states and the triples.

    ``kept[s]`` says whether SparseGame state ``s`` gets a code; triple ``k`` says that
    state ``state[k]`` (a SparseGame index), action ``action[k]`` and choice ``choice[k]``
    use the distribution of matrix row ``row[k]``.
    """
    player = np.asarray(game.player)
    is_p1 = player == PLAYER1
    row_start = np.asarray(game.row_start, dtype=np.int64)
    owner = game.choice_owner()
    local = np.arange(game.n_choices, dtype=np.int64) - row_start[owner]
    if not collapse:
        p1_row = is_p1[owner]
        zeros = np.zeros(game.n_choices, dtype=np.int64)
        return (np.ones(game.n_states, dtype=bool), owner, np.where(p1_row, local, zeros),
                np.where(p1_row, zeros, local), np.arange(game.n_choices, dtype=np.int64))
    indptr, indices = matrix.indptr, matrix.indices
    nnz = np.diff(indptr)
    to_p2 = ~is_p1[indices]
    rows_p1 = np.flatnonzero(is_p1[owner])
    p2_mass = np.logical_or.reduceat(to_p2, indptr[:-1]) if indices.size else np.zeros(0, bool)
    head = indices[indptr[:-1]]
    dirac = (nnz == 1) & p2_mass
    if np.any(p2_mass[rows_p1] & ~dirac[rows_p1]):
        r = int(rows_p1[np.flatnonzero(p2_mass[rows_p1] & ~dirac[rows_p1])[0]])
        raise SparseInputError(
            f"choice row {r} of Player-1 state {owner[r]} puts probability on a Player-2 "
            "state without leading to it with probability 1; use collapse=False"
        )
    direct = rows_p1[~dirac[rows_p1]]
    via = rows_p1[dirac[rows_p1]]
    p2 = head[via]
    p2_states = np.unique(p2)
    goal, bad = np.asarray(game.goal, bool), np.asarray(game.bad, bool)
    if np.any(goal[p2_states] | bad[p2_states]):
        p = int(p2_states[np.flatnonzero(goal[p2_states] | bad[p2_states])[0]])
        raise SparseInputError(
            f"Player-2 state {p} is goal or bad; the collapsed form has no state to carry "
            "its label; use collapse=False"
        )
    counts = row_start[p2 + 1] - row_start[p2]
    p2_rows = _ranges(row_start[p2], counts)
    if np.any(p2_mass[p2_rows]):
        r = int(p2_rows[np.flatnonzero(p2_mass[p2_rows])[0]])
        raise SparseInputError(
            f"choice row {r} of Player-2 state {owner[r]} leads to a Player-2 state; "
            "use collapse=False"
        )
    state = np.concatenate([owner[direct], np.repeat(owner[via], counts)])
    action = np.concatenate([local[direct], np.repeat(local[via], counts)])
    choice = np.concatenate([np.zeros(direct.size, np.int64), local[p2_rows]])
    row = np.concatenate([direct, p2_rows])
    order = np.lexsort((choice, action, state))
    return is_p1, state[order], action[order], choice[order], row[order]


@dataclass(eq=False)
class SparseSymbolicModel(SymbolicModel):
    """A `SymbolicModel` made by `symbolic_from_sparse`, with the map back to the `SparseGame`."""

    collapsed: bool = True
    """Whether Player-2 states were folded into the pairs ``(x, a)`` (the module docstring)."""
    n_states: int = 0
    """The number of state codes in use (``0 .. n_states - 1``)."""
    sparse_state: Any = None
    """int array: state code -> SparseGame state."""
    code_of_state: Any = None
    """int array: SparseGame state -> state code, -1 if not encoded."""


def symbolic_from_sparse(game: SparseGame, *, collapse: bool = True) -> SparseSymbolicModel:
    """Return ``game`` as a `SparseSymbolicModel` with fresh dd and ADD managers.

    The mapping of states, actions and choices is the module docstring's.
    """
    ChoiceGraph.of(game)  # validates sizes, players and rows
    matrix = sp.csr_array(game.matrix, copy=True)
    matrix.sum_duplicates()
    matrix.eliminate_zeros()  # explicit zeros are no transitions
    kept, state, action, choice, row = _triples(game, matrix, collapse)
    code_of_state = np.where(kept, np.cumsum(kept) - 1, -1).astype(np.int64)
    sparse_state = np.flatnonzero(kept)
    n = sparse_state.size
    if code_of_state[game.initial] < 0:
        raise SparseInputError(
            f"initial state {game.initial} is a Player-2 state; the collapsed form has "
            "Player-1 states only; use collapse=False"
        )
    succ = matrix.indices

    n_x = max(1, _bits_for(n))
    n_a = _bits_for(int(action.max()) + 1)
    n_c = _bits_for(int(choice.max()) + 1)
    names = ([f"a{i}" for i in range(n_a)] + [f"c{i}" for i in range(n_c)]
             + [name for i in range(n_x) for name in (f"x{i}", f"y{i}")])
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=False)
    bdd.declare(*names)
    mgr = AddManager(len(names))
    a_bits = tuple(range(n_a))
    c_bits = tuple(range(n_a, n_a + n_c))
    x_bits = tuple(n_a + n_c + 2 * i for i in range(n_x))
    y_bits = tuple(n_a + n_c + 2 * i + 1 for i in range(n_x))

    x = code_of_state[state]
    lengths = np.diff(matrix.indptr)[row]
    entries = _ranges(matrix.indptr[row], lengths)
    transitions = add_from_minterms(
        mgr,
        [(x_bits, np.repeat(x, lengths)), (a_bits, np.repeat(action, lengths)),
         (c_bits, np.repeat(choice, lengths)), (y_bits, code_of_state[succ[entries]])],
        matrix.data[entries],
    )
    valid = bdd_from_minterms(bdd, [(x_bits, x), (a_bits, action), (c_bits, choice)])
    codes = np.arange(n, dtype=np.int64)

    def states(mask: np.ndarray) -> Any:
        return bdd_from_minterms(bdd, [(x_bits, codes[np.asarray(mask, bool)[sparse_state]])])

    per_state = np.bincount(x, minlength=n)
    self_loop = (lengths == 1) & (succ[matrix.indptr[row]] == state)
    absorbing = np.zeros(game.n_states, dtype=bool)
    loops = np.bincount(x, weights=self_loop.astype(np.float64), minlength=n)
    absorbing[sparse_state] = (per_state == 1) & (loops == 1)
    # a Player-2 state with a single row is no choice: without c bits the model is an MDP
    kind = "game" if n_c else ("mdp" if n_a else "chain")
    initial = np.zeros(game.n_states, dtype=bool)
    initial[game.initial] = True
    return SparseSymbolicModel(
        bdd=bdd,
        adds=mgr,
        x_bits=x_bits,
        y_bits=y_bits,
        a_bits=a_bits,
        c_bits=c_bits,
        reachable=states(np.ones(game.n_states, dtype=bool)),
        initial=states(initial),
        goal=states(game.goal),
        bad=states(game.bad),
        valid=valid,
        transitions=transitions,
        absorbing=states(absorbing),
        kind=kind,
        collapsed=collapse,
        n_states=n,
        sparse_state=sparse_state,
        code_of_state=code_of_state,
    )


# ---------------------------------------------------------------------------------------
# decoding (dense; small models only)


def dense_state_values(model: SymbolicModel, f: ADD) -> np.ndarray:
    """Return ``f`` (an ADD over the x bits) at every state code ``0 .. n - 1``."""
    table = f.to_dense(model.x_bits).reshape(-1)
    return table[: getattr(model, "n_states", table.size)]


def dense_state_set(model: SymbolicModel, u: Any) -> np.ndarray:
    """Return the BDD ``u`` over the x bits as a boolean array over state codes."""
    return dense_state_values(model, bdd_to_add(model.adds, u)) != 0


def dense_relation(model: SymbolicModel, u: Any) -> np.ndarray:
    """Return a BDD over ``(x, a)`` as a boolean array ``[state code, action code]``."""
    f = bdd_to_add(model.adds, u)
    table = f.to_dense(model.x_bits + model.a_bits)
    n_a = 2 ** len(model.a_bits)
    table = table.reshape(-1, n_a)
    return table[: getattr(model, "n_states", table.shape[0])] != 0


def decode_strategy(model: SparseSymbolicModel, game: SparseGame, strategy: Any) -> np.ndarray:
    """Return a symbolic Player-1 strategy as global SparseGame rows (-1 elsewhere).

    ``model`` must come from `symbolic_from_sparse` of ``game``. A Player-1 state with
    no action in ``strategy`` gets -1; one with several raises `SparseInputError`.
    """
    relation = dense_relation(model, strategy)
    count = relation.sum(axis=1)
    if np.any(count > 1):
        code = int(np.flatnonzero(count > 1)[0])
        raise SparseInputError(
            f"strategy is not a function: state code {code} has actions "
            f"{np.flatnonzero(relation[code]).tolist()}"
        )
    sparse_state = model.sparse_state
    result = np.full(game.n_states, -1, dtype=np.int64)
    chosen = np.argmax(relation, axis=1)
    is_p1 = np.asarray(game.player)[sparse_state] == PLAYER1
    take = (count == 1) & is_p1
    rows = np.asarray(game.row_start)[sparse_state[take]] + chosen[take]
    result[sparse_state[take]] = rows
    return result
