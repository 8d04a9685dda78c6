"""The repository stands alone: its semantics reference exists and every citation of it resolves.

docs/semantics.md has the sections 1-10 that code and docs cite as "docs/semantics.md
section N"; no tracked file outside tests/ points to notes a user does not have.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "semantics.md"
# built from pieces so that this file does not cite what it checks
SHARED_NOTES = ("SEMANTICS" + ".md", ".." + "/shared")
CITATION = re.compile(r"docs/semantics\.md\s+sections?\s+(\d+(?:\.\d+)?(?:\s*(?:-|,|and)\s*\d+(?:\.\d+)?)*)")


def _tracked_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / name for name in out.decode().split("\0") if name]


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
        return None  # binary files cite nothing


def _sections() -> set[str]:
    """Return the numbers of the doc's numbered headings: "7" for "## 7. ...", "7.4" for "### 7.4 ..."."""
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", DOC.read_text(), re.M))


def _cited(text: str) -> list[str]:
    """Return every section number cited in ``text``; a range ``5-8`` gives 5, 6, 7, 8."""
    out = []
    for group in CITATION.findall(text):
        for part in re.split(r"\s*(?:,|and)\s*", group):
            ends = [p.strip() for p in part.split("-")]
            if len(ends) == 2 and ends[0].isdigit() and ends[1].isdigit():
                out += [str(n) for n in range(int(ends[0]), int(ends[1]) + 1)]
            else:
                out += ends
    return out


def test_the_reference_has_sections_1_to_10():
    sections = _sections()
    assert {str(n) for n in range(1, 11)} <= sections
    # an extension is announced as planned until it is implemented (then listed here)
    implemented = {"10.1", "10.2", "10.3"}
    ten = DOC.read_text().split("## 10.", 1)[1]
    headings = re.findall(r"^### (10\.\d) (.*)$", ten, re.M)
    assert len(headings) == 4
    for number, title in headings:
        assert ("(planned)" not in title) == (number in implemented), (number, title)


def test_the_citation_parser_reads_ranges_lists_and_subsections():
    cite = "docs/semantics.md section"
    assert _cited(f"({cite}s 5-8) and {cite}s 1-4 and 7, {cite} 10.1") == ["5", "6", "7", "8", "1", "2", "3", "4",
                                                                          "7", "10.1"]
    assert _cited(f"{cite}s 6\n   and 7") == ["6", "7"]
    assert set(_cited(f"{cite} 11")) - _sections() == {"11"}


def test_every_citation_names_a_section_that_exists():
    sections = _sections()
    bad, total = [], 0
    for path in _tracked_files():
        text = _text(path)
        if text is None:
            continue
        for number in _cited(text):
            total += 1
            if number not in sections:
                bad.append(f"{path.relative_to(ROOT)}: section {number}")
    assert not bad
    assert total >= 50  # the code and docs cite it throughout; a broken pattern would find none


def test_no_tracked_file_outside_tests_points_to_the_shared_notes():
    hits = []
    for path in _tracked_files():
        rel = path.relative_to(ROOT)
        if rel.parts[0] == "tests":
            continue
        text = _text(path)
        if text is not None:
            hits += [f"{rel}: {needle}" for needle in SHARED_NOTES if needle in text]
    assert not hits
    assert not (ROOT / "docs" / "semantics-choices.md").exists()
