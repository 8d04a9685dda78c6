"""Interval iteration: a lower and an upper bound of every value, iterated until they meet.

Paper section 2 (objective ``P [ !bad U goal ]``, docs/semantics.md section 3); user-facing
description and measurements in docs/certified.md. Value
iteration from 0 gives lower bounds only; its classic stopping rule ("the last change was
small") proves nothing. This module adds a sound upper bound that converges, so that the
solvers can stop when ``upper - lower <= precision`` at the initial state.

Upper bound of an MDP (Player 1 only): iterate the Bellman operator from 1 on the
undecided states. The graph analysis already fixed value 0 and value 1 exactly, but
Player 1's end components (ECs) inside the undecided states still give the operator
fixpoints above the value (a state that can loop forever keeps its 1). So after every
sweep the maximal end components (MECs) are *deflated*::

    U(s) <- min(U(s), max_{(t, a) exit of C} sum_s' P(t, a, s') U(s') + b(t, a))   s in C

where an exit of the MEC ``C`` is a choice of a state of ``C`` that does not stay in
``C``. Sound: a play that never takes an exit stays in ``C`` forever, where there is no
goal, so the value of every state of ``C`` is at most the best exit's value. With
deflation the upper iterate converges to the value (Brazdil et al., ATVA 2014; Kelmendi,
Kraemer, Kretinsky, Weininger, CAV 2018). Collapsing the MECs (Haddad and Monmege; Baier
et al., CAV 2017) would give the same limit, but needs a second quotient matrix; deflation
reuses the operator as it is.

Upper bound of a game: for every memoryless Player-2 strategy ``sigma2``, the value of
Player 1's MDP with ``sigma2`` fixed is at least the game's value (Player 2 can do no
better than his best reply, and ``sigma2`` is one possible reply). We take ``sigma2`` from
the lower iterate (per Player-2 state the first choice minimising ``P L``) and bound that
MDP from above as above. Once the lower iterate is close enough to the value, these
choices minimise ``P V`` too, and such a ``sigma2`` is optimal (see
`symgame.solving.strategy`), so the upper bound converges to the game's value; while it
is not yet, ``sigma2`` is recomputed from the improved lower iterate. This is the game
analogue of Haddad and Monmege's interval iteration with the "simple end components" of
Kelmendi et al. replaced by the MECs of one Player-2 reply, chosen over the widest-path
propagation (Phalakarn et al., CAV 2020) and sound value iteration (Azeem et al.) because
it reuses the block Gauss-Seidel kernel of `symgame.solving.bellman` unchanged (see
docs/certified.md for the measured sweeps).

Markov chains need no deflation: after the graph precomputation no undecided state lies
in a bottom SCC (one without goal has value 0, one with goal is goal), so the operator has
a unique fixpoint on the undecided states and both iterates converge to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from symgame.progress import iteration_ticker
from symgame.solving.bellman import Block, BellmanSystem, extended_zeros, ranges
from symgame.solving.kernels import CompiledSweep, compiled_sweep
from symgame.solving.qualitative import ChoiceGraph, attractor, compiled_graph_kernels, first_in_group

ROUNDING_PER_SWEEP = 16 * 2.0**-52
"""Float64 rounding error of one evaluation of ``P x + b`` (about 3.6e-15).

Each state is a sum of products of probabilities and values in [0, 1]; with rows of fewer
than 16 entries the rounding error is below ``16 * 2**-52``."""

ROUNDING_SLACK = 4 * ROUNDING_PER_SWEEP
"""Outward widening of the final bounds for float64 rounding (about 1.4e-14).

