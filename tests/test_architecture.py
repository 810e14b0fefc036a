"""The import graph of the project's own packages: no circles, and imports run one way only.

    application (cli, collect, train, evaluate, validity, perf, plots, runner/)  ->  {tasks, methods}  ->  library

Tasks are robosuite_tasks, methods are baselines and phaforce_bench.phaforce (and outside packages, found
through entry points); the library is the rest of phaforce_bench. Every import counts, also those inside functions: a lazy
import is still a dependency.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("phaforce_bench", "robosuite_tasks", "baselines")
APPLICATION = {f"phaforce_bench.{m}" for m in ("cli", "collect", "train", "evaluate", "validity", "perf", "plots")}
METHOD_PACKAGES = ("baselines", "phaforce_bench.phaforce")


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
    if module in APPLICATION or module.startswith("phaforce_bench.runner"):
        return "application"
    if any(module == p or module.startswith(p + ".") for p in METHOD_PACKAGES):
        return "methods"
    return "tasks" if module.split(".")[0] == "robosuite_tasks" else "library"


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
    "tasks": {"library", "tasks"},
    "methods": {"library", "methods"},
    "application": {"library", "tasks", "methods", "application"},
}


def test_imports_run_one_way_application_to_plugins_to_library():
    wrong = sorted(f"{m} ({_layer(m)}) imports {t} ({_layer(t)})"
                   for m, targets in _graph().items() for t in targets if _layer(t) not in ALLOWED[_layer(m)])
    assert wrong == []
