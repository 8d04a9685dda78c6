"""Hostile input, interrupts and output files (issue 9): every row ends in a clear exit 2.

The inputs that once crashed, hung or exhausted memory are kept in tests/regressions/; each
is run here through the CLI (in this process, so each takes milliseconds) and must give exit
status 2 with its documented message (docs/limits.md), or succeed where the limit is a
clamp. Interrupts run the CLI in a subprocess and send it SIGINT.
"""

from __future__ import annotations

import copy
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lang
from symgame.cli import main
from symgame.files import OutputError, check_output, write_text

ROOT = Path(__file__).resolve().parent.parent
REG = ROOT / "tests" / "regressions"
TINY = str(ROOT / "examples" / "tiny_3x3.sg")
SC1 = str(ROOT / "examples" / "sc1_grid.sg")


@pytest.fixture
def nothing_built(monkeypatch):
    """Fail the test if the world's grid index (the first per-cell structure) is built.

    "Refused before anything is built" is checked this way, not by the clock: how fast a
    refusal is belongs to bench/timings.py.
    """
    import symgame.world
    import symgame.world.grid

    def refuse(*_args, **_kw):
        raise AssertionError("the world was built before the input was refused")

    monkeypatch.setattr(symgame.world, "grid_index", refuse)
    monkeypatch.setattr(symgame.world.grid, "grid_index", refuse)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "internal error" not in err, err
    return code, out, err


# ----- the language: every row of the table ----------------------------------------

@pytest.mark.parametrize("name, message", [
    ("non_utf8.sg", r"non_utf8\.sg:1:7: byte 0xe9 is not UTF-8 text"),
    ("binary.sg", r"binary\.sg:2:118: byte 0x80 is not UTF-8 text"),
    ("sum_500_terms.sg", r"nested more than 100 levels deep"),
    ("minus_500.sg", r"nested more than 100 levels deep"),
    ("braces_10000.sg", r"nested more than 100 levels deep"),
    ("product_2000.sg", r"nested more than 100 levels deep"),
    ("literal_5000_digits.sg", r"literal_5000_digits\.sg:1:11: integer literal 9+\.\.\. is longer than 15 digits"),
    ("huge_product.sg", r"huge_product\.sg:1:11: the value 10+ is beyond the limit of \+-1,000,000,000,000"),
    ("squaring_40.sg", r"squaring_40\.sg:7:12: the value 18446744073709551616 is beyond the limit"),
    ("fuzz_many_tokens.sg", r"more than 100,000 tokens"),
])
def test_hostile_scenarios_are_input_errors(capsys, nothing_built, name, message):
    code, _, err = run(capsys, "check", str(REG / name))
    assert code == 2
    assert re.search(message, err), err


@pytest.mark.parametrize("name, written", [("view_1000.sg", 1000), ("view_1000000.sg", 1000000)])
def test_a_view_range_beyond_the_grid_sees_the_whole_grid(capsys, name, written):
    code, out, err = run(capsys, "check", str(REG / name), "--json")
    assert code == 0, err
    summary = json.loads(out)
    # every pair of the empty 5 x 5 grid is in range and visible; the scenario keeps its range
    assert summary["visible_pairs"] == 25 * 25 and summary["view_range"] == written


def test_a_huge_history_cap_is_clamped_with_a_note(capsys):
    code, out, err = run(capsys, "solve", str(REG / "cap_1000000000.sg"), "--json", "--no-naive", "--no-mdp")
    assert code == 0, err
    assert "history cap 1000000000 is above the useful maximum; using 9" in err
    clamped = json.loads(out)["game"]["value"]
    code, out, err = run(capsys, "solve", TINY, "--refine", "multi-step", "--cap", "1000000", "--json",
                         "--no-naive", "--no-mdp", "-q")
    assert code == 0 and "note" not in err  # -q silences the note
    assert json.loads(out)["game"]["value"] == pytest.approx(clamped)


