"""The task declaration: one `TaskSpec` per task, read by the labeller, the Fast corrector, the tables and the docs.

A TaskSpec holds the task's ordered phases; each phase its corrective subspace B_k (a binary mask
over the channels x y z roll pitch yaw of the TCP frame; phases not force-critical have none) and
its physical-prior teacher delta_xi*_{t,k} (paper Sec. III-D); plus the labelling function, the
scripted expert and the per-episode metrics.

Sign convention of the teachers. Our wrench is the external wrench on the tool in the TCP frame, so
a tool pressed onto a surface reads F_z = -F_n (the paper's convention). The paper writes the search
teacher as -alpha F and the wiping teacher as alpha_z (F_z* - F_z); with F_z = -F_n and a TCP z axis
pointing into the surface those move the tool *further* into the contact (over-pressing makes
F_z* - F_z > 0, i.e. a step along +z, into the board): positive feedback. The paper's forms hold for
the wrench the robot applies (the negative of ours). We therefore write every teacher as compliance
along the measured external wrench, which is the paper's teacher with the wrench sign of the applied
force: delta_xi*_i = alpha_i w_i on comply channels, and alpha_z (F_z - F_z*) when tracking a
target force. Tests check that the teacher relieves over-pressure and lateral load.
"""

import math
import numbers
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

CHANNELS = ("x", "y", "z", "roll", "pitch", "yaw")  # c_t / delta_xi channels, TCP frame
ALPHA_XYZ = 5e-5  # alpha_x = alpha_y = alpha_z, m/N per control step
ALPHA_RPY = 3e-2  # alpha_roll = alpha_pitch = alpha_yaw, rad/(N*m) per control step
ALPHA = np.array([ALPHA_XYZ] * 3 + [ALPHA_RPY] * 3)


def channel_mask(channels) -> np.ndarray:
    """Binary mask m_k (6,) over CHANNELS; unknown channel names are an error."""
    unknown = [c for c in channels if c not in CHANNELS]
    if unknown:
        raise ValueError(f"unknown corrective channel(s) {unknown}: expected a subset of {CHANNELS}")
    return np.array([1.0 if c in channels else 0.0 for c in CHANNELS])


def comply_teacher(channels, alpha=ALPHA):
    """delta_xi*_i = alpha_i w_i on `channels`: yield along the external force/torque (relieves load)."""
    mask = channel_mask(channels)

    def teacher(wrench):
        return mask * alpha * np.asarray(wrench, dtype=np.float64)

    teacher.__doc__ = f"comply along {' '.join(channels)}"
    return teacher


def force_tracking_teacher(fz_target, comply_channels=(), alpha=ALPHA):
    """delta_xi*_z = alpha_z (F_z - F_z*) (track the normal force), plus compliance on `comply_channels`."""
    comply = comply_teacher(comply_channels, alpha) if comply_channels else None

    def teacher(wrench):
        w = np.asarray(wrench, dtype=np.float64)
        out = comply(w) if comply else np.zeros(6)
        out[2] = alpha[2] * (w[2] - fz_target)
        return out

    teacher.__doc__ = f"track F_z* = {fz_target:g} N" + (f", comply along {' '.join(comply_channels)}" if comply_channels else "")
    return teacher


@dataclass(frozen=True)
class Phase:
    """One task phase k: its name, corrective subspace B_k = diag(m_k) and teacher delta_xi*_{t,k}."""

    name: str
    subspace: tuple = ()  # activated channels of B_k; empty = no Fast correction in this phase
    teacher: Optional[Callable[[np.ndarray], np.ndarray]] = None  # wrench (6,) -> delta_xi* (6,)

    def __post_init__(self):
        channel_mask(self.subspace)  # validates names
        if self.subspace and self.teacher is None:
            raise ValueError(f"phase {self.name!r} has a corrective subspace {self.subspace} but no teacher")

    @property
    def mask(self) -> np.ndarray:
        return channel_mask(self.subspace)


@dataclass(frozen=True)
class Milestone:
    """One stage of a task's funnel: what a trial has done once `reached` holds at some step.

    reached: an evaluate() dict -> bool. A task declares its milestones in execution order (TaskSpec.funnel); each
    trial's record keeps the first step at which each held, and the funnel table counts the trials that got that far,
    so a reader sees where a method's trials stop (ManiSkill's evaluate() dicts, read as a funnel).
    """

    name: str
    reached: Callable[[dict], bool]
    description: str = ""


_KIND_NAMES = {float: "float", int: "int", bool: "bool"}


