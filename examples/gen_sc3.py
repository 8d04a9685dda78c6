"""Generate an SC3 scenario: a square grid with randomly placed static obstacles.

docs/semantics.md section 9 / the paper's SC3: a 25 x 25 workspace with up to 70 random
obstacles. The drawing itself (seeded, rejecting maps whose goal is unreachable) lives in
`symgame.generators`, which sweeps (``[generator]`` in a sweep spec) use as well, so a
seed always gives the same file.

Usage::

    python examples/gen_sc3.py --seed 1 -o examples/sc3_random_s1.sg
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from symgame.generators import MAX_ATTEMPTS, draw_obstacles, sc3_command, scenario_text

__all__ = ["MAX_ATTEMPTS", "draw_obstacles", "main", "scenario_text"]


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, generate the scenario and write it."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument(
        "--obstacles", type=int, default=70, help="number of obstacles (default 70)"
    )
    parser.add_argument("--size", type=int, default=25, help="grid side length (default 25)")
    parser.add_argument("-o", "--output", help="output file (default: standard output)")
    args = parser.parse_args(argv)
    if args.size < 2:
        parser.error(f"--size must be at least 2, got {args.size}")
    command = sc3_command(args.seed, args.obstacles, args.size, args.output)
    try:
        blocked = draw_obstacles(np.random.default_rng(args.seed), args.size, args.obstacles)
    except ValueError as error:
        parser.error(str(error))
    text = scenario_text(blocked, args.seed, args.obstacles, command)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