@pytest.mark.parametrize("consts, message", [
    (("W=5000", "H=5000"), r"a 5000 x 5000 grid has 25,000,000 cells, more than the limit of 1,000,000"),
    (("W=1000000000",), r"a 1000000000 x 10 grid has 10,000,000,000 cells"),
    (("W=1000", "H=1000"), r"1,000,000 free cells with view range 3 give up to 49,000,000 visible cell pairs"),
])
def test_huge_grids_are_refused_before_anything_is_built(capsys, nothing_built, consts, message):
    code, _, err = run(capsys, "check", SC1, *[a for c in consts for a in ("-c", c)])
    assert code == 2 and re.search(message, err), err


def test_too_many_movers_for_the_explicit_engine(capsys):
    code, _, err = run(capsys, "solve", str(REG / "five_movers_10x10.sg"), "--engine", "explicit")
    assert code == 2
    assert "100 free cells and 5 movers give up to 2.4e+13 world states, more than the explicit engine's limit" in err


def test_special_files_are_refused(capsys, tmp_path):
    fifo = tmp_path / "fifo.sg"
    os.mkfifo(fifo)
    code, _, err = run(capsys, "check", str(fifo))
    assert code == 2 and "fifo.sg: not a regular file" in err
    code, _, err = run(capsys, "check", str(tmp_path))
    assert code == 2 and "a directory" in err
    code, _, err = run(capsys, "check", str(tmp_path / "missing.sg"))
    assert code == 2 and "missing.sg: No such file" in err


def test_malformed_override_is_echoed_once(capsys):
    code, _, err = run(capsys, "check", TINY, "-c", "=3")
    assert code == 2 and "-c =3: expected NAME=VALUE" in err and "=3=3" not in err


def test_python_api_overrides_and_scenarios():
    scenario = lang.load_file(SC1, {"W": np.int64(7)})
    assert scenario.width == 7
    with pytest.raises(lang.OverrideError, match="expected an integer, got 2.5"):
        lang.load_file(SC1, {"W": 2.5})
    with pytest.raises(ValueError, match="at least one mover"):
        type(scenario)(width=3, height=3, obstacles=frozenset(), robot=scenario.robot, movers=(), view_range=3)


# ----- options ---------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (("--tolerance", "0"), "--tolerance 0.0: expected a number strictly between 0 and 1"),
    (("--tolerance", "-1"), "--tolerance -1.0"),
    (("--tolerance", "nan"), "--tolerance nan"),
    (("--tolerance", "5"), "--tolerance 5.0"),
    (("--max-states", "-5"), "--max-states -5: expected a positive number of states"),
    (("--budget-seconds", "-1"), "--budget-seconds -1.0: expected a positive number of seconds"),
    (("--budget-seconds", "inf"), "--budget-seconds inf"),
])
def test_synthesize_options_are_checked(capsys, args, message):
    code, _, err = run(capsys, "synthesize", TINY, "--threshold", "0.5", *args)
    assert code == 2 and message in err, err


@pytest.mark.parametrize("args, message", [
    (("--cap", "3"), "--cap is the multi-step history cap, but the refinement is one-step"),
    (("--regions", "2x2"), "--regions generates the regions of the regions refinement"),
    (("--refine", "none", "--tolerance", "nan"), "--tolerance nan"),
])
def test_options_without_their_refinement_are_refused(capsys, args, message):
    code, _, err = run(capsys, "solve", TINY, *args)
    assert code == 2 and message in err, err


def test_synthesize_json_with_output_prints_only_json(capsys, tmp_path):
    path = tmp_path / "c.json"
    code, out, err = run(capsys, "synthesize", TINY, "--threshold", "0.5", "--json", "-o", str(path), "-q")
    assert code == 0
    assert json.loads(out)["status"] == "found"  # the whole of stdout is one JSON document
    assert "wrote a controller" in err and path.exists()


# ----- output files ----------------------------------------------------------------------

