"""The symbolic engines: models as BDDs (dd, CUDD) and ADDs (CUDD's MTBDDs through ctypes).

`_cudd`/`add` (the typed ADD layer, with the one BDD -> ADD conversion), `dd_adapter`
(the only module using dd's private interface), `variables` (the variables and their bit
order), `encoding` (the only module that knows bit names), `minterms` (numpy arrays to
diagrams and back), `relations` (visibility and movements as BDDs), `history` (the
refinements' history rules as BDDs), `construct` (world MDP, abstract game, lifted and
naive chains by image computation), `model` (the data holder), `qualitative` (BDD fixpoints),
`operator` (the MTBDD Bellman operator), `value_iteration` and `interval_iteration` (plain
and certified MTBDD iteration), `strategy_choice` (strategies read off values), `solve`
(the certified game), `engine` (the symbolic builder and the MTBDD checker), `strategy`
(the strategy BDD as a table, a controller, an evaluation), `sparse_convert`
and `hybrid` (symbolic construction, sparse numeric solving).
"""
