"""The ``symgame`` command line: check, solve, synthesize, strategy, evaluate,
export, shield, render, simulate, paper and sweep.

Exit status: 0 success; 2 bad input (scenario errors as ``file:line:col: message``, bad
options, unsupported requests, a model above an engine's size limit, an output file that
cannot be written); 3 an internal error (a violated invariant: a bug); 130 interrupted
(Ctrl-C), with one line naming the phase. Output files are written atomically
(`symgame.files`): an interrupted command leaves the old file or none.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import traceback
from collections.abc import Sequence

import lang
from symgame import __version__
from symgame.model import Refinement, Scenario
from symgame.progress import Progress
from symgame.controller import ControllerError
from symgame.files import OutputError, check_output, write_text
from symgame.results import DEFAULT_PRECISION, InternalError, ModelTooLarge, SolveOptions, UnsupportedError

EXIT_OK, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 2, 3, 130

_phase = ["starting"]
"""The CLI's own current phase (engines name theirs through `Progress.phase`)."""

_reached: list[str] = []
"""What a long command has established so far, for the interrupt message."""


def _enter(phase: str) -> None:
    """Record the phase the command is in, for the interrupt message."""
    _phase[0] = phase

_DESCRIPTION = """\
Synthesise strategies with a guaranteed safety level for a robot among randomly moving
obstacles that it sees only partly (game-based abstraction of the world POMDP).

A scenario file describes the grid, the robot, the movers, visibility, cameras, regions and
the specification P >= p [ !collision U goal ]; see docs/language.md.

Exit status: 0 success; 2 bad input, an unsupported request, a model above an engine's
size limit or an output file that cannot be written; 3 an internal error (a bug: please
report it); 130 interrupted (Ctrl-C). Limits: docs/limits.md.
"""

_SOLVE_EPILOG = """\
Reported values: 'game' is the abstract game's value, a guaranteed lower bound on the safety of
the synthesised strategy; 'lifted' is the exact safety of that strategy on the world POMDP;
'mdp' is the fully observable optimum, an upper bound on every strategy; 'naive' is the
shortest-route strategy that ignores the movers. Always game <= lifted <= mdp.
"""


