"""The code says what it does and why; the findings live in the docs.

A comment that quotes a dated measurement or points into the journal (a BENCHMARKS.md section, an issue, a
session of a study) goes stale as soon as the figure changes. The packages' comments and docstrings point at a docs
page by name instead (docs/methods/phaforce.md, docs/performance.md, ...).
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("phaforce_bench", "robosuite_tasks", "baselines")
ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth", "tenth",
            "eleventh", "twelfth")
JOURNAL = {
    "a date": re.compile(r"\b20\d\d-\d\d-\d\d\b"),
    "a BENCHMARKS.md section": re.compile(r"BENCHMARKS\.md,"),
    "an issue number": re.compile(r"\bissues? #?\d+", re.IGNORECASE),
    # a study's session in the journal's sense ("the third session"); a process's or a run's session is code
    "a journal session": re.compile(rf"\b(?:{'|'.join(ORDINALS)}|\d+(?:st|nd|rd|th)) sessions?\b|\bsession \d+\b",
                                    re.IGNORECASE),
}


def journal_references(text):
    """[(line number, what, the line)] of each journal reference in `text`."""
    return [(n, what, line.strip()) for n, line in enumerate(text.splitlines(), 1)
            for what, pattern in JOURNAL.items() if pattern.search(line)]


def test_no_code_file_quotes_the_journal():
    found = [f"{path.relative_to(ROOT)}:{n}: {what}: {line}"
             for pkg in PACKAGES for path in sorted((ROOT / pkg).rglob("*.py"))
             for n, what, line in journal_references(path.read_text())]
    assert found == []


@pytest.mark.parametrize("line, what", [
    ("# 16/20 at 12000 steps (BENCHMARKS.md, \"The wiping study\")", "a BENCHMARKS.md section"),
    ("the corrector of 2026-12-19 read 0.1 of the force", "a date"),
    ("SUBSTEP_GOAL = 0.7  # issue 24: the env's substep rate", "an issue number"),
    ("(the wiping study, 4th session)", "a journal session"),
    ("the wiping rows (third and fourth sessions) use it", "a journal session"),
])
def test_the_check_finds_a_journal_reference(line, what):
    assert [w for _, w, _ in journal_references(line)] == [what]


@pytest.mark.parametrize("line", [
    "Each job runs in its own process group (its own session)",
    "the seconds its stage has trained over all its sessions",
    "figures go to docs/performance.md with date, command and machine",
    "'85 % [64, 95] (17/20)'",
])
def test_the_check_leaves_code_words_alone(line):
    assert journal_references(line) == []


DOCS_PAGE = re.compile(r"\bdocs/[\w./-]*\w/?")


def test_every_docs_page_a_code_file_names_exists():
    """A comment's pointer to the docs ("see docs/methods/phaforce.md") leads to a page that is there."""
    missing = sorted({f"{path.relative_to(ROOT)}: {page}" for pkg in PACKAGES for path in (ROOT / pkg).rglob("*.py")
                      for page in DOCS_PAGE.findall(path.read_text()) if not (ROOT / page).exists()})
    assert missing == []
