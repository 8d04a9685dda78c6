"""Reach-avoid probabilities of Markov chains: graph precomputation, then a linear solve.

Used for the induced chain of a strategy pair and for lifted strategies (paper section 2,
"induced MC"; docs/semantics.md section 8: the lifted chain's ``P [ !collision U goal ]`` is the
exact safety of a strategy). The value-0 and value-1 states are found by graph search
(`symgame.solving.qualitative`), exactly; on the remaining states ``U`` the probabilities are
the unique solution of ``(I - P_UU) x = b`` with ``b = P_U,one @ 1``: every state of ``U``
leaves ``U`` with positive probability within ``|U|`` steps, so ``P_UU`` has spectral
radius < 1 and the system is non-singular.

`CodedChain` is a chain whose probabilities are stored once per distinct value (the
explicit engine's lifted and naive chains); the compiled solver reads its codes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from symgame.solving.bellman import BellmanSystem, iterate_blocks, layer_bounds
from symgame.solving.interval import (
    GUESS_EVERY,
    GUESS_SWEEPS,
    ROUNDING_PER_SWEEP,
    ROUNDING_SLACK,
    SLOW_FACTOR,
    SLOW_WINDOW,
    IntervalRun,
    interval_iteration,
    upper_is_slow,
)
from symgame.solving.qualitative import (
    ChoiceGraph,
    SolvingError,
    attractor,
    chain_almost_sure,
    failing_states,
    validate_game,
)
from symgame.solving.sparse import SparseGame

DIRECT_LIMIT = 200_000
"""Largest number of undecided states that ``method="auto"`` solves with a sparse LU."""

CHAIN_METHODS = ("auto", "direct", "iterative", "jacobi", "gauss-seidel", "interval", "interval-blocks")
"""Allowed ``method`` values of `solve_chain`."""


@dataclass(frozen=True, eq=False)
class ChainSolution:
    """Reach-avoid probabilities of a Markov chain and how they were obtained.

    ``method`` is the solver actually used: ``"graph"`` (nothing left after the qualitative
    analysis), ``"direct"`` (sparse LU), ``"bicgstab"``, ``"bicgstab+jacobi"`` (Krylov
    solver did not reach the tolerance, finished by Jacobi iteration), ``"jacobi"`` or
    ``"gauss-seidel"`` or ``"interval"``.
    ``residual`` is the max-norm of ``(I - P_UU) x - b`` on the undecided states.
    ``upper`` is a sound upper bound per state for ``"interval"`` (then ``values`` is the
    sound lower bound and ``upper_iterations`` counts the upper sweeps), None otherwise.
    """

    values: np.ndarray
    positive: np.ndarray
    almost_sure: np.ndarray
    method: str
    iterations: int
    residual: float
    seconds: float
    upper: np.ndarray | None = None
    upper_iterations: int = 0

    def interval(self, state: int) -> tuple[float, float]:
        """Return ``(lower, upper)`` of ``state`` (both the computed value without an upper bound)."""
        upper = self.values if self.upper is None else self.upper
        return float(self.values[state]), float(upper[state])


class _DecodedMatrix:
    """The ``matrix`` of a `CodedChain`: its float64 CSR, decoded from the codes on first use and kept."""

    def __get__(self, chain: "CodedChain | None", owner: type | None = None) -> Any:
        if chain is None:
            return self
        matrix = chain.__dict__.get("matrix")
        if matrix is None:
            coded = chain.coded
            # the structure arrays are shared; only the float64 values are new
            matrix = sp.csr_array((chain.table[coded.data], coded.indices, coded.indptr), shape=coded.shape)
            matrix.has_sorted_indices = coded.has_sorted_indices
            chain.__dict__["matrix"] = matrix
        return matrix

    def __set__(self, chain: "CodedChain", matrix: Any) -> None:
        chain.__dict__["matrix"] = matrix


@dataclass(frozen=True, eq=False)
class CodedChain(SparseGame):
    """A Markov chain whose probabilities are stored once per distinct value.

    ``coded`` is the transition matrix (one row per state) with the ``uint16`` code of
    each entry's probability as its data, ``table[code]`` the probability (the exact
    double: decoding is bit for bit). A chain of the world has a few distinct
    probabilities (``1/k`` for a mover with k free neighbours, a slip's two values), so
    its entries need 2 bytes instead of 8 (docs/performance.md). The chain solver reads
    the codes (`solve_chain` with the compiled kernels); everything else that reads
    ``matrix`` (exports, controllers, the numpy solvers) gets the float64 matrix, decoded
    on first use and kept. Built with ``matrix=None``.
    """

    coded: sp.csr_array | None = None
    table: np.ndarray | None = None

    matrix = _DecodedMatrix()  # type: ignore[assignment]  # the inherited field, decoded lazily

    @property
    def n_choices(self) -> int:
        """Return the number of choice rows (one per state) without decoding."""
        return int(self.coded.shape[0])

    @property
    def n_transitions(self) -> int:
        """Return the number of stored entries without decoding."""
        return int(self.coded.nnz)

    @property
    def decoded(self) -> bool:
        """Whether ``matrix`` has been decoded (and is kept) already."""
        return self.__dict__.get("matrix") is not None


def chain_rows(chain: SparseGame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Return ``(indptr, indices, data, table)`` of a chain's rows: ``data`` the codes and ``table``
    their values for a `CodedChain` not yet decoded, else the float64 data and None."""
    if isinstance(chain, CodedChain) and not chain.decoded:
        c = chain.coded
        return c.indptr, c.indices, c.data, chain.table
    m = chain.matrix
    return m.indptr, m.indices, m.data, None


def _validate(chain: SparseGame) -> None:
    """`validate_game` of a chain, without decoding a `CodedChain` (only its shapes are read)."""
    if isinstance(chain, CodedChain):
        validate_game(SparseGame(chain.player, chain.row_start, chain.coded, chain.goal, chain.bad, chain.initial))
    else:
        validate_game(chain)


def check_chain(chain: SparseGame) -> None:
    """Raise `SolvingError` unless every state of ``chain`` has exactly one choice."""
    counts = np.diff(np.asarray(chain.row_start))
    if np.any(counts != 1):
        s = int(np.flatnonzero(counts != 1)[0])
        raise SolvingError(f"state {s} has {counts[s]} choices; a Markov chain needs exactly 1")


def solve_chain(
    chain: SparseGame,
    *,
    tolerance: float = 1e-10,
    method: str = "auto",
    max_iterations: int = 1_000_000,
    at_initial: bool = False,
) -> ChainSolution:
    """Return the probabilities of ``!bad U goal`` from every state of ``chain``.

    ``method``: ``"direct"`` (scipy ``spsolve``), ``"iterative"`` (BiCGSTAB with a
    diagonal preconditioner and relative residual ``tolerance``, finished by Jacobi
    iteration if it stalls), ``"jacobi"`` (Jacobi iteration until the max change is below
    ``tolerance`` -- not a sound error bound), ``"gauss-seidel"`` (block Gauss-Seidel from
    0 with one block per layer of the attractor towards goal, as in
    `symgame.solving.numeric.solve_game`, until the geometrically extrapolated remaining
    change is below ``tolerance`` -- a heuristic too; the iterates are lower bounds) or
    ``"auto"`` (direct up to `DIRECT_LIMIT` undecided states, iterative above), or
    ``"interval"``: the block Gauss-Seidel lower iterate from 0 and an upper iterate from 1
    until ``upper - lower <= tolerance`` at the initial state (every state if
    ``at_initial`` is False); both bounds are sound (`symgame.solving.interval`: no
    deflation needed in a chain). ``"interval"`` runs the compiled in-place kernels of
    `symgame.solving.chain_kernels` (`_compiled_interval`), ``"interval-blocks"`` the same
    iteration with the numpy blocks of `symgame.solving.bellman` (the reference: both give
    the same doubles; also the fallback without numba).
    """
    start = time.perf_counter()
    if method not in CHAIN_METHODS:
        raise SolvingError(f"unknown chain method {method!r}, allowed are {CHAIN_METHODS}")
    if not tolerance > 0:
        raise SolvingError(f"tolerance must be > 0, got {tolerance}")
    check_chain(chain)
    if method == "interval":
        # numba is imported on the first chain solved, not with the package (about 60 MB, 0.5 s)
        from symgame.solving import chain_kernels

        if chain_kernels.AVAILABLE:
            return _compiled_interval(chain, tolerance, max_iterations, at_initial, start)
    graph = ChoiceGraph.of(chain)
    goal = np.asarray(chain.goal, dtype=bool)
    ranks = attractor(graph, goal, blocked=failing_states(chain))
    positive = ranks >= 0
    almost_sure = chain_almost_sure(graph, goal, positive)
    undecided = positive & ~almost_sure
    values = almost_sure.astype(np.float64)
    n_u = int(undecided.sum())
    if n_u == 0:
        return ChainSolution(values, positive, almost_sure, "graph", 0, 0.0,
                             time.perf_counter() - start, upper=values.copy())
    if method in ("interval", "interval-blocks"):
        states = np.flatnonzero(undecided)
        states = states[np.argsort(ranks[states], kind="stable")]
        system = BellmanSystem.build(chain, states, almost_sure, graph)
        bounds = layer_bounds(ranks[states])
        # the iteration needs only the operator: the graph (successor and predecessor
        # arrays, about 1.5x the chain's own matrix) goes before the vectors of the two
        # iterates and the Gauss-Seidel blocks are allocated (docs/performance.md)
        del graph, ranks
        where = np.flatnonzero(states == chain.initial)
        watch = int(where[0]) if where.size and at_initial else None
        run = interval_iteration(system, bounds, np.zeros(states.size, dtype=bool), watch,
                                 tolerance, max_iterations, deflate=False)
        residual = float(np.abs(system.apply(run.lower) - run.lower).max())
        values[states] = run.lower
        upper = values.copy()
        upper[states] = run.upper
        return ChainSolution(values, positive, almost_sure, "interval", run.lower_sweeps, residual,
                             time.perf_counter() - start, upper=upper, upper_iterations=run.upper_sweeps)
    if method == "gauss-seidel":
        states = np.flatnonzero(undecided)
        states = states[np.argsort(ranks[states], kind="stable")]
        system = BellmanSystem.build(chain, states, almost_sure, graph)
        x, iterations, _ = iterate_blocks(system, layer_bounds(ranks[states]), tolerance, max_iterations,
                                          relative=False)
        residual = float(np.abs(system.apply(x) - x).max())
        values[states] = np.clip(x, 0.0, 1.0)
        return ChainSolution(values, positive, almost_sure, "gauss-seidel", iterations, residual,
                             time.perf_counter() - start)
    p = sp.csr_array(chain.matrix)[undecided]
    p_uu = sp.csr_array(p[:, undecided])
    b = np.asarray(p[:, almost_sure].sum(axis=1)).ravel()
    system = sp.csr_array(sp.identity(n_u, format="csr") - p_uu)
    if method == "auto":
        method = "direct" if n_u <= DIRECT_LIMIT else "iterative"
    iterations = 0
    if method == "direct":
        x = np.asarray(spla.spsolve(sp.csc_array(system), b)).ravel()
        used = "direct"
    elif method == "iterative":
        x, iterations, used = _krylov(system, b, tolerance, max_iterations)
    else:
        x, iterations = _jacobi(system, b, tolerance, max_iterations, np.zeros(n_u))
        used = "jacobi"
    x = np.clip(x, 0.0, 1.0)
    residual = float(np.abs(system @ x - b).max())
    values[undecided] = x
    return ChainSolution(values, positive, almost_sure, used, iterations, residual,
                         time.perf_counter() - start)


def _qualitative(chain: SparseGame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(rank, positive, almost_sure)`` of a chain by two backward searches (compiled).

    The same sets and ranks as `attractor` and `chain_almost_sure` on the `ChoiceGraph`,
    from one predecessor list (int32 where the states allow) freed before returning.
    """
    from symgame.solving import chain_kernels as kernels

    _validate(chain)
    rows = chain_rows(chain)
    n = chain.n_states
    # int32 offsets and indices while they fit: the predecessor lists are the largest arrays here
    pred_indptr = np.zeros(n + 1, dtype=np.int32 if rows[1].size < 2**31 - 1 else np.int64)
    empty_row = kernels.count_predecessors(*rows, pred_indptr)
    if empty_row >= 0:
        raise SolvingError(f"choice row {empty_row} has no successor with positive probability")
    pred = np.empty(int(pred_indptr[-1]), dtype=np.int32 if n < 2**31 - 1 else np.int64)
    kernels.fill_predecessors(*rows, pred_indptr, pred)
    goal = np.asarray(chain.goal, dtype=bool)
    queue = np.empty(n, dtype=pred.dtype)
    rank = np.empty(n, dtype=np.int32)
    kernels.backward_layers(pred_indptr, pred, goal, failing_states(chain), queue, rank)
    positive = rank >= 0
    can_fail = np.empty(n, dtype=np.int32)
    kernels.backward_layers(pred_indptr, pred, ~positive, goal, queue, can_fail)
    almost_sure = positive & (can_fail < 0)
    del pred, pred_indptr, queue, can_fail
    return rank, positive, almost_sure


def _compiled_interval(chain: SparseGame, tolerance: float, max_iterations: int, at_initial: bool,
                       start: float) -> ChainSolution:
    """Return `solve_chain` with ``method="interval"`` by the kernels of `symgame.solving.chain_kernels`.

    The control flow is that of `interval_iteration` for a chain (no deflation, no
    Player-2 replies): the same sweeps, the same stopping rule and the same verified
    guesses once the upper iterate is slow, so every bound and sweep count is that of the
    numpy blocks. Memory: the chain, one copy of its undecided rows in attractor order
    (local columns, the constant ``b`` per row) and one float64 vector per iterate; the
    least upper iterate ``best`` is allocated only if the upper iterate ever rises (it
    never does in exact arithmetic).
    """
    from symgame.solving import chain_kernels as kernels

    rank, positive, almost_sure = _qualitative(chain)
    undecided = positive & ~almost_sure
    n_u = int(np.count_nonzero(undecided))
    values = almost_sure.astype(np.float64)
    if n_u == 0:
        return ChainSolution(values, positive, almost_sure, "graph", 0, 0.0,
                             time.perf_counter() - start, upper=values.copy())
    index_type = np.int32 if chain.n_states < 2**31 - 1 else np.int64
    order = np.empty(n_u, dtype=index_type)
    kernels.sort_by_rank(rank, undecided, order)
    bounds = np.asarray(layer_bounds(rank[order]), dtype=np.int64)
    del rank
    kind = np.full(chain.n_states, kernels.ZERO, dtype=np.int8)
    kind[almost_sure] = kernels.ONE
    kind[undecided] = kernels.UNDECIDED
    del undecided
    run = _ChainRun.of(chain, kind, order, bounds)
    del kind
    watch = None
    if at_initial:
        where = np.flatnonzero(order == chain.initial)
        watch = int(where[0]) if where.size else None
    result = run.interval(watch, tolerance, max_iterations)
    residual = float(kernels.jacobi_residual(*run.rows, result.lower))
    values[order] = result.lower
    upper = values.copy()
    upper[order] = result.upper
    return ChainSolution(values, positive, almost_sure, "interval", result.lower_sweeps, residual,
                         time.perf_counter() - start, upper=upper, upper_iterations=result.upper_sweeps)


class _ChainRun:
    """The in-place interval iteration of one chain's undecided rows (`_compiled_interval`)."""

    kernels: Any = None
    """`symgame.solving.chain_kernels`, imported with the first run."""

    def __init__(self, rows: tuple, bounds: np.ndarray) -> None:
        from symgame.solving import chain_kernels

        self.kernels = chain_kernels
        self.rows = rows  # (indptr, indices, data, table, constant) of the local rows
        self.bounds = bounds
        self.n = int(rows[4].size)
        self.buf = np.empty(int(np.diff(bounds).max(initial=0)))
        self.none = np.empty(0)

    @classmethod
    def of(cls, chain: SparseGame, kind: np.ndarray, order: np.ndarray, bounds: np.ndarray) -> _ChainRun:
        """Return the run of the undecided states ``order`` (``kind`` per state: `chain_kernels.ZERO` ...)."""
        from symgame.solving import chain_kernels as kernels

        indptr, indices, data, table = chain_rows(chain)
        n_u = order.size
        nnz = int(indptr[-1])  # the local rows have at most the chain's entries
        index_type = np.int32 if max(n_u, nnz) < 2**31 - 1 else np.int64
        local_indptr = np.zeros(n_u + 1, dtype=index_type)
        kernels.count_local(indptr, indices, kind, order, local_indptr)
        nnz = int(local_indptr[-1])
        local_of = np.full(chain.n_states, -1, dtype=index_type)
        local_of[order] = np.arange(n_u, dtype=index_type)
        local_indices = np.empty(nnz, dtype=index_type)
        local_data = np.empty(nnz, dtype=data.dtype)  # codes stay codes (2 bytes an entry)
        constant = np.empty(n_u)
        kernels.fill_local(indptr, indices, data, table, kind, order, local_of, local_indptr, local_indices,
                           local_data, constant)
        del local_of
        return cls((local_indptr, local_indices, local_data, table, constant), bounds)

    def sweep(self, x: np.ndarray, best: np.ndarray | None = None) -> None:
        """One sweep of ``x`` in place (``best = min(best, x)`` too when given)."""
        self.kernels.sweep(*self.rows, self.bounds, x, self.buf, self.none if best is None else best, -1)

    def sweep_upper(self, x: np.ndarray, best: np.ndarray | None) -> np.ndarray | None:
        """One sweep of the upper iterate; return ``best`` (allocated here if ``x`` would rise)."""
        if best is not None:
            self.sweep(x, best)
            return best
        stopped = self.kernels.sweep(*self.rows, self.bounds, x, self.buf, self.none, 0)
        if stopped < 0:
            return None  # monotone: the least upper iterate is ``x`` itself
        # ``x`` would rise in block ``stopped``: from here on keep the least iterate apart
        best = x.copy()
        self.kernels.sweep(*self.rows, self.bounds, x, self.buf, best, stopped)
        return best

    @staticmethod
    def gap(upper: np.ndarray, lower: np.ndarray, watch: int | None) -> float:
        """Return ``upper - lower`` at ``watch`` (the widest over all states if None)."""
        if watch is None:
            return float((upper - lower).max(initial=0.0))
        return float(upper[watch] - lower[watch])

    def guess(self, lower: np.ndarray, delta: float) -> np.ndarray | None:
        """Return `symgame.solving.interval.verified_guess` for the chain (no deflation)."""
        x = np.minimum(lower + delta, 1.0)
        previous = x.copy()
        for _ in range(GUESS_SWEEPS):
            self.sweep(x)
            if bool((x <= previous + ROUNDING_PER_SWEEP).all()):
                return x
            if bool((x < lower).any()):
                return None
            previous[:] = x
        return None

    def interval(self, watch: int | None, precision: float, max_sweeps: int) -> IntervalRun:
        """Run `interval_iteration`'s loop for a chain: lower iterate from 0, upper from 1."""
        low = np.zeros(self.n)
        up = np.ones(self.n)
        best: np.ndarray | None = None
        low_sweeps = up_sweeps = 0

        def width() -> float:
            return self.gap(up if best is None else best, low, watch)

        goal = max(precision - 2 * ROUNDING_SLACK, precision / 2)
        settle = 0
        rounds, last_width, guessing, guessed = 0, None, False, False
        while True:
            if width() <= goal or low_sweeps >= max_sweeps:
                break
            rounds += 1
            self.sweep(low)
            low_sweeps += 1
            if guessing:
                if rounds % GUESS_EVERY == 0:
                    guess = self.guess(low, 0.9 * goal)
                    if guess is not None:
                        guessed = True
                        if best is None:
                            best = up.copy()
                        np.minimum(best, guess, out=best)
                continue
            best = self.sweep_upper(up, best)
            up_sweeps += 1
            if rounds % SLOW_WINDOW == 0:
                now = width()
                guessing = rounds >= max(4 * SLOW_WINDOW, settle // 2) and last_width is not None and upper_is_slow(
                    last_width, now, goal, SLOW_FACTOR * (settle + rounds))
                last_width = now
        upper = up if best is None else best
        # float64 rounding: widen outwards by the allowance of docs/certified.md, within [0, 1]
        np.subtract(low, ROUNDING_SLACK, out=low)
        np.maximum(low, 0.0, out=low)
        np.add(upper, ROUNDING_SLACK, out=upper)
        np.minimum(upper, 1.0, out=upper)
        gap = self.gap(upper, low, watch)
        return IntervalRun(lower=low, upper=upper, gap=gap, converged=gap <= precision, lower_sweeps=low_sweeps,
                           upper_sweeps=up_sweeps, replies=1, guessed=guessed)


def certify_chain(chain: SparseGame, precision: float) -> ChainSolution:
    """Return `solve_chain` by interval iteration until ``upper - lower <= precision`` at the initial state."""
    return solve_chain(chain, tolerance=precision, method="interval", at_initial=True)


def reach_probabilities(
    chain: SparseGame, *, tolerance: float = 1e-10, method: str = "auto"
) -> np.ndarray:
    """Return ``P [ !bad U goal ]`` for every state of ``chain`` (see `solve_chain`)."""
    return solve_chain(chain, tolerance=tolerance, method=method).values


def _krylov(
    system: sp.csr_array, b: np.ndarray, tolerance: float, max_iterations: int
) -> tuple[np.ndarray, int, str]:
    """Solve ``system x = b`` by preconditioned BiCGSTAB, falling back to Jacobi."""
    diagonal = system.diagonal()
    preconditioner = spla.LinearOperator(system.shape, matvec=lambda v: v / diagonal,
                                         dtype=np.float64)
    count = [0]

    def tick(_: np.ndarray) -> None:
        count[0] += 1

    x, info = spla.bicgstab(system, b, rtol=tolerance, atol=0.0, M=preconditioner,
                            maxiter=max_iterations, callback=tick)
    if info == 0 and np.all(np.isfinite(x)):
        return x, count[0], "bicgstab"
    start = np.clip(np.nan_to_num(x), 0.0, 1.0)
    x, more = _jacobi(system, b, tolerance, max_iterations, start)
    return x, count[0] + more, "bicgstab+jacobi"


def _jacobi(
    system: sp.csr_array, b: np.ndarray, tolerance: float, max_iterations: int, x: np.ndarray
) -> tuple[np.ndarray, int]:
    """Iterate ``x <- D^-1 (b - (A - D) x)`` until the max change is below ``tolerance``."""
    diagonal = system.diagonal()
    off = sp.csr_array(system - sp.diags_array(diagonal))
    for it in range(1, max_iterations + 1):
        new = (b - off @ x) / diagonal
        change = float(np.abs(new - x).max())
        x = new
        if change < tolerance:
            return x, it
    return x, max_iterations