def test_unwritable_outputs_are_refused_before_solving(capsys, tmp_path, nothing_built):
    code, _, err = run(capsys, "strategy", SC1, "-c", "W=60", "-c", "H=60", "-o", str(tmp_path / "no" / "c.json"))
    assert code == 2 and "does not exist" in err
    readonly = tmp_path / "ro.json"
    readonly.write_text("old\n")
    readonly.chmod(0o444)
    code, _, err = run(capsys, "export", SC1, "--format", "prism-mdp", "-o", str(readonly))
    assert code == 2 and "ro.json: the file is read-only" in err
    assert readonly.read_text() == "old\n"


def test_the_input_file_is_never_overwritten(capsys, tmp_path):
    source = tmp_path / "same.sg"
    source.write_text(Path(TINY).read_text())
    for output in (str(source), str(tmp_path / "." / "same.sg")):
        code, _, err = run(capsys, "export", str(source), "--format", "prism-mdp", "-o", output)
        assert code == 2 and "refusing to write over it" in err
    assert source.read_text() == Path(TINY).read_text()


def test_writes_are_atomic(tmp_path, monkeypatch):
    target = tmp_path / "out.json"
    target.write_text("old\n")
    target.chmod(0o640)
    write_text(str(target), "new\n")
    assert target.read_text() == "new\n" and (target.stat().st_mode & 0o777) == 0o640

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text(str(target), "partial")
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no temporary file left

    def full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OutputError, match="out.json: cannot write: No space left on device"):
        write_text(str(target), "more")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with pytest.raises(OutputError, match="is the input file"):
        check_output(str(target), [str(target)])


