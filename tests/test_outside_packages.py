"""The example packages of examples/, installed the way a lab's own package would be, then used by name only.

pip installs examples/tiny_task and examples/linear_method into a folder (offline: --no-deps --no-build-isolation);
a fresh interpreter that has only that folder added finds the task "table-press" and the method "linear" through
their entry points, collects with spawned workers (which find the task the same way), trains, evaluates and lists
them. Nothing registers anything by hand. (The other tests find the same packages in place: tests/conftest.py.)
"""

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from phaforce_bench.app.cli import main
from phaforce_bench.core.registry import METHODS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Run in the fresh interpreter: argv[1] the install folder, argv[2] a work folder. (The spawned workers import this
# script as their __mp_main__: the work runs under the __main__ guard.)
USE_BY_NAME = '''
import sys
from pathlib import Path

from phaforce_bench.app.cli import main
from phaforce_bench.core.registry import METHODS, TASKS


def use_by_name(site, work):
    import phaforce_linear_method, phaforce_tiny_task

    for package in (phaforce_tiny_task, phaforce_linear_method):  # the installed copies, not examples/ in place
        assert Path(package.__file__).is_relative_to(site), package.__file__
    assert TASKS.reference("table-press") == "phaforce_tiny_task.spec:TABLE_PRESS"
    assert METHODS.reference("linear") == "phaforce_linear_method.modeling_linear:LinearPolicy"
    data, run = work / "tp.hdf5", work / "run"
    # Two spawned workers: they find the task by its entry point, with no --import.
    assert main(["collect", "--task", "table-press", "--episodes", "4", "--out", str(data), "--workers", "2"]) == 0
    assert main(["train", "--method", "linear", "--task", "table-press", "--data", str(data), "--profile", "smoke",
                 "--out", str(run)]) == 0
    assert main(["eval", "--checkpoint", str(run / "policy.pt"), "--task", "table-press", "--trials", "2",
                 "--out", str(work / "eval.jsonl")]) == 0
    assert main(["tasks"]) == 0 and main(["methods"]) == 0


if __name__ == "__main__":
    use_by_name(Path(sys.argv[1]), Path(sys.argv[2]))
'''


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The two example packages pip-installed into a folder of their own (built from copies: pip builds in the
    source tree, and examples/ stays clean)."""
    root = tmp_path_factory.mktemp("outside")
    sources = [shutil.copytree(EXAMPLES / name, root / "src" / name, ignore=shutil.ignore_patterns("__pycache__"))
               for name in ("tiny_task", "linear_method")]
    site = root / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--no-index", "--target", str(site), *map(str, sources)], check=True)
    return site


def test_the_installed_example_task_and_method_are_collected_trained_and_evaluated_by_name(installed, tmp_path):
    assert sorted(p.name for p in installed.glob("*.dist-info")) == ["phaforce_linear_method-0.1.0.dist-info",
                                                                     "phaforce_tiny_task-0.1.0.dist-info"]
    script = tmp_path / "use_by_name.py"
    script.write_text(textwrap.dedent(USE_BY_NAME))
    env = {**os.environ, "PYTHONPATH": str(installed)}  # nothing of the repository's tests/ or examples/ in place
    done = subprocess.run([sys.executable, str(script), str(installed), str(tmp_path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    summary = json.loads((tmp_path / "eval.summary.json").read_text())
    assert summary["run"]["method"] == "linear" and summary["run"]["task"] == "table-press"
    assert summary["run"]["profile"] == "smoke" and summary["results"]["trials"] == 2
    assert "| table-press | `TablePress` | approach, press, done | press: z (" in done.stdout
    assert "phaforce_linear_method.modeling_linear:LinearPolicy" in done.stdout


def test_an_outside_methods_records_are_a_main_table_row_with_its_own_label_after_the_projects(tmp_path):
    folder = tmp_path / "eval"
    folder.mkdir()
    for method, successes in (("dp", 10), ("linear", 12), ("phaforce", 15)):  # by name it would be 2nd
        results = {"task": "usb", "trials": 20, "successes": successes, "metrics": {}}
        (folder / f"eval_{method}_usb.summary.json").write_text(
            json.dumps({"run": {"method": method, "profile": "cpu", "task": "usb"}, "results": results}))
    assert main(["tables", str(folder), "--out", str(tmp_path / "tables")]) == 0
    rows = (tmp_path / "tables" / "main.md").read_text().splitlines()[2:]
    assert [row.split(" | ")[0] for row in rows] == ["| DP", "| PhaForce", "| Linear (example)"]
    assert rows[2].split(" | ")[2] == "60 [39, 78]"  # its own record, in its own row


def test_a_broken_outside_entry_point_names_itself(tmp_path, monkeypatch):
    (tmp_path / "broken_lab").mkdir()
    (tmp_path / "broken_lab" / "__init__.py").write_text("")
    (tmp_path / "broken_lab" / "method.py").write_text("raise ImportError('missing dependency xyz')\n")
    info = tmp_path / "broken_lab-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-lab\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[phaforce_bench.methods]\nbroken = broken_lab.method:BrokenPolicy\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        with pytest.raises(ValueError, match=r"method 'broken': its entry point 'broken_lab.method:BrokenPolicy' "
                                             r"does not load: ImportError: missing dependency xyz"):
            METHODS.get("broken")
    finally:
        METHODS.forget("broken")
        for name in [m for m in sys.modules if m == "broken_lab" or m.startswith("broken_lab.")]:
            del sys.modules[name]


def test_the_pages_that_walk_through_the_examples_show_the_example_files_as_they_are():
    """A code block of docs/adding_a_task.md or docs/adding_a_method.md whose first line names a file of examples/
    (`# examples/...`) is that file's whole text."""
    root = EXAMPLES.parent
    shown = []
    for page in ("adding_a_task.md", "adding_a_method.md"):
        for block in re.findall(r"^```\w*\n# (examples/\S+)\n(.*?)^```$", (root / "docs" / page).read_text(),
                                re.MULTILINE | re.DOTALL):
            path, text = block
            assert text == (root / path).read_text(), f"docs/{page}: the block of {path} is not the file's text"
            shown.append(path)
    assert {"examples/tiny_task/pyproject.toml", "examples/tiny_task/phaforce_tiny_task/spec.py",
            "examples/linear_method/pyproject.toml",
            "examples/linear_method/phaforce_linear_method/modeling_linear.py"} <= set(shown)
