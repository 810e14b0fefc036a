"""The import graph of the project's own packages: no circles, and imports run one way only, down the layers
that the folders show.

    application   phaforce_bench.app        the CLI verbs, the runner, the diagnostics
    reporting     phaforce_bench.reporting  tables, leaderboard, plots, videos, the paper's numbers
    plug-ins      robosuite_tasks (tasks); baselines, phaforce_bench.methods (methods)
    policy core   phaforce_bench.core       registry, nn, policy, training, datasets, executor, rollout
    library       phaforce_bench.lib        spec, geometry, constants, io, checks, stats, version

A layer imports its own and the layers below it; tasks and methods do not import each other, and reporting imports
no plug-in (it reads records, and finds methods through the registry). The application imports no task, and nothing
in phaforce_bench imports robosuite_tasks or baselines: they are plug-ins, found through the registry. Every import
counts, also those inside functions: a lazy import is still a dependency.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("phaforce_bench", "robosuite_tasks", "baselines")
# (layer, the package prefixes that make it up), top to bottom
LAYERS = (
    ("application", ("phaforce_bench.app",)),
    ("reporting", ("phaforce_bench.reporting",)),
    ("tasks", ("robosuite_tasks",)),
    ("methods", ("baselines", "phaforce_bench.methods")),
    ("core", ("phaforce_bench.core",)),
    ("library", ("phaforce_bench.lib",)),
)
TOP_LEVEL = {"phaforce_bench", "phaforce_bench.__main__"}  # the package's version, and `python -m phaforce_bench`


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules():
    return {_module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


def _imports(name, path, known):
    """Project modules that `name` imports (the submodule where `from pkg import sub` names one)."""
    is_package = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in known else module for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:  # `import a.b.c` of a project module, or a name in it
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def _graph():
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _layer(module):
    if module == "phaforce_bench":
        return "library"
    if module == "phaforce_bench.__main__":
        return "application"
    for layer, prefixes in LAYERS:
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return layer
    raise AssertionError(f"{module} is in no layer: put it in one of {[p for _, ps in LAYERS for p in ps]}")


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_has_no_circles():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


ALLOWED = {
    "library": {"library"},
    "core": {"library", "core"},
    "tasks": {"library", "core", "tasks"},
    "methods": {"library", "core", "methods"},
    "reporting": {"library", "core", "reporting"},
    "application": {"library", "core", "methods", "reporting", "application"},
}
# The plug-in packages phaforce_bench builds on: it finds their tasks and methods through the registry (entry points,
# "module:attr" references), as it finds an outside researcher's, and never imports them, lazily or by name.
PLUG_IN_PACKAGES = ("robosuite_tasks", "baselines")


def _named_plug_in_imports(path):
    """Imports by name that the import graph does not see: importlib.import_module / __import__ of a string constant
    naming a plug-in package, and "module:attr" references to one (what lib.refs.resolve imports)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not (isinstance(node, ast.Constant) and isinstance(node.value, str)):
            continue
        target = node.value.partition(":")[0] if ":" in node.value else node.value
        if re.fullmatch(r"[A-Za-z_][\w.]*", target) and target.split(".")[0] in PLUG_IN_PACKAGES and (
                ":" in node.value or "." in target or target in PLUG_IN_PACKAGES):
            found.append(node.value)
    return found


def _plug_in_imports(graph, modules):
    """'<module> imports <target>' for each import of a plug-in package by a phaforce_bench module."""
    wrong = [f"{m} imports {t}" for m, targets in graph.items() if m.split(".")[0] == "phaforce_bench"
             for t in targets if t.split(".")[0] in PLUG_IN_PACKAGES]
    wrong += [f"{m} imports {s!r} by name" for m, path in modules.items() if m.split(".")[0] == "phaforce_bench"
              and m != "phaforce_bench.core.registry" for s in _named_plug_in_imports(path)]
    return sorted(wrong)


def test_phaforce_bench_imports_no_plug_in_package():
    """The application, the reporting and the library reach the project's tasks (robosuite_tasks) and baselines only
    through the registry, so the package they build on does not import them back."""
    modules = _modules()
    assert _plug_in_imports(_graph(), modules) == []


def test_the_plug_in_check_catches_a_lazy_and_a_named_import(tmp_path):
    lazy = tmp_path / "lazy.py"
    lazy.write_text("def f():\n    from robosuite_tasks.wiping.metrics import PRESSED_FORCE\n")
    named = tmp_path / "named.py"
    named.write_text("import importlib\nimportlib.import_module('baselines.rdp')\nREF = 'robosuite_tasks.x:Y'\n"
                     "DOC = 'mentions robosuite_tasks in prose: not an import'\n")
    modules = {"phaforce_bench.app.lazy": lazy, "phaforce_bench.app.named": named}
    known = {**modules, "robosuite_tasks.wiping.metrics": lazy}
    graph = {m: _imports(m, p, known) for m, p in modules.items()}
    assert _plug_in_imports(graph, modules) == [
        "phaforce_bench.app.lazy imports robosuite_tasks.wiping.metrics",
        "phaforce_bench.app.named imports 'baselines.rdp' by name",
        "phaforce_bench.app.named imports 'robosuite_tasks.x:Y' by name"]


def test_every_module_is_in_a_layer_package():
    """No flat module beside the layer packages: a new module has to say which layer it belongs to."""
    loose = sorted(m for m in _modules() if m.count(".") == 1 and m.startswith("phaforce_bench.")
                   and m not in TOP_LEVEL and not any(m == p for _, ps in LAYERS for p in ps))
    assert loose == []
    assert {_layer(m) for m in _modules()} == {layer for layer, _ in LAYERS}


def test_imports_run_down_the_layers():
    wrong = sorted(f"{m} ({_layer(m)}) imports {t} ({_layer(t)})"
                   for m, targets in _graph().items() for t in targets if _layer(t) not in ALLOWED[_layer(m)])
    assert wrong == []


def test_the_layer_check_catches_an_upward_import():
    graph = {"phaforce_bench.core.executor": {"robosuite_tasks.wiping.env"}, "phaforce_bench.lib.io": set()}
    wrong = [(m, t) for m, ts in graph.items() for t in ts if _layer(t) not in ALLOWED[_layer(m)]]
    assert wrong == [("phaforce_bench.core.executor", "robosuite_tasks.wiping.env")]
