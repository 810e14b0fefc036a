"""The registries of tasks and methods: names resolved lazily through entry points.

A task is a `TaskSpec` and a method a `Policy` subclass, each found by name. A package declares its
tasks and methods as entry points (setup.cfg):

    [options.entry_points]
    phaforce_bench.tasks =
        usb = robosuite_tasks.plug_in.spec:USB
    phaforce_bench.methods =
        dp = baselines.dp.modeling_dp:DiffusionPolicy

The project's own tasks and methods are found exactly as an outside researcher's are: nothing in the
library imports robosuite_tasks or baselines. `get_task("usb")` imports only the module that holds
the declaration. `register_task` / `register_method` add objects at run time (tests, notebooks);
such a registration lives in its own process only, so spawned workers find it only if they import
the module that makes it (`imports=` of collect).

A task's "module:attr" references (its env class, expert, validity checks) are resolved by
phaforce_bench.lib.refs.resolve when first needed.
"""

import importlib
import importlib.metadata
import sys

TASK_GROUP = "phaforce_bench.tasks"
METHOD_GROUP = "phaforce_bench.methods"


class Registry:
    """Names -> objects of one kind, from an entry-point group plus run-time registrations."""

    def __init__(self, group, kind, check):
        self.group, self.kind, self.check = group, kind, check
        self._runtime = {}  # name -> object registered in this process
        self._loaded = {}  # name -> object loaded from its entry point
        self._eps, self._eps_key = None, None
        self.listeners = []  # called with each object on first load or registration (e.g. Gymnasium ids)

    def _entry_points(self):
        """name -> EntryPoint; rescanned when sys.path changes (an outside package was put on it)."""
        key = tuple(sys.path)
        if self._eps is None or key != self._eps_key:
            found = {}
            for ep in importlib.metadata.entry_points(group=self.group):
                other = found.get(ep.name)
                if other is not None and other.value != ep.value:
                    raise ValueError(f"{self.kind} {ep.name!r} is declared twice in entry-point group {self.group!r}: "
                                     f"{other.value!r} and {ep.value!r}; uninstall one of the packages")
                found[ep.name] = ep
            self._eps, self._eps_key = found, key
        return self._eps

    def names(self):
        """Every known name, sorted; imports nothing."""
        return sorted(set(self._entry_points()) | set(self._runtime))

    def reference(self, name):
        """The "module:attr" an entry point gives for `name`, or None for a run-time registration."""
        if name in self._runtime:
            return None
        ep = self._entry_points().get(name)
        return ep.value if ep is not None else None

    def get(self, name):
        if name in self._runtime:
            return self._runtime[name]
        if name in self._loaded:
            return self._loaded[name]
        ep = self._entry_points().get(name)
        if ep is None:
            raise ValueError(f"unknown {self.kind} {name!r}: expected one of {self.names()}")
        try:
            obj = ep.load()
        except Exception as e:  # a broken plug-in names itself, it does not take the registry down
            raise ValueError(f"{self.kind} {name!r}: its entry point {ep.value!r} does not load: "
                             f"{type(e).__name__}: {e}") from e
        self.check(obj, f"entry point {name} = {ep.value}")
        if self._name_of(obj) != name:
            raise ValueError(f"entry point {name} = {ep.value} names a {self.kind} called "
                             f"{self._name_of(obj)!r}: the entry-point name must be the {self.kind}'s name")
        self._loaded[name] = obj
        self._notify(obj)
        return obj

    def register(self, obj):
        """Add (or replace) `obj` under its own name in this process; returns it (usable as a decorator)."""
        self.check(obj, f"register_{self.kind}")
        self._runtime[self._name_of(obj)] = obj
        self._notify(obj)
        return obj

    def forget(self, name):
        """Drop a run-time registration and any cached entry-point load of `name` (tests, reloads)."""
        self._runtime.pop(name, None)
        self._loaded.pop(name, None)

    def _notify(self, obj):
        for listener in self.listeners:
            listener(obj)

    @staticmethod
    def _name_of(obj):
        return obj.name


def _check_task(obj, where):
    from phaforce_bench.lib.spec import TaskSpec

    if not isinstance(obj, TaskSpec):
        raise TypeError(f"{where}: expected a TaskSpec, got {type(obj).__name__}")


def _check_method(obj, where):
    from phaforce_bench.core.policy.base import Policy

    if not (isinstance(obj, type) and issubclass(obj, Policy)):
        raise TypeError(f"{where}: expected a Policy subclass, got {obj!r}")
    if not obj.name:
        raise ValueError(f"{where}: {obj.__name__} has no method name (set the class attribute `name`)")


TASKS = Registry(TASK_GROUP, "task", _check_task)
METHODS = Registry(METHOD_GROUP, "method", _check_method)


def get_task(name):
    """The TaskSpec called `name`; a ValueError listing the known names otherwise."""
    return TASKS.get(name)


def task_names():
    return TASKS.names()


def register_task(spec):
    """Register a TaskSpec in this process (tests, notebooks); packages declare entry points instead."""
    return TASKS.register(spec)


def method_class(name):
    """The Policy subclass called `name`; a ValueError listing the known names otherwise."""
    return METHODS.get(name)


def method_names():
    return METHODS.names()


def register_method(cls):
    """Class decorator: register a Policy subclass in this process under its `name`."""
    return METHODS.register(cls)


def load_environments(names=None):
    """{task: its environment class} of every registered task (or of `names`). Importing a task's environment class
    registers it with robosuite, with what its package registers beside it (robots, grippers, a base scene), so the
    application reaches `robosuite.make` through the tasks' declarations rather than by importing their packages."""
    return {name: get_task(name).env_class for name in (names or task_names())}


def format_task_table(names=None) -> str:
    """Markdown table of the declared tasks: phases and the corrective subspace of each phase (the docs read this)."""
    lines = ["| task (CLI) | environment | phases (in order) | force-critical phases: corrective subspace (teacher) |",
             "|---|---|---|---|"]
    for name in names or task_names():
        spec = get_task(name)
        critical = "; ".join(
            f"{p.name}: {' '.join(p.subspace)} ({p.teacher.__doc__})" for p in spec.phases if p.subspace)
        lines.append(f"| {spec.name} | `{spec.env_name}` | {', '.join(spec.phase_names)} | {critical} |")
    return "\n".join(lines)