An allowance, not a proof: it covers the rounding of a few evaluations; errors of earlier
sweeps are damped by the iteration (a monotone contraction on the undecided states) rather
than added up. tests/test_certified.py checks the intervals against exact rationals."""

MEASURE_EVERY = 4
"""The lower iterate of a game measures its change every this many sweeps before the first reply."""

GUESS_SWEEPS = 8
"""Sweeps `verified_guess` runs from its guess before it gives up."""

GAME_GUESS_SWEEPS = 2
"""Sweeps of a game's guess (verified by the game's operator, no MEC levelling): a guess that does
not verify within two sweeps rarely does later, and a failed try would cost `GUESS_SWEEPS` sweeps."""

GUESS_EVERY = 16
"""Lower sweeps between two tries of `verified_guess` once the upper iterate is slow."""

SLOW_WINDOW = 16
"""Every this many sweeps `interval_iteration` estimates how fast the interval shrinks."""

SLOW_FACTOR = 10
"""The upper iterate counts as slow when it needs more than this many times the sweeps run so far."""

SLOW_AFTER = 8 * SLOW_WINDOW
"""The slow test waits for half the lower sweeps before the first reply, but never longer than this."""

__all__ = ["GAME_GUESS_SWEEPS", "GUESS_EVERY", "GUESS_SWEEPS", "MEASURE_EVERY", "ROUNDING_PER_SWEEP", "ROUNDING_SLACK", "SLOW_AFTER", "SLOW_FACTOR", "SLOW_WINDOW", "Deflation", "strong_components",
           "IntervalRun", "Sweeper", "closed_rows", "end_components", "interval_iteration", "local_rows",
           "player2_reply", "restrict", "upper_is_slow", "verified_guess"]


def local_rows(graph: ChoiceGraph, states: np.ndarray) -> np.ndarray:
    """Return the global choice rows of ``states`` in the local row order of `BellmanSystem.build`."""
    lo = graph.row_start[states]
    return ranges(lo, graph.row_start[states + 1] - lo)


def closed_rows(graph: ChoiceGraph, states: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Return, per local row of ``states``, whether all its successors lie in the boolean set ``inside``."""
    return ~graph.any_successor_in(~inside)[local_rows(graph, states)]


@dataclass(eq=False)
class Sweeper:
    """An iterate of a `BellmanSystem`, advanced by block Gauss-Seidel (``parts``) or Jacobi sweeps.

    ``x`` is the extended iterate of `extended_zeros` (the constant 1 in its last entry).
    ``parts`` is the compiled kernel of `symgame.solving.kernels` when ``SYMGAME_KERNEL`` asks
    for it (and numba is installed), else the numpy blocks of `BellmanSystem.blocks_at`.
    """

    system: BellmanSystem
    parts: list[Block] | CompiledSweep | None
    x: np.ndarray
    sweeps: int = 0

    @classmethod
    def start(cls, system: BellmanSystem, bounds: np.ndarray | None, value: float) -> Sweeper:
        """Return a sweeper from the constant ``value`` (0: lower, 1: upper); Jacobi if ``bounds`` is None."""
        x = extended_zeros(system.states.size)
        x[:-1] = value
        if bounds is None:
            return cls(system, None, x)
        compiled = compiled_sweep(system, bounds)
        return cls(system, system.blocks_at(bounds) if compiled is None else compiled, x)

    @property
    def values(self) -> np.ndarray:
        """Return the iterate on the system's states (a view)."""
        return self.x[:-1]

    def sweep(self, measure: bool = True) -> float:
        """Run one sweep and return the largest absolute change (0.0 without ``measure``).

        Measuring costs a subtraction, an absolute value and a maximum per block (a
        fifth of a chain's sweep, docs/performance.md), so callers that do not look at
        the change pass ``measure=False``.
        """
        self.sweeps += 1
        if self.parts is None:
            new = self.system.apply(self.values)
            largest = float(np.abs(new - self.values).max(initial=0.0)) if measure else 0.0
            self.x[:-1] = new
            return largest
        if isinstance(self.parts, CompiledSweep):
            return self.parts.sweep(self.x, measure)
        largest = 0.0
        x = self.x
        for part in self.parts:
            new = part.apply(x)
            where = slice(part.first, part.stop) if part.order is None else part.first + part.order
            if measure:
                largest = max(largest, float(np.abs(new - x[where]).max(initial=0.0)))
            x[where] = new
        return largest


def restrict(system: BellmanSystem, keep: np.ndarray) -> BellmanSystem:
    """Return ``system`` with only the local rows ``keep`` (boolean; every state keeps at least one)."""
    counts = np.bincount(np.repeat(np.arange(system.states.size), system.counts)[keep],
                         minlength=system.states.size)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return BellmanSystem(
        states=system.states, matrix=sp.csr_array(system.matrix[np.flatnonzero(keep)]),
        constant=system.constant[keep], starts=starts, row_sign=system.row_sign[keep],
        state_sign=system.state_sign, has_minimiser=system.has_minimiser)


