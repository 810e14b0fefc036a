"""The task declaration and the Fast residual machinery every method shares (paper Sec. III-D)."""

import gymnasium as gym
import numpy as np
import pytest
import robosuite

from phaforce_bench.core.fast import ResidualIntegrator, compose_residual
from phaforce_bench.lib.geometry import pose_to_mat, quat_to_mat, twist_to_pose_increment
from phaforce_bench.core.rollout import rollout_expert
from phaforce_bench.lib.spec import (
    ALPHA_RPY, ALPHA_XYZ, CHANNELS, Phase, comply_teacher, force_tracking_teacher,
)
from phaforce_bench.core.registry import get_task, task_names
from phaforce_tiny_task import env as _tiny_env  # noqa: F401  (registers TablePress with robosuite)
from phaforce_tiny_task.spec import TABLE_PRESS


def test_adding_a_task_is_one_env_one_declaration_one_expert():
    """The example package examples/tiny_task, the whole recipe of docs/adding_a_task.md: everything picks it up."""
    assert "table-press" in task_names()
    spec = get_task("table-press")
    env = robosuite.make("TablePress", robots="Rizon4s", obs_mode="state")
    assert env.reset(seed=0)["object_state"].shape == (3,)
    genv = gym.make("phaforce_bench/TablePress-v0", obs_mode="state")
    obs, _ = genv.reset(seed=0)
    assert "object_state" in obs
    episode = rollout_expert(spec.make_env("state"), spec, seed=2)
    assert episode.success
    np.testing.assert_array_equal(spec.subspace_masks(), [[0] * 6, [0, 0, 1, 0, 0, 0], [0] * 6])


def test_paper_teacher_gains():
    assert ALPHA_XYZ == 5e-5 and ALPHA_RPY == 3e-2
    assert CHANNELS == ("x", "y", "z", "roll", "pitch", "yaw")


def test_forbidden_channels_of_a_phase_receive_no_correction():
    spec = TABLE_PRESS
    c = np.arange(1.0, 7.0)  # a raw channel residual c_t in every channel
    belief = spec.one_hot("press")
    routed = spec.route(c, belief, contact_prob=1.0)
    np.testing.assert_array_equal(routed, [0, 0, 3.0, 0, 0, 0])


def test_routing_is_a_phase_belief_mixture_of_masks_gated_by_contact():
    """delta_xi_t = p_c (sum_k p_k B_k) c_t."""
    spec = TABLE_PRESS
    c = np.ones(6)
    belief = np.array([0.5, 0.25, 0.25])
    np.testing.assert_allclose(spec.route(c, belief, contact_prob=0.8), 0.8 * 0.25 * np.eye(6)[2])
    np.testing.assert_array_equal(spec.route(c, belief, contact_prob=0.0), np.zeros(6))


def test_the_mixed_teacher_is_the_belief_weighted_phase_teachers_gated_by_contact():
    spec = TABLE_PRESS
    wrench = np.array([1.0, 2.0, -20.0, 0.1, 0.2, 0.3])
    belief = np.array([0.2, 0.7, 0.1])
    expected = 0.6 * 0.7 * ALPHA_XYZ * (-20.0 - -10.0) * np.eye(6)[2]
    np.testing.assert_allclose(spec.mixed_teacher(wrench, belief, contact_prob=0.6), expected)


def test_a_force_tracking_teacher_relieves_over_pressure():
    """Over-pressing (F_z = -30 N against a -12 N target) steps the tool out of the surface (-z_TCP)."""
    teacher = force_tracking_teacher(-12.0)
    assert teacher([0, 0, -30.0, 0, 0, 0])[2] < 0
    assert teacher([0, 0, -5.0, 0, 0, 0])[2] > 0
    np.testing.assert_array_equal(teacher([3.0, 4.0, -12.0, 1.0, 1.0, 1.0]), np.zeros(6))


def test_a_comply_teacher_yields_along_the_external_wrench_in_its_channels_only():
    teacher = comply_teacher(("x", "y", "yaw"))
    out = teacher([2.0, -4.0, -10.0, 0.5, 0.5, 0.2])
    np.testing.assert_allclose(out, [2.0 * ALPHA_XYZ, -4.0 * ALPHA_XYZ, 0, 0, 0, 0.2 * ALPHA_RPY])