def _parse_constants(items: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise lang.LanguageError(f"-c {item}: expected NAME=VALUE, e.g. -c W=50")
        out[name.strip()] = value.strip()
    return out


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="scenario file (.sg)")
    p.add_argument("-c", "--const", action="append", default=[], metavar="NAME=VALUE",
                   help="override a constant of the scenario (repeatable), e.g. -c W=50")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the ``symgame`` command."""
    from symgame.engines import ENGINE_NAMES

    parser = argparse.ArgumentParser(prog="symgame", description=_DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"symgame {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="parse and validate a scenario, print a summary",
                       description="Parse and validate a scenario file and print a summary of the world.")
    _add_scenario_args(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    p = sub.add_parser("solve", help="build and solve the abstract game, lift its strategy, compute bounds",
                       description="Build and solve the abstract game, lift its strategy to the world POMDP, and "
                                   "compute the fully observable upper bound and the naive baseline.",
                       epilog=_SOLVE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_scenario_args(p)
    _add_solve_args(p)
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")

    p = sub.add_parser("export", help="write a model in PRISM syntax for PRISM-games / Storm",
                       description="Write the abstract game (prism-smg), the world MDP (prism-mdp), the world POMDP "
                                   "(prism-pomdp) or the lifted chain of the synthesised strategy (prism-dtmc) in "
                                   "PRISM syntax.")
    _add_scenario_args(p)
    p.add_argument("--format", required=True, choices=["prism-smg", "prism-mdp", "prism-pomdp", "prism-dtmc"])
    p.add_argument("-o", "--output", required=True, help="output file")
    _add_solve_args(p, minimal=True)

    p = sub.add_parser("strategy", help="synthesise a strategy and write it as a controller or a table",
                       description="Solve the abstract game and write the robot's strategy: as a finite-memory "
                                   "controller (default; format symgame-controller/1, see symgame/controller.py: "
                                   "memory update per observation and action per memory) or, for the none and "
                                   "one-step refinements, as a table observation -> movement (--format table, "
                                   "format symgame-strategy/1, see symgame/strategy.py).")
    _add_scenario_args(p)
    p.add_argument("-o", "--output", required=True, help="output JSON file")
    p.add_argument("--format", choices=["controller", "table"], default="controller")
    _add_solve_args(p, minimal=True)

    p = sub.add_parser("synthesize", help="refine the abstraction until a strategy is guaranteed p-safe",
                       description="The abstraction-refinement loop: solve the coarsest game, and while its value "
                                   "is below the threshold refine (none, one-step, components, regions, multi-step "
                                   "with growing caps) and solve again. Stops at the first strategy whose game value "
                                   "is >= p, or reports the best guarantee found. The problem is undecidable in "
                                   "general: 'not found' does not mean that no strategy exists.")
    _add_scenario_args(p)
    p.add_argument("--threshold", type=float, default=None,
                   help="the safety p to guarantee (default: the scenario's spec threshold)")
    p.add_argument("--budget-seconds", type=float, default=None, help="stop refining after this much time")
    p.add_argument("--max-states", type=int, default=2_000_000,
                   help="skip refinements whose game has more states (default 2,000,000)")
    p.add_argument("--engine", default="auto", choices=ENGINE_NAMES + ("auto",),
                   help="engine to use (default: auto, by size; every engine builds every refinement "
                        "and exports its strategy)")
    p.add_argument("--regions", default=None, metavar="KxK", help="generate K x K block regions for the regions step")
    add_precision_args(p)
    p.add_argument("-o", "--output", default=None, help="write the controller of the chosen strategy here")
    p.add_argument("--json", action="store_true", help="print the steps and the answer as one JSON object")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")

    p = sub.add_parser("evaluate", help="recompute a controller's exact safety from its JSON file alone",
                       description="Read a controller file (symgame-controller/1), rebuild the world from the scenario "
                                   "embedded in it, and compute the controller's exact P [ !collision U goal ] on the "
                                   "world POMDP.")
    p.add_argument("controller", help="controller JSON file")
    p.add_argument("--json", action="store_true")
    for module in _EXTRA_COMMANDS.values():  # commands kept in their own modules
        importlib.import_module(module).add_parser(sub)
    return parser


def add_precision_args(p: argparse.ArgumentParser) -> None:
    """Add ``--precision`` and its deprecated alias ``--tolerance`` (read by `_precision`)."""
    p.add_argument("--precision", type=float, default=None, metavar="EPS",
                   help="iterate every model until upper - lower <= EPS at its initial state (default 1e-6)")
    p.add_argument("--tolerance", type=float, default=None, metavar="EPS",
                   help="deprecated: the old name of --precision")


def _precision(args: argparse.Namespace) -> float:
    """Return the precision of ``--precision`` (or of the deprecated ``--tolerance``), checked."""
    value, name = args.precision, "--precision"
    if args.tolerance is not None:
        if value is not None:
            raise UnsupportedError("give --precision or its deprecated alias --tolerance, not both")
        value, name = args.tolerance, "--tolerance"
        print("symgame: --tolerance is deprecated, use --precision (the same number: the width of every "
              "certified interval)", file=sys.stderr)
    if value is None:
        return DEFAULT_PRECISION
    if not (math.isfinite(value) and 0 < value < 1):
        raise UnsupportedError(f"{name} {value}: expected a number strictly between 0 and 1, e.g. 1e-6")
    return value


def add_engine_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--engine`` (explicit, symbolic, hybrid or auto) to a command that solves."""
    from symgame.engines import ENGINE_NAMES

    p.add_argument("--engine", default="auto", choices=ENGINE_NAMES + ("auto",),
                   help="engine to use (default: auto, which says what it picked and why)")