def player2_reply(system: BellmanSystem, lower: np.ndarray) -> np.ndarray:
    """Return the local rows to keep for Player 2's reply to ``lower``: per Player-2 state its first
    row minimising ``P lower + b``, and every row of Player-1 states."""
    n = system.states.size
    q = system.matrix @ lower + system.constant
    owner = np.repeat(np.arange(n), system.counts)
    minimiser = system.state_sign < 0
    # min_a q = -max_a (-q)
    best = -np.maximum.reduceat(-q, system.starts)
    chosen = first_in_group(minimiser[owner] & (q <= best[owner]), owner, n)
    keep = ~minimiser[owner]
    keep[chosen[minimiser]] = True
    return keep


def strong_components(n: int, source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Return a strongly connected component number per node of the graph with ``n`` nodes and
    the edges ``source[k] -> target[k]`` (``source`` ascending).

    Compiled (`symgame.solving.graph_kernels.strong_components`, over the edges as they are)
    when numba is there and the graph is large; otherwise scipy's ``connected_components``,
    which makes a float64 CSR copy of the graph. The partitions are the same; the numbers
    may differ, and callers only compare them.
    """
    kernels = compiled_graph_kernels(n)
    if kernels is None:
        graph = sp.csr_array((np.ones(target.size, dtype=np.int8), (source, target)), shape=(n, n))
        return connected_components(graph, directed=True, connection="strong")[1]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(source, minlength=n), out=indptr[1:])
    label = np.empty(n, dtype=np.int32)
    kernels.strong_components(indptr, target, label)
    return label


def end_components(system: BellmanSystem, closed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(mec, staying)``: the MEC number of every local state (-1 outside any) and, per local
    row, whether it is one of its MEC's own choices.

    ``closed[r]`` says whether row ``r`` keeps all its mass inside the system's states. The
    classic decomposition, vectorised: take the graph of the closed rows, cut it into SCCs,
    drop the rows that leave their state's SCC and the rows into states left without any
    row, and repeat until nothing changes; the SCCs of the remaining states are the MECs.
    Each round is one `strong_components` call; SCCs only ever split, so few rounds.
    """
    n = system.states.size
    m = system.matrix
    n_rows = m.shape[0]
    # int32 where it suffices: the temporaries here are the game solve's memory peak
    # (docs/performance.md); the decomposition itself is the same
    itype = np.int32 if max(n, n_rows) < 2**31 - 1 else np.int64
    owner = np.repeat(np.arange(n, dtype=itype), system.counts)
    lengths = np.diff(m.indptr)
    target_all = m.indices
    positive_all = m.data > 0
    # only the rows still in the running are looked at: they shrink quickly, round by round
    rows = np.flatnonzero(np.asarray(closed, dtype=bool) & (lengths > 0))
    label = np.arange(n)
    universal = np.zeros(n, dtype=bool)
    while rows.size:
        lens = lengths[rows]
        entries = ranges(m.indptr[rows].astype(np.int64), lens.astype(np.int64))
        keep_entry = positive_all[entries]
        target = target_all[entries][keep_entry]
        del entries
        row_of = np.repeat(np.arange(rows.size, dtype=itype), lens)[keep_entry]
        del keep_entry
        source = owner[rows][row_of]
        label = strong_components(n, source, target)
        # a row stays when every successor (with positive probability) lies in its owner's SCC
        leaves = np.bincount(row_of[label[target] != label[source]], minlength=rows.size) > 0
        # then peel in one work-efficient sweep: a state without staying rows is out, and so is
        # every state all of whose staying rows may reach a state that is out (a universal attractor)
        staying = ~leaves[row_of]
        sub_rows, sub_row_of, sub_target = rows[~leaves], row_of[staying], target[staying]
        renumber = np.cumsum(~leaves) - 1
        per_state = np.bincount(owner[sub_rows], minlength=n)
        structure = sp.csr_array((np.ones(sub_target.size, dtype=np.int8), (renumber[sub_row_of], sub_target)),
                                 shape=(sub_rows.size, n))
        del renumber, source, target, staying
        transposed = structure.tocsc()
        peel = ChoiceGraph(row_start=np.concatenate([[0], np.cumsum(per_state)]).astype(np.int64),
                           owner=owner[sub_rows], existential=universal, succ_indptr=structure.indptr,
                           succ_indices=structure.indices, pred_indptr=transposed.indptr,
                           pred_indices=transposed.indices)
        out = attractor(peel, per_state == 0, existential=universal) >= 0
        # the surviving rows: staying, and with no successor that is out
        hits_out = np.bincount(sub_row_of[out[sub_target]], minlength=rows.size) > 0
        survivors = ~leaves & ~hits_out
        if survivors.all():
            break
        rows = rows[survivors]
    ok = np.zeros(n_rows, dtype=bool)
    ok[rows] = True
    alive = np.bincount(owner[ok], minlength=n) > 0
    mec = np.full(n, -1, dtype=np.int64)
    if alive.any():
        _, compact = np.unique(label[alive], return_inverse=True)
        mec[alive] = compact
    return mec, ok


@dataclass(frozen=True, eq=False)
class Deflation:
    """Deflation of the MECs of a Player-1 `BellmanSystem` (formula in the module docstring).

    ``exits`` holds the exit rows of all MECs sorted by MEC, with the constant ``b`` as the
    extra column ``n`` of the extended iterate; ``exit_mec`` their MEC, ``first`` where each
    MEC with an exit starts among them. ``members`` are the local states inside some MEC;
    ``staying`` says per local row whether it is one of its MEC's own choices.
    """

    n_mecs: int
    members: np.ndarray
    member_mec: np.ndarray
    exits: sp.csr_array
    exit_mec: np.ndarray
    first: np.ndarray
    staying: np.ndarray | None = None

    @classmethod
    def of(cls, system: BellmanSystem, closed: np.ndarray) -> Deflation:
        """Return the deflation of ``system``'s MECs (``closed`` as for `end_components`)."""
        mec, staying = end_components(system, closed)
        n = system.states.size
        owner = np.repeat(np.arange(n), system.counts)
        exit_rows = np.flatnonzero((mec[owner] >= 0) & ~staying)
        exit_rows = exit_rows[np.argsort(mec[owner[exit_rows]], kind="stable")]
        exit_mec = mec[owner[exit_rows]]
        body = sp.csr_array(system.matrix[exit_rows]) if exit_rows.size else sp.csr_array((0, n))
        constant = sp.csr_array(system.constant[exit_rows].reshape(-1, 1))
        exits = sp.csr_array(sp.hstack([body, constant], format="csr"))
        first = np.flatnonzero(np.r_[True, exit_mec[1:] != exit_mec[:-1]]) if exit_mec.size else np.empty(0, np.int64)
        members = np.flatnonzero(mec >= 0)
        return cls(n_mecs=int(mec.max(initial=-1)) + 1, members=members, member_mec=mec[members],
                   exits=exits, exit_mec=exit_mec, first=first, staying=staying)

    def apply(self, x: np.ndarray) -> None:
        """Lower the extended upper iterate ``x`` on every MEC to the value of its best exit (in place)."""
        if self.n_mecs == 0:
            return
        # best exit per MEC: max over its exit rows of P x + b; a MEC without exit has value 0
        best = np.zeros(self.n_mecs)
        if self.exit_mec.size:
            q = self.exits @ x
            best[self.exit_mec[self.first]] = np.maximum.reduceat(q, self.first)
        x[self.members] = np.minimum(x[self.members], best[self.member_mec])


def upper_is_slow(before: float, now: float, goal: float, limit: float) -> bool:
    """Return whether a gap shrinking geometrically from ``before`` to ``now`` in `SLOW_WINDOW`
    sweeps needs more than ``limit`` further sweeps to reach ``goal``."""
    if now <= goal:
        return False
    if now >= before:
        return True
    rate = (now / before) ** (1.0 / SLOW_WINDOW)
    return float(np.log(goal / now) / np.log(rate)) > limit


def verified_guess(system: BellmanSystem, parts: list[Block] | CompiledSweep | None, deflation: Deflation | None,
                   lower: np.ndarray, delta: float, sweeps: int = GUESS_SWEEPS) -> np.ndarray | None:
    """Return a proven upper bound near ``lower + delta``, or None if none was found in ``sweeps`` sweeps.

    The guess ``u0 = min(1, lower + delta)``, raised to its largest entry on every MEC of
    ``deflation`` (if given), is swept by the Bellman operator ``F`` of ``system``
    (Gauss-Seidel over ``parts``): ``u1, u2, ...``. As soon as a sweep does not increase any
    state (``u_k+1 <= u_k``), ``u_k+1`` is a pre-fixpoint: every state was computed from
    values ``>= u_k+1``, so ``F(u_k+1) <= u_k+1``, and by Knaster-Tarski the value (the least
    fixpoint) lies below it. ``system`` may be a game (Player 2 minimising: `interval_iteration`
    passes the game itself, with ``deflation`` None) or an MDP (Player 1 only); for an MDP
    the bound is then deflated on the MECs (sound for any upper bound of that MDP). A sweep
    that puts some state below ``lower`` means the guess was too low.
    This is optimistic value iteration (Hartmanns and Kaminski, CAV 2020), used when the
    upper iterate from 1 is slow (docs/certified.md).
    """
    guess = np.minimum(lower + delta, 1.0)
    if deflation is not None and deflation.n_mecs:
        top = np.zeros(deflation.n_mecs)
        np.maximum.at(top, deflation.member_mec, guess[deflation.members])
        guess[deflation.members] = top[deflation.member_mec]
    x = extended_zeros(system.states.size)
    x[:-1] = guess
    sweeper = Sweeper(system, parts, x)
    previous = guess.copy()
    for _ in range(sweeps):
        sweeper.sweep(measure=False)
        now = sweeper.values
        if bool((now <= previous + ROUNDING_PER_SWEEP).all()):
            # F(now) <= now up to one evaluation's rounding (the allowance of docs/certified.md)
            if deflation is not None:
                deflation.apply(sweeper.x)
            return sweeper.values.copy()
        if bool((now < lower).any()):
            return None
        previous[:] = now
    return None


@dataclass(frozen=True, eq=False)
class IntervalRun:
    """The outcome of `interval_iteration` on the states of one `BellmanSystem`.

    ``lower``/``upper`` bound the value of every state of the system (``lower <= value <=
    upper``, up to float64 rounding: docs/certified.md); ``gap`` is ``upper - lower`` at the
    watched state (the widest over all states if none is watched). ``lower_sweeps`` and ``upper_sweeps`` count sweeps of each iterate
    (``upper_sweeps`` summed over restarts); ``replies`` counts the Player-2 replies tried;
    ``guessed`` says whether a `verified_guess` lowered the upper bound.
    """

    lower: np.ndarray
    upper: np.ndarray
    gap: float
    converged: bool
    lower_sweeps: int
    upper_sweeps: int
    replies: int
    guessed: bool = False


def interval_iteration(
    system: BellmanSystem,
    bounds: np.ndarray | None,
    closed: np.ndarray,
    watch: int | None,
    precision: float,
    max_sweeps: int,
    *,
    deflate: bool = True,
) -> IntervalRun:
    """Iterate a lower bound from 0 and an upper bound from 1 until ``upper - lower <= precision``
    at local state ``watch`` (None: at every state), or ``max_sweeps`` lower sweeps.

    ``bounds``: Gauss-Seidel blocks (`Sweeper`; None for Jacobi). ``closed``: per local
    row, whether it keeps all mass inside the system (`closed_rows`). ``deflate=False``
    skips the MEC decomposition, for Markov chains (module docstring). With Player-2 states
    the upper bound is that of Player 1's MDP against a Player-2 reply to the lower iterate,
    recomputed when the upper iterate stalls while the gap is still too wide.
    """
    n = system.states.size
    low = Sweeper.start(system, bounds, 0.0)
    best = np.ones(n)
    game = system.has_minimiser
    ticker = iteration_ticker()

    def tick() -> None:
        if ticker is not None and ticker.due():
            at = watch if watch is not None else int(np.argmax(best - low.values))
            ticker.report(low.sweeps, float(low.values[at]), float(best[at]))

    if game:
        # a reply to the zero vector is arbitrary: first let the lower iterate find its shape.
        # Its change is measured only every MEASURE_EVERY sweeps (the reply may come a few
        # sweeps later than needed, which changes no bound): docs/performance.md
        while low.sweeps < max_sweeps:
            measure = (low.sweeps + 1) % MEASURE_EVERY == 0
            if low.sweep(measure=measure) <= precision and measure:
                break
            tick()
    keep = player2_reply(system, low.values) if game else None

    def upper_for(keep: np.ndarray | None) -> tuple[Sweeper, Deflation | None]:
        target = system if keep is None else restrict(system, keep)
        rows_closed = closed if keep is None else closed[keep]
        if keep is None:
            # the same operator as the lower iterate: share its (read-only) blocks instead of
            # a second copy of the whole matrix (docs/performance.md)
            x = extended_zeros(n)
            x[:-1] = 1.0
            up = Sweeper(system, low.parts, x)
        else:
            up = Sweeper.start(target, bounds, 1.0)
        return up, Deflation.of(target, rows_closed) if deflate else None

    def width() -> float:
        if watch is None:
            return float((best - low.values).max(initial=0.0))
        return float(best[watch] - low.values[watch])

    up, deflation = upper_for(keep)
    upper_sweeps, replies = 0, 1
    # leave room for the final outward widening by ROUNDING_SLACK on each side
    goal = max(precision - 2 * ROUNDING_SLACK, precision / 2)
    settle = low.sweeps
    rounds, last_width, guessing, guessed = 0, None, False, False
    while True:
        if width() <= goal or low.sweeps >= max_sweeps:
            break
        rounds += 1
        try_guess = guessing and rounds % GUESS_EVERY == 0
        change = low.sweep(measure=try_guess)
        tick()
        if guessing:
            # the upper iterate from 1 is too slow to be worth its sweeps: only guesses from now on.
            # A guess lower + delta cannot be a pre-fixpoint while a lower sweep still moves some
            # state by more than delta: such tries are skipped (they would cost GUESS_SWEEPS sweeps)
            if try_guess and change <= 0.9 * goal:
                # 0.9: room for the rounding of lower + delta - lower. A game's guess is verified
                # by the game's own operator, not by the MDP against the reply: that reply was
                # read off an early lower iterate and may be suboptimal, and then no guess near
                # the game's value is a pre-fixpoint of its MDP (docs/certified.md, SC3 components)
                if game:
                    guess = verified_guess(system, low.parts, None, low.values, 0.9 * goal, sweeps=GAME_GUESS_SWEEPS)
                else:
                    guess = verified_guess(up.system, up.parts, deflation, low.values, 0.9 * goal)
                if guess is not None:
                    guessed = True
                    np.minimum(best, guess, out=best)
            continue
        # only a game looks at how far the upper iterate moved (to decide on a new reply)
        moved = up.sweep(measure=game)
        if deflation is not None:
            before = up.values.copy() if game else None
            deflation.apply(up.x)
            if before is not None:
                moved = max(moved, float((before - up.values).max(initial=0.0)))
        np.minimum(best, up.values, out=best)  # every upper iterate is sound: keep the least
        if not guessing and rounds % SLOW_WINDOW == 0:
            now = width()
            guessing = rounds >= max(4 * SLOW_WINDOW, min(settle // 2, SLOW_AFTER)) and last_width is not None and upper_is_slow(
                last_width, now, goal, SLOW_FACTOR * (settle + rounds))
            last_width = now
        if game and moved <= precision / 4 and width() > goal:
            # the upper iterate has (nearly) reached the value of the MDP against this reply,
            # which is still too high: reply again to the improved lower iterate
            again = player2_reply(system, low.values)
            if not np.array_equal(again, keep):
                upper_sweeps += up.sweeps
                keep = again
                up, deflation = upper_for(keep)
                replies += 1
    upper_sweeps += up.sweeps
    # float64 rounding: widen both bounds outwards by a fixed allowance (docs/certified.md,
    # "Floating point"), and keep them in [0, 1]
    slack = ROUNDING_SLACK
    lower = np.maximum(low.values - slack, 0.0)
    best = np.minimum(best + slack, 1.0)
    gap = float(best[watch] - lower[watch]) if watch is not None else float((best - lower).max(initial=0.0))
    return IntervalRun(lower=lower, upper=best, gap=gap, converged=gap <= precision,
                       lower_sweeps=low.sweeps,
                       upper_sweeps=upper_sweeps, replies=replies, guessed=guessed)
