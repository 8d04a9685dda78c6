"""Controllers from explicit strategies, and their exact evaluation on the world POMDP.

docs/semantics.md section 8. `controller_from_lifted` turns the lifted chain of a block strategy
into the tables of a `symgame.controller.ControllerTables`: the memory is the block, updated
by each observation. `evaluate_controller` computes the exact ``P [ !collision U goal ]`` of
any controller on the world POMDP, using nothing but the controller's tables and the
world: the product of concrete states and memory states, explored and solved like the
lifted chain. It is independent of the game the controller came from, so it re-checks the
lifted value.
"""

from __future__ import annotations

import numpy as np

from symgame.controller import ControllerError, ControllerTables, Observation
from symgame.world.cells import CellTables
from symgame.explicit.explore import Entries, MixedRadix, explore_chain, group_rows
from symgame.explicit.explore import index_of_keys
from symgame.explicit.lifting import LiftedChain, _radix, block_status
from symgame.explicit.mdp import MOVE, STAY, absorbing, chain_to_sparse_game, mover_successors
from symgame.model import Heading
from symgame.solving.markov import certify_chain
from symgame.solving.sparse import SparseGame
from symgame.world import World
from symgame.world.graphs import NO_HEADING


def _observation_radix(world: World) -> MixedRadix:
    n = len(world.mover.initial)
    return MixedRadix((world.robot.n_positions, n + 1) + (world.grid.n_free + 1,) * n)