@dataclass(frozen=True)
class EnvParameter:
    """One keyword parameter of a task's environment that a user may vary (`--env NAME=VALUE`, `run --sweep`).

    An environment class declares them in its `PARAMETERS` tuple, and its __init__ checks each value through the
    declaration (`ContactRichEnv.check_parameter`), so the range a user is told is the one the env enforces.

    kind: float, int or bool. low, high: the accepted range (floats and ints; open ends where low_open /
    high_open); values are always finite. unit, doc: what the number measures, said in errors and listings.
    size: 0 for one value; n > 0 for a sequence of n values, each of `kind` in the range (e.g. a pair of sigmas).
    """

    name: str
    kind: type
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    doc: str = ""
    low_open: bool = False
    high_open: bool = False
    size: int = 0

    def __post_init__(self):
        if self.kind not in _KIND_NAMES:
            raise ValueError(f"EnvParameter {self.name!r}: kind {self.kind!r} is not float, int or bool")
        if not self.low <= self.high or self.size < 0:
            raise ValueError(f"EnvParameter {self.name!r}: expected low <= high and size >= 0")

    def describe(self):
        """What the parameter takes, e.g. "float in [0, 0.1] (m)", "int >= 1 (control steps)"."""
        kind = _KIND_NAMES[self.kind]
        text = f"{self.size} {kind}s" if self.size else kind
        if self.kind is not bool:
            lo = f"{'>' if self.low_open else '>='} {self.low:g}" if self.low > -math.inf else ""
            hi = f"{'<' if self.high_open else '<='} {self.high:g}" if self.high < math.inf else ""
            if lo and hi:
                text += (f"{' each' if self.size else ''} in {'(' if self.low_open else '['}{self.low:g}, "
                         f"{self.high:g}{')' if self.high_open else ']'}")
            elif lo or hi:
                text += f" {lo or hi}"
        return text + (f" ({self.unit})" if self.unit else "")

    def parse(self, value):
        """`value` as the parameter's type (a tuple where size > 0), or a ValueError naming the parameter, the value
        and what it takes. Values as the CLI parses them (JSON) are accepted: an int for a float, a whole number for
        an int, "true" / "false" for a bool; nan, inf and a bool for a number are not."""
        if self.size:
            items = list(value) if isinstance(value, (list, tuple, np.ndarray)) else None
            typed = [self._scalar(v) for v in items] if items is not None and len(items) == self.size else None
            if typed is None or None in typed:
                raise ValueError(self._refusal(value))
            return tuple(typed)
        typed = self._scalar(value)
        if typed is None:
            raise ValueError(self._refusal(value))
        return typed

    def _scalar(self, value):
        """One value as `kind` within the range, or None."""
        if self.kind is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            text = value.lower() if isinstance(value, str) else None
            return {"true": True, "false": False}.get(text)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            return None
        try:
            v = float(value)
        except OverflowError:  # an int beyond every float is outside any finite range
            return None
        if self.kind is int:
            if not v.is_integer():
                return None
            v = int(value) if isinstance(value, numbers.Integral) else int(v)  # big ints stay exact
        ok = (math.isfinite(v) and (v > self.low if self.low_open else v >= self.low)
              and (v < self.high if self.high_open else v <= self.high))
        return v if ok else None

    def _refusal(self, value):
        article = "" if self.size else "an " if self.kind is int else "a "
        return f"{self.name}={value!r}: expected {article}{self.describe()}" + (f"; {self.doc}" if self.doc else "")


def declared_parameters(env_class):
    """{name: EnvParameter} that `env_class` and its bases declare in `PARAMETERS`; a subclass's declaration of a
    name replaces its base's."""
    declared = {}
    for klass in reversed(env_class.__mro__):
        declared.update((p.name, p) for p in klass.__dict__.get("PARAMETERS", ()))
    return declared


@dataclass(frozen=True)
class ValidityCheck:
    """One benchmark-validity check a task declares (`phaforce-bench validity` runs them after the expert).

    run: (spec, seeds) -> {figure label: figure dict}, or its "module:attr" reference (imported when run).
    A figure dict holds at least success_rate; validity.py adds the Wilson interval.
    """

    label: str
    run: object


