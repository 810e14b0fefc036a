"""The scripts left in benchmarks/ (performance benchmarks, experiments beyond the paper, the README's generated
results) import against the current package: a refactor that moves what they use fails here, not at their next run."""

import importlib.util
import sys
from pathlib import Path

import pytest

from phaforce_bench.core.registry import TASKS

SCRIPTS = sorted((Path(__file__).resolve().parents[1] / "benchmarks").glob("*.py"))


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.name)
def test_a_benchmark_script_imports(path, monkeypatch):
    monkeypatch.syspath_prepend(str(path.parents[1]))  # `--import benchmarks.wipe_height_seen` imports it so
    spec = importlib.util.spec_from_file_location(f"benchmarks_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    before = set(TASKS.names())
    try:
        spec.loader.exec_module(module)  # their work sits behind `if __name__ == "__main__"`
    finally:
        for name in set(TASKS.names()) - before:  # a study variant registers its tasks: not for the other tests
            TASKS.forget(name)
    assert module.__doc__, f"{path.name} says what it measures in its docstring"
