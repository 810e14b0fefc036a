"""results/ is indexed: every folder of results/ and of results/archive/ is named by a link in results/README.md or
results/archive/README.md, and no record lies loose at the top of results/ (each belongs to its study's folder)."""

import re
import subprocess
from pathlib import Path, PurePosixPath

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
INDEXES = (RESULTS / "README.md", RESULTS / "archive" / "README.md")
LINK = re.compile(r"\]\(\s*<?([^)\s>]+)")  # the target of [text](target)


def committed_files():
    """Every file under results/, relative to it: git's tracked files in a checkout (a user's own runs under
    results/ are not the committed tree), else the files on disk."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--", "results"], cwd=ROOT, capture_output=True, text=True,
                                check=True).stdout.split("\0")
    except (OSError, subprocess.CalledProcessError):
        listed = []
    files = [PurePosixPath(p).relative_to("results") for p in listed if p]
    return files or [PurePosixPath(p.relative_to(RESULTS).as_posix()) for p in RESULTS.rglob("*") if p.is_file()]


def linked_paths():
    """Each link target of the two indexes as a path relative to results/ (anchors dropped)."""
    out = set()
    for index in INDEXES:
        for target in LINK.findall(index.read_text()):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue
            path = (index.parent / target.split("#")[0]).resolve()
            if path.is_relative_to(RESULTS):
                out.add(PurePosixPath(path.relative_to(RESULTS).as_posix()))
    return out


def folders(files, under=()):
    """The names of the folders directly under results/<under> that hold a file."""
    n = len(under)
    return {f.parts[n] for f in files if len(f.parts) > n + 1 and f.parts[:n] == tuple(under)}


def test_both_indexes_exist():
    for index in INDEXES:
        assert index.is_file(), f"{index.relative_to(ROOT)} is missing"


def test_every_results_folder_and_archived_folder_is_named_in_an_index():
    files, linked = committed_files(), linked_paths()
    for under in ((), ("archive",)):
        named = {p.parts[len(under)] for p in linked if len(p.parts) > len(under) and p.parts[:len(under)] == under}
        missing = sorted(folders(files, under) - named)
        where = "results/" + "".join(f"{u}/" for u in under)
        assert not missing, f"folders of {where} no index links to: {missing} (results/README.md, archive/README.md)"


def test_no_record_lies_loose_at_the_top_of_results():
    loose = sorted(str(f) for f in committed_files() if len(f.parts) == 1 and f.name != "README.md")
    assert not loose, f"records at the top of results/ (move each into its study's folder): {loose}"


def test_the_index_check_sees_an_unnamed_folder():
    files = [PurePosixPath(p) for p in ("cpu/run.json", "new_study/eval/x.jsonl", "archive/old/x.json", "README.md")]
    assert folders(files) == {"cpu", "new_study", "archive"}
    assert folders(files, ("archive",)) == {"old"}