@dataclass(frozen=True)
class TaskSpec:
    """Everything the benchmark knows about one task, in one place.

    Args:
        name: CLI name (e.g. "usb"); the registry's key (entry-point group `phaforce_bench.tasks`).
        env: the robosuite environment class as a "module:Class" reference (imported when an env is
            made), or the name of a class already registered with robosuite. The class declares in
            `PARAMETERS` (a tuple of EnvParameter) the keyword parameters a user may vary with
            `--env NAME=VALUE` and `run --sweep NAME=...`, with the types and ranges its __init__ checks
            (ContactRichEnv declares horizon and the noise sigmas; a task adds its own); every other keyword is
            refused.
        phases: ordered phases; the phase label is an index into this tuple.
        labeller: (signals, geometry) -> (contact (T,) int, phase (T,) int), from recorded signals only
            (`signals`: dict of per-step arrays wrench (T,6), tcp_pose (T,7), gripper_width (T,1);
            `geometry`: the episode's task geometry dict, as stored in the dataset).
        expert: (env, rng) -> scripted expert with reset(obs), act(obs) -> action (8,), `phase` (name)
            and `done` (bool); a callable or its "module:attr" reference.
        horizon: episode length in control steps.
        env_kwargs: keyword arguments of the environment that define this task variant (any keyword: they are
            the declaration's, not a user's).
        metrics: names of the per-episode metrics `episode_metrics` returns.
        episode_metrics: (evaluations: list of evaluate() dicts, phase labels (T,)) -> {name: value}.
        failure_modes: names of the ways a trial of the task can fail, which `failure_mode` tells apart.
        histograms: name -> bin edges of per-step quantities whose distribution the records keep.
        episode_series: (evaluations, phase labels) -> {name: per-step values} for `histograms`.
        failure_mode: (evaluations, phase labels) -> one of failure_modes for a failed trial, None for a success.
        gym_id: Gymnasium id under the phaforce_bench/ namespace (registered when robosuite_tasks is imported).
        description: one line for tables and docs.
        validity_checks: ValidityChecks beyond the expert's success (force being necessary, ...).
        train_task: the task whose demonstrations a policy for this one trains on ("" = itself; Wipe-OOD
            trains on Wipe-ID's, the paper's protocol).
        version: bump when a change makes old datasets, checkpoints or results incomparable.
        gripper_levels: the gripper command levels (m) the task's expert uses (e.g. open, closed); a policy
            with gripper_command="levels" is trained on and executes only these.
        gripper_held_below: measured gripper width (m) below which the gripper reads as holding the task's
            object (a policy with gripper_obs="binary" sees only that bit); between the widths measured
            holding and open in the demonstrations. 0: not declared.
        gripper_held_above: measured width (m) below which the closed fingers have passed the object and hold
            nothing (a policy with gripper_obs="grasp_window" sees one bit: the width between this and
            gripper_held_below). 0: not declared.
        object_height_dims: indices of object_state holding world-frame heights (e.g. the sponge's z), which
            PolicyConfig.height_jitter shifts with the TCP's.
        funnel: Milestones in execution order (grasped, reached, ... the success condition); each trial's record
            keeps the first step each held at, and `tables` shows how many trials got how far. Adding or changing
            one changes no result, so it is not a version.
    """

    name: str
    env: str
    phases: tuple
    labeller: Callable
    expert: object
    horizon: int
    env_kwargs: dict = field(default_factory=dict)
    metrics: tuple = ()
    episode_metrics: Optional[Callable] = None
    failure_modes: tuple = ()
    failure_mode: Optional[Callable] = None
    histograms: dict = field(default_factory=dict)
    episode_series: Optional[Callable] = None
    gym_id: str = ""
    description: str = ""
    validity_checks: tuple = ()
    train_task: str = ""
    version: str = "1"
    gripper_levels: tuple = ()
    gripper_held_below: float = 0.0
    gripper_held_above: float = 0.0
    object_height_dims: tuple = ()
    funnel: tuple = ()

    @property
    def env_name(self):
        """The robosuite environment name (the class name)."""
        return self.env.rpartition(":")[2]

    @property
    def demo_task(self):
        """The task whose demonstrations train a policy for this one."""
        return self.train_task or self.name

    def make_expert(self, env, rng):
        """The task's scripted expert for `env`, drawing its noise from `rng`."""
        from phaforce_bench.lib.refs import resolve

        return resolve(self.expert)(env, rng)

    def signature(self) -> dict:
        """What a trained policy depends on: name, version, phase names and corrective subspaces."""
        return {"name": self.name, "version": self.version, "phases": list(self.phase_names),
                "subspaces": [list(p.subspace) for p in self.phases]}

    def check_policy_task(self, trained):
        """Refuse to run a policy trained for task signature `trained` (a dict) on this task unless the
        phases and subspaces agree (a phase-routed policy would route by another task's phases)."""
        mine = self.signature()
        if trained["phases"] != mine["phases"] or trained["subspaces"] != mine["subspaces"]:
            raise ValueError(
                f"the policy was trained for task {trained['name']!r} (phases {trained['phases']}), which does not "
                f"match task {self.name!r} (phases {mine['phases']}): evaluate it on a task with the same phases")

    @property
    def phase_names(self):
        return tuple(p.name for p in self.phases)

    @property
    def num_phases(self):  # K
        return len(self.phases)

    def phase_index(self, name):
        try:
            return self.phase_names.index(name)
        except ValueError:
            raise ValueError(f"task {self.name!r} has no phase {name!r}; its phases are {self.phase_names}") from None

    def subspace_masks(self) -> np.ndarray:
        """(K, 6): row k is m_k, the diagonal of B_k."""
        return np.stack([p.mask for p in self.phases])

    def teacher_targets(self, wrench) -> np.ndarray:
        """(K, 6): row k is delta_xi*_{t,k} for this wrench (zeros where a phase has no teacher)."""
        return np.stack([p.teacher(wrench) if p.teacher else np.zeros(6) for p in self.phases])

    def mixed_teacher(self, wrench, phase_belief, contact_prob) -> np.ndarray:
        """delta_xi*_t = p_t^c sum_k p_t^(k) delta_xi*_{t,k}  (paper Eq. fast_teacher_mix), (6,)."""
        belief = np.asarray(phase_belief, dtype=np.float64)
        return float(contact_prob) * belief @ self.teacher_targets(wrench)

    def route(self, channel_residual, phase_belief, contact_prob) -> np.ndarray:
        """delta_xi_t = p_t^c (sum_k p_t^(k) B_k) c_t  (paper Eq. fast_delta_xi), (6,)."""
        belief = np.asarray(phase_belief, dtype=np.float64)
        return float(contact_prob) * (belief @ self.subspace_masks()) * np.asarray(channel_residual)

    @property
    def env_class(self):
        """The task's robosuite environment class (importing its module registers it with robosuite)."""
        if ":" in self.env:
            from phaforce_bench.lib.refs import resolve

            return resolve(self.env)
        import robosuite

        try:
            return robosuite.environments.REGISTERED_ENVS[self.env]
        except KeyError:
            raise ValueError(f"task {self.name!r}: no robosuite environment is registered as {self.env!r}") from None

    def env_parameters(self):
        """The names of the parameters the task's environment class declares (`PARAMETERS`, merged over its
        bases), sorted: what `--env NAME=VALUE` and `run --sweep NAME=...` may set."""
        return sorted(declared_parameters(self.env_class))

    def env_parameter(self, name):
        """The EnvParameter `name` of the task's environment, or a ValueError listing the ones it declares."""
        declared = declared_parameters(self.env_class)
        if name not in declared:
            raise ValueError(self._undeclared([name], declared))
        return declared[name]

    def _undeclared(self, names, declared, option="--env"):
        cls = self.env_name
        quoted = ", ".join(map(repr, names))
        if not declared:
            return (f"task {self.name!r} (environment {cls}) has no parameter {quoted}: its environment declares "
                    f"none, so it takes no {option} keys (declare PARAMETERS on {cls} to vary them)")
        takes = "; ".join(f"{n}: {p.describe()}" for n, p in sorted(declared.items()))
        return f"task {self.name!r} (environment {cls}) has no parameter {quoted}; it takes: {takes}"

    def check_env_overrides(self, overrides, option="--env"):
        """`overrides` ({name: value}, e.g. from --env) checked against the declared parameters, before any work:
        the dict of typed values (EnvParameter.parse), or a ValueError that names `option` (the command-line option
        they came from), the key, the value and what was expected (for an undeclared key: every parameter the task
        takes, with its range)."""
        declared = declared_parameters(self.env_class)
        unknown = [k for k in overrides if k not in declared]
        if unknown:
            given = " ".join(f"{k}={overrides[k]!r}" for k in unknown)
            raise ValueError(f"{option} {given}: {self._undeclared(unknown, declared, option)}")
        typed = {}
        for key, value in overrides.items():
            try:
                typed[key] = declared[key].parse(value)
            except ValueError as e:
                raise ValueError(f"{option} {e}") from None
        return typed

    def make_env(self, obs_mode="state", **overrides):
        """The task's robosuite environment (Rizon 4s, its env_kwargs, its horizon) in `obs_mode`."""
        import robosuite

        if ":" in self.env:
            from phaforce_bench.lib.refs import resolve

            resolve(self.env)  # importing the class registers it with robosuite
        kwargs = {"robots": "Rizon4s", "obs_mode": obs_mode, "horizon": self.horizon, **self.env_kwargs}
        kwargs.update(overrides)
        return robosuite.make(self.env_name, **kwargs)

    def one_hot(self, phase) -> np.ndarray:
        """Phase belief that is certain of `phase` (name or index): (K,)."""
        k = self.phase_index(phase) if isinstance(phase, str) else int(phase)
        out = np.zeros(self.num_phases)
        out[k] = 1.0
        return out