def _add_solve_args(p: argparse.ArgumentParser, minimal: bool = False) -> None:
    add_engine_arg(p)
    p.add_argument("--refine", choices=[r.value for r in Refinement], default=None,
                   help="refinement of the abstraction (default: the scenario's 'refine', else one-step)")
    p.add_argument("--cap", type=int, default=None,
                   help="multi-step history cap (default: the scenario's cap, else the mover graph's diameter)")
    p.add_argument("--regions", default=None, metavar="KxK",
                   help="replace the scenario's regions by generated K x K blocks (for --refine regions)")
    add_precision_args(p)
    p.add_argument("--max-memory", default=None, metavar="SIZE",
                   help="refuse (exit 2) a solve whose memory estimate is above SIZE, e.g. 8G or 50%% "
                        "(default: 80%% of the memory available, from the OS and cgroup limits)")
    if not minimal:
        p.add_argument("--no-lift", action="store_true", help="do not build and solve the lifted chain")
        p.add_argument("--no-mdp", action="store_true", help="do not build and solve the fully observable MDP")
        p.add_argument("--no-naive", action="store_true", help="do not evaluate the naive baseline")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def _load(args: argparse.Namespace) -> Scenario:
    from symgame.sizes import check_world

    _enter("reading the scenario")
    scenario = lang.load_file(args.file, _parse_constants(args.const))
    check_world(scenario)  # before anything per cell is built
    return with_regions(scenario, args)


