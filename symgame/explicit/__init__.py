"""The explicit engine: models built as sparse matrices with numpy/scipy (docs/semantics.md sections 5-8).

`explore` (vectorised BFS), `mdp` (world MDP/POMDP), `game` (the abstract game, with the
refinements' far statuses of `symgame.world.history`), `lifting` (the strategy applied to
the POMDP), `controllers` (finite-memory controllers and their exact
evaluation), `engine` (the explicit builder of `symgame.pipeline`, and `BlockStrategy`). It is the regression
oracle of the symbolic engine.
"""
