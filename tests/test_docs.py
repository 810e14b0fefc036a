"""The documentation a user reads: the README's first screen, every link into the repository, the generated tables,
and the docs site's strict build."""

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

from phaforce_bench.reporting.readme import OPEN, fill_tables

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 250
FIRST_SCREEN = 60  # lines: the install, main and test commands must be there

FENCE = re.compile(r"^(```|~~~)")
# [text](target) and ![alt](target); the target ends at whitespace or ')' (an optional "title" follows a space)
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HTML_SRC = re.compile(r"<(?:img|a)\b[^>]*?\b(?:src|href)=\"([^\"]+)\"")


def markdown_files():
    """The Markdown a user reads: README, BENCHMARKS, the docs site, and every README under results/ and examples/."""
    files = [ROOT / "README.md", ROOT / "BENCHMARKS.md"]
    files += sorted((ROOT / "docs").rglob("*.md"))
    for folder in ("results", "examples"):
        files += sorted((ROOT / folder).rglob("README.md"))
    return [f for f in files if f.is_file()]


def prose(text):
    """`text` without its fenced code blocks and inline code spans: a link shown as code is not a link."""
    out, fenced = [], False
    for line in text.split("\n"):
        if FENCE.match(line.strip()):
            fenced = not fenced
            out.append("")
            continue
        out.append("" if fenced else re.sub(r"`[^`]*`", "", line))
    return "\n".join(out)


def local_links(text):
    """(line number, target) of every relative link of `text`: no URL scheme, no pure anchor."""
    for n, line in enumerate(prose(text).split("\n"), 1):
        for m in list(LINK.finditer(line)) + list(HTML_SRC.finditer(line)):
            target = m[1]
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
                continue
            yield n, target.split("#")[0].split("?")[0]


def test_readme_is_short_and_its_first_screen_has_the_three_commands():
    lines = (ROOT / "README.md").read_text().split("\n")
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"
    first = "\n".join(lines[:FIRST_SCREEN])
    for command in ('pip install torch==2.13.0 && pip install -e ".[test]"', "phaforce-bench run --profile quick",
                    "\npytest\n"):
        assert command in first, f"README.md: {command.strip()!r} not in its first {FIRST_SCREEN} lines"


def test_the_ci_script_runs_the_readme_install_line_and_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install torch==2.13.0 && pip install -e ".[test]"' in ci
    assert re.search(r"^pytest$", ci, re.M) and "mkdocs build --strict" in ci


def test_the_link_check_finds_a_broken_link(tmp_path):
    text = "see [a](missing.md), [b](https://x.org/y), [c](#here), `[d](in_code.md)`\n```\n[e](fenced.md)\n```"
    assert [t for _, t in local_links(text)] == ["missing.md"]


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_into_the_repository_resolves(path):
    broken = [f"{path.relative_to(ROOT)}:{n}: {target}" for n, target in local_links(path.read_text())
              if target and not (path.parent / target).exists()]
    assert not broken, "links to nothing:\n" + "\n".join(broken)


@pytest.mark.parametrize("path", [p for p in markdown_files() if any(OPEN.match(line) for line in
                                                                        p.read_text().split("\n"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_generated_tables_are_the_committed_files(path):
    text = path.read_text()
    assert fill_tables(text, path.parent, str(path)) == text, f"run: phaforce-bench tables --fill {path}"


def test_the_readme_headline_tables_are_generated_from_the_committed_study():
    """The README's results are the `cpu` study's files (filled by `phaforce-bench tables --fill README.md`), the
    paper's beside them and the rank agreement under them; the equality itself is the test above."""
    marked = [OPEN.match(line)[1] for line in (ROOT / "README.md").read_text().split("\n") if OPEN.match(line)]
    assert marked[:3] == ["results/cpu/tables/main.md", "results/cpu/tables/paper_main.md",
                          "results/cpu/tables/rank_agreement.md"]


@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None, reason="the docs extra is not installed")
def test_the_docs_site_builds_strictly(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-4000:]
