"""The ``symgame shield`` command: build a safety shield and write it as JSON.

The file (``symgame-shield/1``, `symgame.shield`) is used with numpy alone: load it with
`symgame.shield.Shield.load`, or read the tables directly. See docs/python.md.
"""

from __future__ import annotations

import argparse

import numpy as np

from symgame.model import Refinement

EXIT_OK = 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``symgame shield`` on the CLI's subcommand parser."""
    p = sub.add_parser(
        "shield", help="build a safety shield from the game and write it as JSON",
        description="Solve the abstract game and compute, per block at R's turn, the movements an agent may take so "
                    "that every agent obeying them (also one that loops) reaches the goal safely with probability "
                    "at least p, if the game allows p. Writes a symgame-shield/1 JSON file, usable with numpy only "
                    "(symgame.shield.Shield.load). See docs/python.md.")
    p.add_argument("file", help="scenario file (.sg)")
    p.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                   help="override a constant of the scenario (repeatable), e.g. -c W=5")
    p.add_argument("--threshold", type=float, default=None,
                   help="the safety p to keep (default: the scenario's spec threshold)")
    p.add_argument("-o", "--output", required=True, help="output JSON file")
    p.add_argument("--refine", choices=[r.value for r in Refinement], default=None,
                   help="refinement of the abstraction (default: the scenario's 'refine', else one-step)")
    p.add_argument("--cap", type=int, default=None, help="multi-step history cap")
    p.add_argument("--rule", choices=["route", "value"], default="route",
                   help="start set of the fixpoint: 'route' (default: movements of value >= p along a shortest "
                        "route, and the strategy's) or 'value' (every movement of value >= p)")
    p.add_argument("--max-states", type=int, default=2_000_000, help="refuse games with more blocks (default 2,000,000)")
    p.add_argument("--tolerance", type=float, default=1e-8)


def run(args: argparse.Namespace) -> int:
    """Run ``symgame shield``."""
    from symgame.cli import _load
    from symgame.files import check_output
    from symgame.explicit.shield import build_shield_tables
    from symgame.shield import Shield
    from symgame.results import UnsupportedError

    check_output(args.output, [args.file])  # before the computation, as every command that writes
    scenario = _load(args)  # with the size checks of the other commands
    threshold = args.threshold if args.threshold is not None else scenario.spec.threshold
    if threshold is None:
        raise UnsupportedError("shield needs a threshold p in [0, 1]: give --threshold p or a scenario "
                               "'spec P >= p [ ... ];'")
    if not (0 < args.tolerance < 1):
        raise UnsupportedError(f"--tolerance {args.tolerance}: expected a number strictly between 0 and 1")
    if args.cap is not None and args.cap < 1:
        raise UnsupportedError(f"--cap {args.cap}: expected a positive number of moves")
    tables = build_shield_tables(scenario, threshold, refinement=args.refine, history_cap=args.cap,
                                 tolerance=args.tolerance, rule=args.rule, max_states=args.max_states)
    Shield(tables).save(args.output)
    mem = tables.decisions[:, 0]
    per = np.bincount(mem[tables.decision_allowed], minlength=tables.block_observation.size)[np.unique(mem)]
    print(f"wrote a shield with {tables.block_observation.size:,} memory states to {args.output}: threshold "
          f"{threshold:g}, guaranteed {tables.guaranteed:.6f} for every obeying agent (game value "
          f"{tables.game_value:.6f}); {int((per > 1).sum()):,} of {per.size:,} decisions allow more than one "
          f"movement, {tables.fallback.size:,} are fallbacks")
    if tables.guaranteed < threshold - 1e-9:
        print(f"note: the game value {tables.game_value:.6f} is below {threshold:g}, so no shield can keep it; "
              f"try a finer refinement")
    return EXIT_OK