def observation_keys(world: World, tables: CellTables, p: np.ndarray, t: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Return the observation key of concrete states: position, turn, each mover's cell or far."""
    F = world.grid.n_free
    seen = np.where(tables.visible(world.view_of[p][:, None], cells), cells, F) if cells.size else cells
    return _observation_radix(world).encode(p, t, *seen.T)


def _observation_of_key(world: World, key: int) -> Observation:
    cols = _observation_radix(world).decode(np.array([key]))
    p, t = int(cols[0][0]), int(cols[1][0])
    xy = world.grid.free_cells
    c = int(world.robot.cell[p])
    movers = tuple("far" if int(m[0]) == world.grid.n_free else (int(xy[m[0], 0]), int(xy[m[0], 1])) for m in cols[2:])
    return Observation(robot=(int(xy[c, 0]), int(xy[c, 1]), world.robot.heading_name(p)), turn=t,
                       movers=movers)


def _key_of_observation(world: World, o: Observation) -> int:
    x, y, h = o.robot
    cell = world.grid.index((x, y))
    p = int(world.robot.position_of(cell, 0 if h == NO_HEADING else int(Heading[h])))
    F = world.grid.n_free
    movers = [F if m == "far" else world.grid.index(tuple(m)) for m in o.movers]
    return int(_observation_radix(world).encode(np.array([p]), np.array([o.turn]),
                                                *[np.array([m]) for m in movers])[0])


def controller_from_lifted(world: World, tables: CellTables, lifted: LiftedChain, block_action: np.ndarray,
                           abstract) -> ControllerTables:
    """Return the controller whose memory is the block of each lifted state.

    ``block_action`` is the action label per block of ``abstract``; the tables come from
    `controller_of_chain`.
    """
    block, obs, turn = lifted_blocks_and_observations(world, tables, abstract, lifted)
    return controller_of_chain(world, lifted.chain, block, obs, turn, block_action[block])


def controller_of_chain(world: World, chain: SparseGame, memory: np.ndarray, obs: np.ndarray, turn: np.ndarray,
                        action: np.ndarray) -> ControllerTables:
    """Return the controller of a lifted chain given, per chain state, its memory and observation.

    ``memory`` is any int64 key of the state's block, ``obs`` its observation key
    (`observation_keys`), ``turn`` whose turn it is and ``action`` R's action there (read
    at R's turn outside goal and collision). Memories are renumbered densely in key order;
    the memory update ``(memory, next observation) -> next memory`` is read off the
    chain's transitions; it is a function, which is checked. Any engine's lifted chain
    gives its controller this way.
    """
    rows = np.repeat(np.arange(chain.n_states), np.diff(chain.matrix.indptr))
    dst = chain.matrix.indices.astype(np.int64)
    # memories: the blocks that occur, renumbered densely
    used, mem = np.unique(memory, return_inverse=True)
    ukeys, oid = np.unique(obs, return_inverse=True)
    src_m, dst_o, dst_m = mem[rows], oid[dst], mem[dst]
    order, gid = group_rows(src_m, dst_o, dst_m)
    first = np.ones(order.size, dtype=bool)
    first[1:] = gid[1:] != gid[:-1]
    trip = np.stack([src_m[order][first], dst_o[order][first], dst_m[order][first]], axis=1)
    pair = trip[:, 0] * ukeys.size + trip[:, 1]
    if np.unique(pair).size != pair.size:
        raise ControllerError("the memory update is not a function of (memory, observation): internal error")
    decide = (turn == 0) & ~chain.goal & ~chain.bad
    act_m, first_idx = np.unique(mem[decide], return_index=True)
    act = action[decide][first_idx]
    observations = [_observation_of_key(world, int(k)) for k in ukeys]  # output formatting only
    return ControllerTables(
        observations=observations,
        initial_observation=int(oid[chain.initial]),
        initial_memory=int(mem[chain.initial]),
        memory_size=int(used.size),
        update={(int(a), int(b)): int(c) for a, b, c in trip},
        action={int(m): int(a) for m, a in zip(act_m, act)},
        movements=tuple(world.robot.actions),
    )


def lifted_blocks_and_observations(world: World, tables: CellTables, abstract, lifted: LiftedChain
                                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return, per lifted state, its block index in ``abstract``, its observation key and the turn."""
    p, t, cells, kinds = _decode_lifted(abstract, lifted.keys)
    space = abstract.space
    bkeys = space.encode(p, t, block_status(space, cells, kinds))
    block = index_of_keys(abstract.block_keys, bkeys)
    if np.any(block < 0):
        raise ControllerError("a lifted state has no block in the game: internal error")
    return block, observation_keys(world, tables, p, t, cells), t


def _decode_lifted(abstract, keys: np.ndarray):
    n = abstract.space.n_movers
    cols = _radix(abstract.space).decode(keys)
    return cols[0], cols[1], np.stack(cols[2:2 + n], axis=1), np.stack(cols[2 + n:], axis=1)


def evaluate_controller(world: World, tables: CellTables, ctrl: ControllerTables, tolerance: float = 1e-10) -> float:
    """Return the exact ``P [ !collision U goal ]`` of controller ``ctrl`` on the world POMDP.

    Raises `ControllerError` when the controller meets an observation it has no update or
    action for.
    """
    n = len(world.mover.initial)
    F = world.grid.n_free
    okeys = np.array([_key_of_observation(world, o) for o in ctrl.observations], dtype=np.int64)
    o_order = np.argsort(okeys)
    M = max(ctrl.memory_size, 1)
    u_key = np.array([m * len(okeys) + o for (m, o) in ctrl.update], dtype=np.int64)
    u_val = np.array(list(ctrl.update.values()), dtype=np.int64)
    u_order = np.argsort(u_key)
    u_key, u_val = u_key[u_order], u_val[u_order]
    action = np.full(M, -1, dtype=np.int64)
    for m, a in ctrl.action.items():
        action[m] = a
    space = MixedRadix((world.robot.n_positions, n + 1) + (F,) * n + (M,))

    def obs_index(p, t, cells) -> np.ndarray:
        k = observation_keys(world, tables, p, t, cells)
        pos = np.searchsorted(okeys[o_order], k)
        pos = np.minimum(pos, okeys.size - 1)
        found = okeys[o_order][pos] == k
        if not np.all(found):
            raise ControllerError(f"{int((~found).sum())} reachable observations are not in the controller")
        return o_order[pos]

    def next_memory(m, o) -> np.ndarray:
        k = m * len(okeys) + o
        pos = np.minimum(np.searchsorted(u_key, k), u_key.size - 1)
        found = u_key[pos] == k
        if not np.all(found):
            raise ControllerError(f"{int((~found).sum())} (memory, observation) pairs have no update")
        return u_val[pos]

    def decode(keys):
        cols = space.decode(keys)
        return cols[0], cols[1], np.stack(cols[2:2 + n], axis=1), cols[-1]

    def successors(keys: np.ndarray) -> Entries:
        p, t, cells, m = decode(keys)
        goal, collision = absorbing(world, p, cells)
        stop = goal | collision
        parts: list[Entries] = []
        idx = np.flatnonzero(stop)
        parts.append(Entries.self_loops(idx, keys, STAY))  # goal and collision states are absorbing
        r = np.flatnonzero(~stop & (t == 0))
        act = action[m[r]]
        if np.any(act < 0):
            raise ControllerError("the controller has no action for a reachable decision")
        if np.any(world.robot.succ[p[r], act] < 0):
            raise ControllerError("the controller picks a movement that is not enabled")
        o, nxt, prob = world.robot.outcomes(p[r], act)  # a slip is a second outcome
        ro = r[o]
        t1 = np.ones(ro.size, np.int64)
        m2 = next_memory(m[ro], obs_index(nxt, t1, cells[ro]))
        parts.append(Entries(ro, act[o], np.zeros(ro.size, np.int64), space.encode(nxt, t1, *cells[ro].T, m2), prob))
        for mv in range(n):
            mi = np.flatnonzero(~stop & (t == mv + 1))
            i, c2, prob = mover_successors(world, cells, mi, mv, world.robot.cell[p])
            t2 = np.full(i.size, (mv + 2) % (n + 1))
            m2 = next_memory(m[i], obs_index(p[i], t2, c2))
            parts.append(Entries(i, np.full(i.size, MOVE), np.zeros(i.size, np.int64), space.encode(p[i], t2, *c2.T, m2), prob))
        return Entries.concat(parts)

    o0 = ctrl.observations[ctrl.initial_observation]
    init_obs = _key_of_observation(world, o0)
    p0, c0 = world.robot.initial, np.array([world.mover.initial], dtype=np.int64).reshape(1, n)
    if observation_keys(world, tables, np.array([p0]), np.array([0]), c0)[0] != init_obs:
        raise ControllerError("the controller's initial observation is not the scenario's")
    init = space.encode(np.array([p0]), np.array([0]), *c0.T, np.array([ctrl.initial_memory]))
    ex = explore_chain(init, successors, space.size)
    p, _, cells, _ = decode(ex.keys)
    goal, collision = absorbing(world, p, cells)
    chain = chain_to_sparse_game(ex, goal, collision)
    # the certified lower bound of the chain (interval iteration to `tolerance` at the initial state)
    return float(certify_chain(chain, tolerance).values[chain.initial])