def test_sigint_exits_130_with_one_line_and_keeps_the_old_file(tmp_path):
    out = tmp_path / "c.json"
    out.write_text('{"old": true}\n')
    proc = subprocess.Popen([sys.executable, "-m", "symgame.cli", "strategy", SC1, "-c", "W=40", "-c", "H=40",
                             "-o", str(out)], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stderr is not None
    first = proc.stderr.readline()
    assert first.startswith("symgame: estimate: "), first  # the size estimate comes before any work
    first = proc.stderr.readline()  # a phase longer than a second announces itself: interrupt it
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    assert first.startswith("symgame: ") and first.rstrip().endswith("..."), first
    phase = first[len("symgame: "):].rstrip()[:-4]
    assert proc.returncode == 130, rest
    lines = [line for line in rest.splitlines() if "interrupted" in line or "Traceback" in line]
    assert lines == [f"symgame: interrupted during {phase}"], rest
    assert out.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.json"]


# ----- controllers -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def controller(tmp_path_factory) -> dict:
    path = tmp_path_factory.mktemp("ctrl") / "c.json"
    assert main(["strategy", TINY, "-o", str(path), "-q"]) == 0
    return json.loads(path.read_text())


def _set(doc: dict, path: tuple, value) -> dict:
    doc = copy.deepcopy(doc)
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return doc


def _evaluate(capsys, tmp_path, doc, raw: str | None = None) -> tuple[int, str, str]:
    path = tmp_path / "m.json"
    path.write_text(raw if raw is not None else json.dumps(doc))
    return run(capsys, "evaluate", str(path), "--json")


@pytest.mark.parametrize("path, value, message", [
    (("action", 0, 1), 7, r"'action\[0\]\[1\] \(movement\)': 7 is outside 0\.\.2"),
    (("initial_memory",), 99999, r"'initial_memory': 99999 is outside 0\.\.\d+"),
    (("observations", 0, "robot", 2), "Q", r"heading N, E, S, W or -, got \[\d, \d, 'Q'\]"),
    (("observations", 0, "robot", 0), 50, r"'observations\[0\]\.robot': \(50, \d\) is not a free cell of the 3 x 3"),
    (("observations", 0, "movers"), [[1, 1], [2, 2]], r"2 entries, the scenario has 1 movers"),
    (("observations", 0, "turn"), 5, r"turn': 5 is outside 0\.\.1"),
    (("lifted_value",), "high", r"'lifted_value': expected a probability in \[0, 1\] or null, got 'high'"),
    (("memory_size",), 10**12, r"'memory_size': 1000000000000 is outside 1\.\.\d+"),
    (("movements",), ["fwd", "fwd", "left"], r"expected distinct movement names"),
    (("movements",), ["forward", "left", "right"], r"expected the names fwd, left, right"),
    (("update", 0), [0, 1], r"expected a list of 3 integers"),
    (("initial_observation",), 1.5, r"expected an integer, got 1\.5"),
])
def test_bad_controllers_are_input_errors(capsys, tmp_path, controller, path, value, message):
    code, _, err = _evaluate(capsys, tmp_path, _set(controller, path, value))
    assert code == 2 and re.search(message, err), err


def test_deep_or_broken_json_is_an_input_error(capsys, tmp_path, controller):
    code, _, err = _evaluate(capsys, tmp_path, None, "[" * 100_000 + "]" * 100_000)
    assert code == 2 and "nested too deeply" in err
    code, _, err = _evaluate(capsys, tmp_path, None, json.dumps(controller)[:500])
    assert code == 2 and "not JSON" in err


def test_a_controller_embedding_a_huge_scenario_is_refused(capsys, tmp_path, controller):
    big = lang.format_scenario(lang.load_file(SC1, {"W": 1000, "H": 1000}))
    code, _, err = _evaluate(capsys, tmp_path, _set(controller, ("scenario",), big))
    assert code == 2 and "visible cell pairs" in err


def test_permuted_movement_names_are_honoured(capsys, tmp_path, controller):
    from symgame.controller import Controller, Observation

    code, out, _ = _evaluate(capsys, tmp_path, controller)
    original = json.loads(out)["value"]
    # the same controller written with another movement order: names and indices permuted together
    order = ["right", "fwd", "left"]
    renumber = {i: order.index(name) for i, name in enumerate(controller["movements"])}
    same = _set(controller, ("movements",), order)
    same["action"] = [[m, renumber[a]] for m, a in controller["action"]]
    code, out, err = _evaluate(capsys, tmp_path, same)
    assert code == 0 and json.loads(out)["value"] == pytest.approx(original), err
    # only the names permuted: the moves change, so the evaluation must not give the old value
    names_only = _set(controller, ("movements",), order)
    code, out, err = _evaluate(capsys, tmp_path, names_only)
    assert code == 2 or json.loads(out)["value"] != pytest.approx(original)
    # and what evaluate assumes is what Controller.step does
    path = tmp_path / "same.json"
    path.write_text(json.dumps(same))
    c = Controller.load(path)
    first = Observation.from_json(controller["observations"][controller["initial_observation"]])
    expected = controller["movements"][dict(map(tuple, controller["action"]))[controller["initial_memory"]]]
    assert c.step(first) == expected


def test_docs_state_the_limits_of_the_code():
    """docs/limits.md gives the values the code enforces (so the two cannot drift apart)."""
    from lang import limits
    from symgame import sizes

    doc = (ROOT / "docs" / "limits.md").read_text()
    for figure in (f"{limits.MAX_TOKENS:,} (a string", f"{limits.MAX_NESTING_DEPTH} levels",
                   f"{limits.MAX_LITERAL_DIGITS} digits", f"{limits.MAX_DECIMAL_CHARACTERS} characters",
                   f"+-10^{len(str(limits.MAX_MAGNITUDE)) - 1}", f"{limits.MAX_GRID_CELLS:,} cells",
                   f"{limits.MAX_SOURCE_BYTES // 2**20} MiB", f"at most {sizes.MAX_VISIBLE_PAIRS:,}",
                   f"accepts at most {sizes.EXPLICIT_MAX_WORLD_STATES:.2g}".replace("+0", ""), "2^62"):
        assert figure in doc, figure
    assert sizes.SYMBOLIC_MAX_WORLD_STATES == 2**62
    assert "docs/limits.md" in (ROOT / "README.md").read_text()