def with_regions(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """Return ``scenario`` with its regions replaced by ``--regions KxK`` blocks if given."""
    if getattr(args, "regions", None):
        from symgame.regions import block_regions, parse_block_size

        try:
            k = parse_block_size(args.regions)
        except ValueError as err:
            raise UnsupportedError(str(err)) from None
        scenario = block_regions(scenario, k)
    return scenario


def _clamp_cap(cap: int | None, scenario: Scenario, quiet: bool) -> int | None:
    """Return ``cap``, clamped to the number of free cells (no graph distance is longer)."""
    limit = max(scenario.free_cell_count, 1)
    if cap is None or cap <= limit:
        return cap
    if not quiet:
        print(f"symgame: note: history cap {cap} is above the useful maximum; using {limit} (the number "
              f"of free cells, which bounds every distance a mover can travel unseen)", file=sys.stderr)
    return limit


def _options(args: argparse.Namespace, scenario: Scenario) -> SolveOptions:
    if args.refine is not None:
        refinement = Refinement(args.refine)
    else:
        refinement = scenario.refinement or Refinement.ONE_STEP
    precision = _precision(args)
    cap = getattr(args, "cap", None)
    if cap is not None and cap < 1:
        raise UnsupportedError(f"--cap {cap}: expected a positive number of moves")
    if cap is not None and refinement is not Refinement.MULTI_STEP:
        raise UnsupportedError(f"--cap is the multi-step history cap, but the refinement is {refinement.value}; "
                               f"add --refine multi-step or drop --cap")
    if getattr(args, "regions", None) and refinement is not Refinement.REGIONS:
        raise UnsupportedError(f"--regions generates the regions of the regions refinement, but the refinement "
                               f"is {refinement.value}; add --refine regions or drop --regions")
    cap = _clamp_cap(cap if cap is not None else scenario.history_cap, scenario, args.quiet)
    return SolveOptions(refinement=refinement, history_cap=cap,
                        lift=not getattr(args, "no_lift", False),
                        mdp=not getattr(args, "no_mdp", False), naive=not getattr(args, "no_naive", False),
                        precision=precision)


def _max_memory(args: argparse.Namespace) -> tuple[int, bool]:
    """Return the bytes of ``--max-memory`` (default: 80 % of the available memory) and whether it is the default."""
    from symgame.sizes import default_max_memory, parse_memory

    text = getattr(args, "max_memory", None)
    if text is None:
        return default_max_memory(), True
    try:
        return parse_memory(text), False
    except ValueError as err:
        raise UnsupportedError(str(err)) from None


def _solve(args: argparse.Namespace, scenario: Scenario, options: SolveOptions):
    from symgame.engines import choose_engine
    from symgame.sizes import check_engine, check_memory, estimate_memory, format_bytes

    limit, from_default = _max_memory(args)
    engine, reason = choose_engine(args.engine, scenario, options, limit)
    check_engine(scenario, engine.name)
    estimate = estimate_memory(scenario, engine.name, refinement=options.refinement.value,
                               history_cap=options.history_cap, lift=options.lift, mdp=options.mdp,
                               naive=options.naive)
    progress = Progress(stream=None if args.quiet else sys.stderr)
    progress.note(f"estimate: {estimate.describe()}, limit {format_bytes(limit)}")
    check_memory(estimate, limit, from_default=from_default)
    _enter(f"solving with the {engine.name} engine")
    result = engine.solve(scenario, options, progress)
    result.engine_reason = reason
    return result


def cmd_check(args: argparse.Namespace) -> int:
    """Run ``symgame check``."""
    from symgame.report import format_summary, scenario_summary
    from symgame.world import build_world

    from symgame.sizes import check_world, format_size_summary, size_summary

    _enter("reading the scenario")
    scenario = with_regions(lang.load_file(args.file, _parse_constants(args.const)), args)
    sizes = size_summary(scenario)  # from the scenario alone: said before anything per cell exists
    if not args.json:
        print(f"{args.file}: size: {format_size_summary(sizes)}", flush=True)
    check_world(scenario)
    _enter("building the world")
    world = build_world(scenario)
    summary = scenario_summary(scenario, int(world.visible.nnz))
    summary["size_estimate"] = sizes
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{args.file}: ok")
        print(format_summary(summary))
    return EXIT_OK


def cmd_solve(args: argparse.Namespace) -> int:
    """Run ``symgame solve``."""
    from symgame.report import format_result

    scenario = _load(args)
    if args.json:
        print(json.dumps(solve_json(args, scenario), indent=1))
        return EXIT_OK
    options = _options(args, scenario)
    result = _solve(args, scenario, options)
    holds = scenario.spec.holds(result.game.value) if result.game is not None else None
    text = "" if scenario.spec.threshold is None else f"{scenario.spec.comparison.value} {scenario.spec.threshold:g}"
    print(format_result(result, holds, text))
    return EXIT_OK


def solve_json(args: argparse.Namespace, scenario: Scenario) -> dict:
    """Return the object ``symgame solve --json`` prints for ``scenario`` (loaded) under ``args``.

    `symgame.sweep` calls this for each case, so a sweep row holds exactly what the command prints.
    """
    options = _options(args, scenario)
    result = _solve(args, scenario, options)
    holds = scenario.spec.holds(result.game.value) if result.game is not None else None
    doc = result.to_json()
    doc["specification"] = {"comparison": scenario.spec.comparison.value, "threshold": scenario.spec.threshold,
                            "guaranteed": holds}
    return doc


def cmd_strategy(args: argparse.Namespace) -> int:
    """Run ``symgame strategy`` (any engine: every engine's strategy is a `symgame.strategy.Strategy`)."""
    check_output(args.output, [args.file])
    scenario = _load(args)
    base = _options(args, scenario)
    options = SolveOptions(refinement=base.refinement, history_cap=base.history_cap, lift=args.format == "controller",
                           mdp=False, naive=False, precision=base.precision)
    if args.format == "table" and not options.refinement.memoryless:
        raise UnsupportedError(f"--format table needs a memoryless strategy (refinement none or one-step), "
                               f"not {options.refinement.value}; use --format controller")
    result = _solve(args, scenario, options)
    if args.format == "table":
        _enter("listing the strategy")
        strategy = result.strategy.observation_table(scenario.name)
        _enter(f"writing {args.output}")
        strategy.save(args.output)
        print(f"wrote {len(strategy.table)} observations to {args.output} (game value {result.game.value:.6f})")
        return EXIT_OK
    _write_controller(result, scenario, args.output)
    return EXIT_OK


def _write_controller(result, scenario: Scenario, path: str, stream=None) -> None:
    """Write the controller of ``result``'s strategy to ``path`` and say so on ``stream`` (stdout)."""
    _enter("computing the controller")
    tables = result.strategy.controller()
    _enter(f"writing {path}")
    tables.scenario = lang.format_scenario(scenario)
    tables.refinement = result.refinement.value
    tables.game_value = result.game.value
    tables.lifted_value = None if result.lifted is None else result.lifted.value
    write_text(path, json.dumps(tables.to_json()) + "\n")
    lifted = "" if result.lifted is None else f", lifted value {result.lifted.value:.6f}"
    print(f"wrote a controller with {tables.memory_size} memory states and {len(tables.observations)} observations "
          f"to {path} (game value {result.game.value:.6f}{lifted})", file=stream or sys.stdout)


def cmd_synthesize(args: argparse.Namespace) -> int:
    """Run ``symgame synthesize``."""
    from symgame.engines import choose_engine
    from symgame.sizes import check_engine
    from symgame.synthesis import synthesize

    if args.output:
        check_output(args.output, [args.file])
    precision = _precision(args)  # checked before anything is built
    if args.max_states < 1:
        raise UnsupportedError(f"--max-states {args.max_states}: expected a positive number of states")
    if args.budget_seconds is not None and not (math.isfinite(args.budget_seconds) and args.budget_seconds > 0):
        raise UnsupportedError(f"--budget-seconds {args.budget_seconds}: expected a positive number of seconds")
    scenario = _load(args)
    threshold = args.threshold if args.threshold is not None else scenario.spec.threshold
    if threshold is None or not 0 <= threshold <= 1:
        raise UnsupportedError("synthesize needs a threshold p in [0, 1]: give --threshold p or a scenario "
                               "'spec P >= p [ ... ];'")
    engine, reason = choose_engine(args.engine, scenario)
    check_engine(scenario, engine.name)
    _enter(f"refining with the {engine.name} engine")
    progress = Progress(stream=None if args.quiet else sys.stderr)

    def report(outcome) -> None:
        r = outcome.result
        if r is not None and r.game is not None:
            _reached[:] = [f"game value {r.game.value:.6f} with {outcome.step.label}"]
        if args.json:
            return
        if r is None or r.game is None:
            print(f"{outcome.step.label:<22} skipped: {outcome.skipped}", flush=True)
            return
        lifted = "-" if r.lifted is None else f"{r.lifted.value:.6f}"
        print(f"{outcome.step.label:<22} game {r.game.value:.6f}  lifted {lifted}  "
              f"states {r.game.states:,} ({r.game.details.get('player1_states', 0):,} P1)  "
              f"{outcome.seconds:.1f}s", flush=True)

    if not args.json:
        print(f"engine: {engine.name} ({reason}); threshold p = {threshold:g}")
    result = synthesize(scenario, engine, threshold, budget_seconds=args.budget_seconds, max_states=args.max_states,
                        precision=precision, progress=progress, report=report)
    if args.output and result.chosen is not None and result.chosen.result is not None:
        # with --json, stdout carries the JSON document only
        _write_controller(result.chosen.result, scenario, args.output, sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps(result.to_json(), indent=1))
    else:
        print(f"{result.status}: {result.message}")
    return EXIT_OK


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run ``symgame evaluate``."""
    from symgame.controller import Controller
    from symgame.controller_check import validate_controller
    from symgame.sizes import check_engine
    from symgame.world.cells import cell_tables
    from symgame.explicit.controllers import evaluate_controller
    from symgame.world import build_world

    _enter("reading the controller")
    ctrl = Controller.load(args.controller).tables
    scenario = lang.load_string(ctrl.scenario, filename=f"{args.controller} (embedded scenario)")
    check_engine(scenario, "explicit")  # the evaluation enumerates world states
    _enter("building the world")
    world = build_world(scenario)
    validate_controller(ctrl, world, args.controller)
    _enter("evaluating the controller")
    try:
        value = evaluate_controller(world, cell_tables(world), ctrl)
    except ControllerError as err:  # a reachable observation or decision the controller lacks
        raise ControllerError(f"{args.controller}: {err}") from None
    if args.json:
        print(json.dumps({"value": value, "recorded_lifted_value": ctrl.lifted_value,
                          "memory_size": ctrl.memory_size, "observations": len(ctrl.observations)}))
    else:
        print(f"exact safety of the controller on the world POMDP: {value:.6f}"
              + ("" if ctrl.lifted_value is None else f" (recorded lifted value {ctrl.lifted_value:.6f})"))
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """Run ``symgame export``."""
    from symgame.export import prism

    check_output(args.output, [args.file])
    scenario = _load(args)
    options = _options(args, scenario)
    strategy = value = None
    if args.format == "prism-dtmc":  # the lifted chain of a strategy: solve first, with the chosen engine
        prism.check_refinement(options.refinement, args.format)
        result = _solve(args, scenario, SolveOptions(refinement=options.refinement, history_cap=options.history_cap,
                                                     lift=False, mdp=False, naive=False,
                                                     precision=options.precision))
        strategy, value = result.strategy, float(result.game.value)
    _enter(f"building the {args.format} model")
    text = prism.export(scenario, args.format, options, strategy, value)
    _enter(f"writing {args.output}")
    write_text(args.output, text)
    print(f"wrote {args.format} model to {args.output}")
    return EXIT_OK


_COMMANDS = {"check": cmd_check, "solve": cmd_solve, "strategy": cmd_strategy, "export": cmd_export,
             "synthesize": cmd_synthesize, "evaluate": cmd_evaluate}

_EXTRA_COMMANDS = {"render": "symgame.viz.render", "simulate": "symgame.simulate", "paper": "symgame.paper",
                   "shield": "symgame.shield_cmd", "sweep": "symgame.sweep.command"}
"""Commands implemented in their own modules: each has ``add_parser(sub)`` and ``run(args)``."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``symgame`` command; return its exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _phase[0], _reached[:] = "starting", []
    try:
        if args.command in _EXTRA_COMMANDS:
            return importlib.import_module(_EXTRA_COMMANDS[args.command]).run(args)
        return _COMMANDS[args.command](args)
    except KeyboardInterrupt as interrupt:  # Ctrl-C: one line, no traceback, no partial file
        phase = getattr(interrupt, "symgame_phase", None) or _phase[0]
        reached = f"; reached so far: {_reached[0]}" if _reached else ""
        print(f"symgame: interrupted during {phase}{reached}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except lang.LanguageError as err:
        print(err.format(), file=sys.stderr)
        return EXIT_INPUT
    except (UnsupportedError, NotImplementedError) as err:
        print(f"symgame: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except ModelTooLarge as err:  # a limit of the engine or the caller, not a bug
        print(f"symgame: too large: {err}", file=sys.stderr)
        return EXIT_INPUT
    except (ControllerError, OutputError) as err:
        print(f"symgame: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # the reader went away (e.g. `| head`): nothing left to say
        return EXIT_OK
    except OSError as err:
        name = err.filename or getattr(args, "file", None) or getattr(args, "controller", "")
        print(f"symgame: error: {name}: {err.strerror or err}", file=sys.stderr)
        return EXIT_INPUT
    except InternalError as err:
        print(f"symgame: internal error: {err}", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as err:  # a bug: say so plainly, show the traceback only on request
        print(f"symgame: internal error: {type(err).__name__}: {err}", file=sys.stderr)
        if os.environ.get("SYMGAME_DEBUG"):
            traceback.print_exc()
        else:
            print("symgame: set SYMGAME_DEBUG=1 to see the traceback", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