def test_bad_declarations_are_rejected():
    with pytest.raises(ValueError, match="unknown corrective channel"):
        Phase("search", ("x", "twist"), comply_teacher(("x",)))
    with pytest.raises(ValueError, match="no teacher"):
        Phase("search", ("x",))
    with pytest.raises(ValueError, match="no phase 'insert'"):
        TABLE_PRESS.phase_index("insert")


def test_the_executed_pose_is_the_slow_pose_composed_with_the_fast_offset_in_the_tcp_frame():
    """T_t = T_slow o Delta T_fast."""
    slow = np.array([0.1, 0.2, 0.9, 1.0, 0.0, 0.0, 0.0, 0.05])  # pointing down
    offset = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.1])
    executed = compose_residual(slow, offset)
    expected = pose_to_mat(slow[:3], slow[3:7]) @ twist_to_pose_increment(offset)
    np.testing.assert_allclose(executed[:3], expected[:3, 3])
    np.testing.assert_allclose(quat_to_mat(executed[3:7]), expected[:3, :3], atol=1e-12)
    assert executed[2] == pytest.approx(0.89)  # +z of a downward tool is down in the world
    assert executed[7] == 0.05


def test_the_residual_integrator_integrates_with_a_leak_and_is_bounded():
    integ = ResidualIntegrator(leak=0.9)
    for _ in range(200):
        off = integ.update([1e-3, 0, 0, 0, 0, 0])
    assert off[0] == pytest.approx(1e-3 / (1 - 0.9), rel=1e-6)  # steady state delta / (1 - lambda)
    for _ in range(200):
        off = integ.update(np.zeros(6))
    assert abs(off[0]) < 1e-9  # decays back to the slow plan
    big = ResidualIntegrator()
    for _ in range(1000):
        off = big.update([0.01, 0.01, 0, 0.1, 0, 0])
    assert np.linalg.norm(off[:3]) == pytest.approx(0.05) and np.linalg.norm(off[3:]) == pytest.approx(0.35)
    with pytest.raises(ValueError, match="fast residual"):
        big.update([np.nan] * 6)


def test_wilson_interval_matches_the_textbook_value():
    from phaforce_bench.lib.stats import format_rate, wilson_interval

    lo, hi = wilson_interval(17, 20)
    assert lo == pytest.approx(0.6396, abs=1e-3) and hi == pytest.approx(0.9476, abs=1e-3)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    assert format_rate(17, 20) == "85 % [64, 95] (17/20)"


def test_the_offset_leaks_back_to_the_slow_plan_only_out_of_contact():
    integ = ResidualIntegrator(leak=0.9)
    integ.update([0, 0, 0.01, 0, 0, 0], contact_prob=1.0)
    for _ in range(50):
        off = integ.update(np.zeros(6), contact_prob=1.0)
    assert off[2] == pytest.approx(0.01)  # in contact: a pure integral, the correction is held
    for _ in range(50):
        off = integ.update(np.zeros(6), contact_prob=0.0)
    assert off[2] == pytest.approx(0.01 * 0.9**50)  # in free space it decays
    with pytest.raises(ValueError, match="contact_prob"):
        integ.update(np.zeros(6), contact_prob=1.5)


# The paper's Table "Corrective subspaces for force-critical phases across tasks" (Sec. IV-B).
PAPER_PHASES = {
    "charger": ("approach", "search", "recovery", "insert", "done"),
    "usb": ("approach", "search", "recovery", "insert", "done"),
    "drawer": ("pick", "unlock", "pull", "done"),
    "wipe-id": ("pick", "approach", "wiping", "done"),
    "wipe-ood": ("pick", "approach", "wiping", "done"),
}
PAPER_SUBSPACES = {
    "search": ("x", "y", "yaw"), "insert": ("z", "yaw"), "unlock": ("x", "y"),
    "pull": ("x", "y", "roll", "pitch"), "wiping": ("z",),
}


@pytest.mark.parametrize("task", sorted(PAPER_PHASES))
def test_every_task_declares_the_papers_phases_and_corrective_subspaces(task):
    spec = get_task(task)
    assert spec.phase_names == PAPER_PHASES[task]
    for phase in spec.phases:
        assert set(phase.subspace) == set(PAPER_SUBSPACES.get(phase.name, ())), (task, phase.name)
        assert (phase.teacher is not None) == bool(phase.subspace)


def test_the_task_table_in_the_docs_is_generated_from_the_declarations():
    from phaforce_bench.core.registry import format_task_table

    table = format_task_table(["usb", "wipe-ood"])
    assert "| usb | `USBPlugIn` | approach, search, recovery, insert, done | search: x y yaw" in table
    assert "wiping: z (track F_z* = -12 N)" in table


# ------------------------------------------------------------------ task packages
TASK_PACKAGES = {"robosuite_tasks.plug_in": ("charger", "usb"), "robosuite_tasks.drawer": ("drawer",),
                 "robosuite_tasks.wiping": ("wipe-id", "wipe-ood"),
                 "phaforce_tiny_task": ("table-press",)}  # the example of docs/adding_a_task.md follows the same rules
NUMPY_ONLY = ("constants", "labels", "metrics")  # what labelling, metrics and teachers read: no simulator


def _imports(path):
    """The absolute names of the modules `path` imports (`from a.b import c` counts a.b and a.b.c)."""
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _package_modules(package):
    import importlib
    from pathlib import Path

    root = Path(importlib.import_module(package).__file__).parent
    return {p.stem: _imports(p) for p in sorted(root.glob("*.py"))}


@pytest.mark.parametrize("package", sorted(TASK_PACKAGES))
def test_only_the_declaration_imports_the_task_package_and_no_module_imports_its_importer(package):
    """spec.py imports the numpy-only modules; env, expert and validity checks are named by reference;
    nothing imports spec; the package's import graph has no cycle; __init__ imports nothing."""
    modules = _package_modules(package)
    assert {"constants", "env", "expert", "labels", "spec"} <= set(modules)  # metrics: where the task has its own
    assert "metrics" in modules or not package.startswith("robosuite_tasks.")
    prefix = f"{package}."
    own = {name: {m[len(prefix):].split(".")[0] for m in imported if m.startswith(prefix)} & set(modules)
           for name, imported in modules.items()}
    assert own["spec"] <= set(NUMPY_ONLY), own["spec"]  # env, expert, validity: by "module:attr" reference
    assert not any("spec" in deps for name, deps in own.items() if name != "spec"), own
    assert own["expert"] <= {"constants", "grasp"}, own["expert"]  # what the expert is told, never the env
    assert not own["__init__"] and not any(m.startswith("robosuite") for m in modules["__init__"])

    def reaches(start, target, seen=()):
        return any(dep == target or (dep not in seen and reaches(dep, target, seen + (dep,))) for dep in own[start])

    assert not [name for name in own if reaches(name, name)], own  # no module imports (via others) its importer
    for name in set(NUMPY_ONLY) & set(modules):
        simulator = {m for m in modules[name] if m.split(".")[0] in ("robosuite", "mujoco")
                     or m.startswith("robosuite_tasks.contact_env")}
        assert not simulator, (name, simulator)


@pytest.mark.parametrize("package", sorted(TASK_PACKAGES))
def test_each_declaration_names_the_packages_phases_env_expert_and_checks_by_reference(package):
    import importlib

    from phaforce_bench.lib.refs import resolve
    from phaforce_bench.core.registry import TASKS

    constants = importlib.import_module(f"{package}.constants")
    for task in TASK_PACKAGES[package]:
        spec = get_task(task)
        assert TASKS.reference(task).startswith(f"{package}.spec:")  # an entry point (setup.cfg, pyproject.toml)
        assert spec.phase_names == constants.PHASES  # the labeller's phase indices are the declaration's
        assert spec.env.startswith(f"{package}.env:") and isinstance(resolve(spec.env), type)
        assert spec.expert.startswith(f"{package}.expert:") and callable(resolve(spec.expert))
        for check in spec.validity_checks:
            assert check.run.startswith(f"{package}.validity:") and callable(resolve(check.run))
    assert get_task("wipe-ood").train_task == "wipe-id" and get_task("wipe-ood").demo_task == "wipe-id"
    assert get_task("wipe-id").demo_task == "wipe-id"


def test_the_validity_run_is_generic_over_the_declared_checks():
    """validity.py names no task and imports no task package: each task's figures beyond the expert come
    from its own ValidityChecks (phaforce_bench/app/validity.py; the layering is tests/test_architecture.py's)."""
    from pathlib import Path

    import phaforce_bench.app.validity as validity

    path = Path(validity.__file__)
    assert not [m for m in _imports(path) if m.split(".")[0] == "robosuite_tasks"]
    source = path.read_text()
    assert not [t for packages in TASK_PACKAGES.values() for t in packages if f'"{t}"' in source]
