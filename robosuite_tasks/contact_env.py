"""ContactRichEnv: the table-top scene every phaforce-bench task subclasses.

A Flexiv Rizon 4s with a Grav-like gripper and a flange F/T sensor stands at a table. The action
a_t in R^8 is an absolute TCP target (position 3 + unit quaternion xyzw 4) plus the gripper width
(1, metres), sent at f_c = 24 Hz and tracked by a Cartesian impedance controller at every physics
substep (1/480 s), with the target interpolated across the substeps. Observations: the three
cameras (`wrist`, `left`, `right`), the TCP-frame external wrench and its last H_w = 36 samples,
TCP pose and gripper width.

Subclasses follow robosuite's order: `__init__` knobs, `_load_model` (call super, then add
objects through `_task_objects()`), `_setup_references`, `_setup_observables`, `_reset_internal`,
`reward`, `_check_success`, and extend `evaluate()`, the one per-step dict that success checks,
labels and metrics read. Task hooks: `_reset_task()` (place objects, set the start pose; runs before
the controller and the F/T history are reset), `_perceived_object_state()` (what a camera-based
pose estimate would give, with this episode's perception error), `task_geometry()` (the true
geometry the labeller reads) and `_physics_substep()` (per-substep task physics, e.g. a detent).

Observation modes. `obs_mode="image"`: the three cameras. `obs_mode="state"`: no cameras; instead
`object_state`, the perceived object poses, with a perception error drawn once per episode
(default sigma 2.5 mm in position, 2 deg in angle, `perception_noise`) and no hidden quantities.
"""

import os
import sys
from collections import OrderedDict

import mujoco
import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.observables import Observable, sensor

from phaforce_bench.lib.checks import check_int, check_number
from phaforce_bench.lib.constants import ACTION_DIM, CONTROL_FREQ, DEFAULT_CAMERAS, GRIPPER_WIDTH_RANGE, OBS_MODES
from phaforce_bench.lib.geometry import validate_quat
from phaforce_bench.lib.spec import EnvParameter, declared_parameters
from robosuite_tasks.cameras import (
    CAMERA_MJCF_NAMES,
    apply_fast_render_settings,
    camera_sizes,
    look_at_quat,
    validate_camera_names,
)
from robosuite_tasks.controller import DEFAULT_STIFFNESS, CartesianImpedanceController, ImpedanceGains
from robosuite_tasks.rizon4s import FLANGE_REACH, RIZON4S_HOME_QPOS, TCP_OFFSET
from robosuite_tasks.wrench import H_W, FlangeWrenchSensor

PHYSICS_TIMESTEP = 1.0 / 480.0  # divides 1/24 s exactly: 20 substeps per control step
SUPPORTED_ROBOTS = ("Rizon4s",)
WORKSPACE_RADIUS = 2.0  # m from the robot base: a target beyond is a unit error, not a pose
ACTION_QUAT_TOL = 1e-2  # |norm - 1| of an action quaternion that parse_action normalises rather than refuses
# The action space's position box: the arm's reach around the base, from a press depth under the
# table top up. Its corners (< 1.7 m from the base) lie inside WORKSPACE_RADIUS: parse_action
# accepts every sample of it.
ARM_REACH = FLANGE_REACH + TCP_OFFSET  # m, base to TCP
TABLE_PRESS_DEPTH = 0.1  # m below the table top: a compliant press targets a point under the surface
# Per-episode perception error of the state observation: (position m, angle rad), one sigma.
DEFAULT_PERCEPTION_NOISE = (0.0025, np.deg2rad(2.0))
RENDERERS = ("mjviewer", "mujoco")  # robosuite's on-screen viewers: MuJoCo's passive viewer, OpenCV window
# robosuite arguments this scene fixes: the values accepted, and why no other one is.
FIXED_ROBOSUITE_ARGS = {
    "gripper_types": (("default", "GravGripper"), "the Rizon 4s carries its Grav-like gripper"),
    "initialization_noise": ((None,), "each task sets the start pose in _reset_task, drawn from self.rng"),
    "lite_physics": ((True,), "the impedance law runs between mj_step1 and mj_step2 at every substep"),
    "hard_reset": ((False,), "the scene is built once; reset re-places the objects in it"),
    "camera_depths": ((False,), "the cameras give RGB images only"),
    "camera_segmentations": ((None,), "the cameras give RGB images only"),
}

TABLE_FULL_SIZE = (0.8, 0.8, 0.05)
TABLE_TOP_Z = 0.8
TABLE_FRICTION = (1.0, 5e-3, 1e-4)
# External cameras: front corners of the table, looking at the workspace centre.
EXTERNAL_CAMERA_POSES = {
    "left": ((0.85, 0.6, 1.4), (0.05, 0.0, 0.9)),
    "right": ((0.85, -0.6, 1.4), (0.05, 0.0, 0.9)),
}
EXTERNAL_CAMERA_FOVY = 50


def check_seed(seed):
    """`seed` as None or a non-negative int (numpy ints too); a ValueError naming `seed` otherwise."""
    return None if seed is None else check_int("seed", seed, lo=0)


def touches_all(d, geom, others):
    """Whether every geom of `others` has a contact with `geom` in MjData `d`."""
    n = d.ncon
    if n == 0:
        return False
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    on = (g1 == geom) | (g2 == geom)
    partners = set((g1[on] + g2[on] - geom).tolist())  # the other geom of each contact with `geom`
    return all(int(g) in partners for g in others)


class ContactRichEnv(ManipulationEnv):
    """Rizon 4s at a table: the base scene and control stack of every contact-rich task.

    The base scene has no objects and never succeeds; it is directly usable (`robosuite.make(
    "ContactRichEnv", robots="Rizon4s")`) for controller and sensor checks.

    Args:
        robots: must be "Rizon4s".
        obs_mode: "image" (cameras) or "state" (perceived object state, no cameras by default).
        camera_names: subset of ("wrist", "left", "right"), a str or a list; default: all three in image
            mode, none in state mode.
        camera_size: image height = width in pixels (default 84), or (height, width).
        stiffness: Cartesian stiffness in the TCP frame, [N/m]*3 + [N*m/rad]*3.
        damping_ratio: zeta of the impedance law.
        wrench_noise_std: (force N, torque N*m) white noise of each F/T sample.
        render_quality: "fast" (no shadows, reflections, multisampling) or "default".
        perception_noise: (position m, angle rad) sigma of the per-episode perception error.
        horizon: episode length in control steps.
        ignore_done: never end the episode at the horizon (a simulation instability still ends it).
        seed: None or a non-negative int, the seed of the env's numpy Generator (`self.rng`);
            `reset(seed=...)` reseeds it.

    robosuite's standard arguments, so `robosuite.make(name, robots="Rizon4s", has_renderer=False,
    has_offscreen_renderer=False, use_camera_obs=False)` builds every task. A value this scene cannot
    honour is a ValueError that says why, never a silent change:
        use_camera_obs: False: no camera observables (in either obs_mode; camera_names must then be
            empty). True: the cameras of camera_names, default all three (in state mode too).
            None (default): as obs_mode and camera_names say.
        camera_heights, camera_widths: an int or one int per camera, as in robosuite. Each defaults
            to camera_size; given together with camera_size they must agree.
        has_offscreen_renderer: default: on exactly when there are cameras. False with cameras is
            an error (robosuite would fail later, deep in its sensor checks).
        has_renderer: robosuite's on-screen viewer (`renderer`, default "mjviewer": MuJoCo's
            passive viewer, synced every step; "mujoco": robosuite's OpenCV window, drawn by
            `env.render()`). Needs a display: without one (DISPLAY unset) it is a RuntimeError that
            names DISPLAY and MUJOCO_GL (offscreen images need neither).
        render_camera: the viewer's camera: None (free camera), a public camera name or an MJCF
            camera of the scene (e.g. robosuite's "frontview").
        control_freq: only f_c = 24 Hz (the policies, the wrench history and phase timings assume it).
        reward_shaping: only False. The reward is the sparse success indicator (1.0 on the steps
            where the task's success condition holds, else 0.0); no shaped reward is defined.
        gripper_types, initialization_noise, lite_physics, hard_reset, camera_depths,
            camera_segmentations: fixed by the scene (FIXED_ROBOSUITE_ARGS); only their fixed
            value is accepted. controller_configs is refused: see stiffness and damping_ratio.
        Other robosuite arguments (render_collision_mesh, render_gpu_device_id, ...) pass through.

    PARAMETERS: the keyword parameters a user may vary (`--env NAME=VALUE`, `run --sweep`), with the types and
    ranges __init__ checks them against (`check_parameter`); a subclass adds its own. The protocol's and
    robosuite's plumbing (obs_mode, cameras, renderers, seed, ...) is set by the commands, not declared.
    """

    # Public camera name -> MJCF camera name, for a caller that renders a camera itself (`phaforce-bench perf`).
    CAMERA_MJCF_NAMES = CAMERA_MJCF_NAMES

    PARAMETERS = (
        EnvParameter("horizon", int, low=1, unit="control steps", doc="episode length"),
        EnvParameter("perception_noise", float, low=0.0, size=2, unit="position m, angle rad",
                     doc="sigma of the per-episode perception error of the state observation"),
        EnvParameter("wrench_noise_std", float, low=0.0, size=2, unit="force N, torque N*m",
                     doc="sigma of the white noise of each F/T sample"),
    )

    # Seconds of physics run at reset with the arm holding its start pose, so contacts set up by
    # `_reset_task` (e.g. a grasped tool) carry their load before the F/T history starts.
    settle_time = 0.0

    def __init__(
        self,
        robots="Rizon4s",
        obs_mode="image",
        camera_names=None,
        camera_size=None,
        stiffness=DEFAULT_STIFFNESS,
        damping_ratio=1.0,
        wrench_noise_std=(0.05, 0.002),
        render_quality="fast",
        perception_noise=DEFAULT_PERCEPTION_NOISE,
        horizon=480,
        ignore_done=False,
        has_renderer=False,
        has_offscreen_renderer=None,
        render_camera=None,
        seed=None,
        use_camera_obs=None,
        camera_heights=None,
        camera_widths=None,
        renderer="mjviewer",
        control_freq=CONTROL_FREQ,
        reward_shaping=False,
        **kwargs,
    ):
        names = [robots] if isinstance(robots, str) else list(robots)
        if len(names) != 1 or names[0] not in SUPPORTED_ROBOTS:
            raise ValueError(f"robots={robots!r}: phaforce-bench tasks support exactly one of {SUPPORTED_ROBOTS}")
        if kwargs.get("controller_configs") is not None:
            raise ValueError(
                "controller_configs is not used: ContactRichEnv tracks absolute TCP targets with its own "
                "Cartesian impedance controller; set stiffness=(kx, ky, kz, krx, kry, krz) and damping_ratio instead"
            )
        self._check_fixed_robosuite_args(kwargs)
        if render_quality not in ("fast", "default"):
            raise ValueError(f"render_quality={render_quality!r}: expected 'fast' or 'default'")
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode={obs_mode!r}: expected one of {OBS_MODES}")
        if check_number("control_freq", control_freq, unit="Hz") != CONTROL_FREQ:
            raise ValueError(
                f"control_freq={control_freq!r}: the benchmark runs at f_c = {CONTROL_FREQ} Hz (policies, the "
                f"wrench history and phase timings assume it); leave control_freq unset or pass {CONTROL_FREQ}"
            )
        if reward_shaping:
            raise ValueError(
                f"reward_shaping={reward_shaping!r}: the reward of phaforce-bench tasks is the sparse success "
                "indicator (1.0 when the task succeeds, else 0.0); no shaped reward is defined for them"
            )
        seed = check_seed(seed)
        horizon = self.check_parameter("horizon", horizon)
        self.obs_mode = obs_mode
        self.public_camera_names = self._resolve_cameras(obs_mode, camera_names, use_camera_obs)
        self.perception_noise = np.array(self.check_parameter("perception_noise", perception_noise))
        self.camera_sizes = camera_sizes(self.public_camera_names, camera_size, camera_heights, camera_widths)
        sizes = set(self.camera_sizes.values())
        self.camera_size = sizes.pop() if len(sizes) == 1 else None  # (height, width) that every camera shares
        self.gains = ImpedanceGains(stiffness=tuple(stiffness), damping_ratio=damping_ratio)
        self.wrench_noise_std = self.check_parameter("wrench_noise_std", wrench_noise_std)
        self.render_quality = render_quality
        self.table_full_size = TABLE_FULL_SIZE
        self.table_offset = np.array((0.0, 0.0, TABLE_TOP_Z))
        self.termination_reason = None
        if has_offscreen_renderer is None:
            has_offscreen_renderer = bool(self.public_camera_names)
        if self.public_camera_names and not has_offscreen_renderer:
            raise ValueError(
                f"has_offscreen_renderer=False, but the cameras {list(self.public_camera_names)} render through it "
                f"(obs_mode={obs_mode!r}, camera_names={camera_names!r}): leave has_offscreen_renderer unset, or ask "
                "for no cameras (use_camera_obs=False, camera_names=() or obs_mode='state')"
            )
        render_camera = self._resolve_viewer(has_renderer, renderer, render_camera)
        super().__init__(
            robots=names,
            gripper_types="default",
            initialization_noise=None,
            use_camera_obs=False,  # our own camera observables: fixed names, correct orientation
            has_renderer=has_renderer,
            has_offscreen_renderer=has_offscreen_renderer,
            render_camera=render_camera,
            renderer=renderer,
            control_freq=CONTROL_FREQ,
            lite_physics=True,
            horizon=horizon,
            ignore_done=ignore_done,
            hard_reset=False,
            camera_names=[],
            seed=seed,
            **kwargs,
        )
        self.use_camera_obs = bool(self.public_camera_names)  # robosuite's flag, true to what the env observes

    @classmethod
    def check_parameter(cls, name, value):
        """`value` of the declared parameter `name` as its type, or a ValueError saying what it takes: the one
        check of __init__ and of `--env` (TaskSpec.check_env_overrides)."""
        return declared_parameters(cls)[name].parse(value)

    @staticmethod
    def _check_fixed_robosuite_args(kwargs):
        for name, (accepted, why) in FIXED_ROBOSUITE_ARGS.items():
            if name not in kwargs:
                continue
            value = kwargs.pop(name)
            values = value if isinstance(value, (list, tuple)) else [value]
            if not all(any(v is a or (type(v) is type(a) and v == a) for a in accepted) for v in values):
                raise ValueError(f"{name}={value!r}: ContactRichEnv accepts only {' or '.join(map(repr, accepted))} "
                                 f"({why})")

    @staticmethod
    def _resolve_cameras(obs_mode, camera_names, use_camera_obs):
        """The public camera names from obs_mode, camera_names and robosuite's use_camera_obs."""
        if use_camera_obs is None:
            if camera_names is None:
                camera_names = DEFAULT_CAMERAS if obs_mode == "image" else ()
            return validate_camera_names(camera_names)
        if not isinstance(use_camera_obs, (bool, np.bool_)):
            raise ValueError(f"use_camera_obs={use_camera_obs!r}: expected True, False or None")
        if not use_camera_obs:
            if camera_names is not None and validate_camera_names(camera_names):
                raise ValueError(f"use_camera_obs=False contradicts camera_names={camera_names!r}: "
                                 "drop one of them (use_camera_obs=False means no cameras)")
            return ()
        cameras = validate_camera_names(DEFAULT_CAMERAS if camera_names is None else camera_names)
        if not cameras:
            raise ValueError(f"use_camera_obs=True needs at least one camera; camera_names={camera_names!r}")
        return cameras

    @staticmethod
    def _resolve_viewer(has_renderer, renderer, render_camera):
        """robosuite's on-screen viewer settings, checked before the scene is built; the MJCF camera names."""
        if renderer not in RENDERERS:
            raise ValueError(f"renderer={renderer!r}: expected one of {RENDERERS} (robosuite's viewers)")
        if render_camera is not None:
            cams = [render_camera] if isinstance(render_camera, str) else list(render_camera)
            render_camera = [CAMERA_MJCF_NAMES.get(c, c) for c in cams]
            if renderer == "mjviewer" and len(render_camera) != 1:
                raise ValueError(f"render_camera={cams!r}: renderer='mjviewer' shows one camera (or None: free camera)")
        if has_renderer and sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError(
                f"has_renderer=True opens robosuite's on-screen viewer (renderer={renderer!r}), which needs a display, "
                "but DISPLAY (and WAYLAND_DISPLAY) is unset: this is a headless machine. Use has_renderer=False; "
                f"images still come from the offscreen renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}; egl or "
                "osmesa work headless): camera observations, or ContactRichGymEnv(render_mode='rgb_array')"
            )
        return render_camera

    def initialize_renderer(self):
        if self.render_camera is not None:
            known = [self.sim.model.camera_id2name(i) for i in range(self.sim.model.ncam)]
            unknown = [c for c in self.render_camera if c not in known]
            if unknown:
                raise ValueError(f"render_camera: unknown camera(s) {unknown}: expected None (free camera), one of "
                                 f"{list(CAMERA_MJCF_NAMES)} or an MJCF camera of the scene {known}")
        super().initialize_renderer()

    # ------------------------------------------------------------------ model
    def _task_objects(self):
        """MujocoObjects a task adds to the scene (none in the base scene)."""
        return []

    def _load_model(self):
        super()._load_model()
        robot_model = self.robots[0].robot_model
        robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](self.table_full_size[0]))
        arena = TableArena(
            table_full_size=self.table_full_size, table_friction=TABLE_FRICTION, table_offset=self.table_offset
        )
        arena.set_origin([0, 0, 0])
        for name, (pos, target) in EXTERNAL_CAMERA_POSES.items():
            arena.set_camera(name, pos, look_at_quat(pos, target), camera_attribs={"fovy": str(EXTERNAL_CAMERA_FOVY)})
        self.model = ManipulationTask(
            mujoco_arena=arena, mujoco_robots=[robot_model], mujoco_objects=self._task_objects()
        )
        option = self.model.root.find("option")
        option.set("timestep", repr(PHYSICS_TIMESTEP))
        option.set("integrator", "implicitfast")  # joint damping integrated implicitly: stable at 480 Hz
        if self.render_quality == "fast":
            visual = self.model.root.find("visual")
            quality = visual.find("quality")
            if quality is None:
                quality = visual.makeelement("quality", {})
                visual.append(quality)
            quality.set("offsamples", "0")  # no multisampling in the offscreen buffer

    def initialize_time(self, control_freq):
        super().initialize_time(control_freq)
        self.model_timestep = PHYSICS_TIMESTEP
        # 1/24 s over 1/480 s is 20 up to rounding: never let a float floor make it 19.
        self.n_substeps = int(round(self.control_timestep / self.model_timestep))

    # ------------------------------------------------------------- references
    def _setup_references(self):
        super()._setup_references()
        m, d = self.sim.model._model, self.sim.data._data
        robot = self.robots[0]
        gripper = robot.gripper["right"]
        self.tcp_site_id = self.sim.model.site_name2id(gripper.important_sites["grip_site"])
        self.ft_site_id = self.sim.model.site_name2id(gripper.naming_prefix + "ft_frame")
        self.gripper_body_id = m.site_bodyid[self.ft_site_id]
        force_id = self.sim.model.sensor_name2id(gripper.naming_prefix + "force_ee")
        torque_id = self.sim.model.sensor_name2id(gripper.naming_prefix + "torque_ee")
        self.arm_qpos_idx = np.array(robot._ref_arm_joint_pos_indexes)
        self.arm_qvel_idx = np.array(robot._ref_arm_joint_vel_indexes)
        self.arm_actuator_idx = np.array(robot._ref_arm_joint_actuator_indexes)
        self.gripper_actuator_id = robot._ref_joint_gripper_actuator_indexes["right"][0]
        self.finger_qpos_idx = np.array(robot._ref_gripper_joint_pos_indexes["right"])
        self.controller = CartesianImpedanceController(
            m, d, self.tcp_site_id, self.arm_qpos_idx, self.arm_qvel_idx, self.arm_actuator_idx,
            RIZON4S_HOME_QPOS, self.gains,
        )
        self.wrench_sensor = FlangeWrenchSensor(
            m, d, m.sensor_adr[force_id], m.sensor_adr[torque_id], self.ft_site_id, self.tcp_site_id,
            self.gripper_body_id, history=H_W, noise_std=self.wrench_noise_std, rng=self.rng,
        )
        # The fixed base hangs off the world body, so its model position is its world position. (Not
        # body_xpos: robosuite runs this again at every reset, on data zeroed by sim.reset().)
        base_id = self.sim.model.body_name2id(robot.robot_model.root_body)
        assert m.body_parentid[base_id] == 0, "the robot base must be a child of the world body"
        self.robot_base_pos = m.body_pos[base_id].copy()

    # ------------------------------------------------------------ observables
    def _setup_observables(self):
        observables = super()._setup_observables()

        @sensor(modality="force")
        def wrench(obs_cache):
            return self.wrench_sensor.last.copy()  # (6,) F, tau at the TCP, TCP frame

        @sensor(modality="force_hist")  # own modality: robosuite concatenates each modality's arrays
        def wrench_hist(obs_cache):
            return self.wrench_sensor.wrench_hist  # (H_w, 6), oldest first

        @sensor(modality="proprio")
        def tcp_pose(obs_cache):
            pos, quat = self.controller.tcp_pose()
            return np.concatenate((pos, quat))  # (7,) position + quaternion xyzw, world frame

        @sensor(modality="proprio")
        def gripper_width(obs_cache):
            return np.array([self.gripper_width()])  # (1,) metres

        sensors = [wrench, wrench_hist, tcp_pose, gripper_width]
        if self.obs_mode == "state":

            @sensor(modality="object")
            def object_state(obs_cache):
                return self.object_state()  # perceived object poses, this episode's perception error

            sensors.append(object_state)
        for cam in self.public_camera_names:
            sensors.append(self._camera_sensor(cam))
        for s in sensors:
            observables[s.__name__] = Observable(name=s.__name__, sensor=s, sampling_rate=self.control_freq)
        return observables

    def _camera_sensor(self, cam):
        mjcf_name = CAMERA_MJCF_NAMES[cam]
        height, width = self.camera_sizes[cam]

        @sensor(modality="image")
        def camera(obs_cache):
            # MuJoCo reads pixels bottom row first; flip so row 0 is the top of the image.
            return self.sim.render(camera_name=mjcf_name, width=width, height=height)[::-1]

        camera.__name__ = f"{cam}_image"
        return camera

    def _get_observations(self, force_update=False):
        obs = super()._get_observations(force_update=force_update)
        obs["gripper_width"] = np.atleast_1d(obs["gripper_width"])  # robosuite squeezes 1-element arrays
        return obs

    # ----------------------------------------------------------------- reset
    def reset(self, seed=None):
        """Reset the episode; with `seed`, the episode (and everything drawn from `self.rng`) is reproducible.

        `seed`: None (continue the current generator) or a non-negative int (numpy ints too).
        """
        seed = check_seed(seed)
        if seed is not None:
            self.seed = seed
            self.rng = np.random.default_rng(self.seed)
        return super().reset()

    def _reset_internal(self):
        super()._reset_internal()
        if self.has_offscreen_renderer and self.render_quality == "fast":
            apply_fast_render_settings(self.sim._render_context_offscreen)
        self.termination_reason = None
        self._warning_counts = self._instability_warnings()
        self.wrench_sensor.rng = self.rng
        self.wrench_sensor.set_payload(0.0)
        self.sim.data.ctrl[self.gripper_actuator_id] = self.gripper_width() / 2.0
        self.sim.forward()
        self._reset_task()
        self.sim.forward()
        if self.settle_time > 0:
            self._settle(self.settle_time)
        self.controller.reset()
        # Start from the static reading: the holding torques applied, as on a robot already at rest.
        self.controller.apply(0)
        self.sim.forward()
        self.wrench_sensor.reset()

    # ------------------------------------------------------------------ step
    def workspace_box(self):
        """(low (3,), high (3,)) world-frame box of TCP targets: ARM_REACH around the base, from
        TABLE_PRESS_DEPTH under the table top up to ARM_REACH above the base. Inside WORKSPACE_RADIUS."""
        low = self.robot_base_pos - ARM_REACH
        high = self.robot_base_pos + ARM_REACH
        low[2] = self.table_offset[2] - TABLE_PRESS_DEPTH
        return low, high

    @property
    def action_spec(self):
        """(low, high) of a_t: the workspace box, quaternion components in [-1, 1], the gripper width range.

        Every action inside it that has a unit quaternion is accepted by `parse_action` (which itself
        accepts any target within WORKSPACE_RADIUS of the base).
        """
        box_low, box_high = self.workspace_box()
        low = np.concatenate((box_low, np.full(4, -1.0), [GRIPPER_WIDTH_RANGE[0]]))
        high = np.concatenate((box_high, np.full(4, 1.0), [GRIPPER_WIDTH_RANGE[1]]))
        return low, high

    @property
    def action_dim(self):
        return ACTION_DIM

    def parse_action(self, action):
        """Validate a_t: (target position (3,), unit quaternion xyzw (4,), width). Clear errors on bad input.

        A slightly non-unit quaternion (|norm - 1| <= ACTION_QUAT_TOL) is normalised; anything else is an error.
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (ACTION_DIM,):
            raise ValueError(
                f"action has shape {a.shape}: expected ({ACTION_DIM},) = position (3) + quaternion xyzw (4) + width (1)"
            )
        pos = a[:3]
        if not np.all(np.isfinite(pos)):
            raise ValueError(f"action position {pos}: expected finite values (metres, world frame)")
        if np.linalg.norm(pos - self.robot_base_pos) > WORKSPACE_RADIUS:
            raise ValueError(
                f"action position {pos}: more than {WORKSPACE_RADIUS} m from the robot base at "
                f"{np.round(self.robot_base_pos, 3)} (positions are in metres, world frame)"
            )
        quat = validate_quat(a[3:7], name="action quaternion (xyzw)", tol=ACTION_QUAT_TOL)
        width = a[7]
        lo, hi = GRIPPER_WIDTH_RANGE
        if not (np.isfinite(width) and lo - 1e-9 <= width <= hi + 1e-9):
            raise ValueError(f"action gripper width {width}: expected a value in [{lo}, {hi}] m")
        return pos, quat, float(np.clip(width, lo, hi))

    def step(self, action):
        """Run one control period (1/f_c): n_substeps physics steps with the impedance law at each."""
        if self.done:
            raise ValueError("executing action in terminated episode")
        pos, quat, width = self.parse_action(action)
        self.timestep += 1
        self.controller.set_target(pos, quat, self.n_substeps)
        self.sim.data.ctrl[self.gripper_actuator_id] = width / 2.0
        m, d = self.sim.model._model, self.sim.data._data
        for i in range(self.n_substeps):
            mujoco.mj_step1(m, d)
            self.controller.apply(i)
            mujoco.mj_step2(m, d)
            self.wrench_sensor.accumulate()
            self._physics_substep()
        mujoco.mj_forward(m, d)  # observations see the post-step state, not the last substep's start
        self.wrench_sensor.sample()
        self.cur_time += self.control_timestep
        self._check_instability()
        self._update_observables(force=True)
        reward, done, info = self._post_action(action)
        if self.has_renderer:
            self._update_viewer()
        return self._get_observations(), reward, done, info

    def _update_viewer(self):
        # robosuite's step syncs its on-screen viewer (and relaunches mjviewer, which reset closes);
        # this step replaces robosuite's, so it does the same.
        if self.viewer is None and self.renderer == "mjviewer":
            self.initialize_renderer()
        if self.viewer is not None and self.renderer != "mujoco":
            self.viewer.update()

    def _post_action(self, action):
        reward, done, info = super()._post_action(action)
        if self.termination_reason is not None:
            self.done = done = True
        info["evaluate"] = self.evaluate()
        info["termination_reason"] = self.termination_reason or ("horizon" if done else None)
        return reward, done, info

    # --------------------------------------------------------- instability
    @staticmethod
    def _warning_kinds():
        w = mujoco.mjtWarning
        return (w.mjWARN_BADQACC, w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_CONTACTFULL, w.mjWARN_CNSTRFULL)

    def _instability_warnings(self):
        # One index into MjData's warning counters (a list comprehension over the kinds cost ~15 us a step).
        return self.sim.data._data.warning.number[[int(k) for k in self._warning_kinds()]]

    def _check_instability(self):
        """End the episode with a recorded reason (not a crash) on NaN state or a MuJoCo instability warning."""
        d = self.sim.data._data
        counts = self._instability_warnings()
        new = counts > self._warning_counts
        self._warning_counts = counts
        if new.any():
            kinds = [mujoco.mjtWarning(k).name for k, n in zip(self._warning_kinds(), new) if n]
            self.termination_reason = f"sim_instability: MuJoCo warning {', '.join(kinds)} at t={self.cur_time:.3f}s"
        elif not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
                  and np.isfinite(self.wrench_sensor.last).all()):
            self.termination_reason = f"sim_instability: non-finite state at t={self.cur_time:.3f}s"

    def _settle(self, seconds):
        m, d = self.sim.model._model, self.sim.data._data
        self.controller.reset()
        for _ in range(int(round(seconds / self.model_timestep))):
            mujoco.mj_step1(m, d)
            self.controller.apply(0)
            mujoco.mj_step2(m, d)
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------ task hooks
    def _reset_task(self):
        """Place objects and set the start configuration (draw randomness from `self.rng`)."""

    def _physics_substep(self):
        """Task physics evaluated after every physics substep (none in the base scene)."""

    def _perceived_object_state(self):
        """OrderedDict name -> array of what pose estimation would give this episode (none here)."""
        return OrderedDict()

    def task_geometry(self):
        """The episode's true task geometry (dict of floats / lists) read by the labeller and stored with demos."""
        return {"table_top_z": float(self.table_offset[2])}

    def perception_error(self, n_pos=3, n_ang=1):
        """One draw of the perception error: (position error (n_pos,), angle error (n_ang,))."""
        return (self.rng.normal(0.0, self.perception_noise[0], n_pos),
                self.rng.normal(0.0, self.perception_noise[1], n_ang))

    def perceived_state(self):
        """The perceived object state as a dict (what experts and the state observation use)."""
        return self._perceived_object_state()

    def _unobserved_state_keys(self):
        """Keys of the perceived state that the expert may use but the `object_state` observation leaves out
        (what a camera estimates too coarsely to give a policy; none in the base scene)."""
        return ()

    def object_state(self):
        """The perceived object state flattened to one vector (the `object_state` observation)."""
        hidden = self._unobserved_state_keys()
        parts = [np.atleast_1d(np.asarray(v, dtype=np.float64)).ravel()
                 for k, v in self._perceived_object_state().items() if k not in hidden]
        return np.concatenate(parts) if parts else np.zeros(0)

    def set_arm_to_tcp_pose(self, pos, quat, iterations=200, tol=1e-5):
        """Put the arm (kinematically, at rest) where the TCP is at (pos, quat xyzw); damped least squares IK.

        Raises ValueError if the pose is not reached (out of reach or past a joint limit).
        """
        m, d = self.sim.model._model, self.sim.data._data
        target = np.asarray(quat, dtype=np.float64)[[3, 0, 1, 2]]
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        lo, hi = m.jnt_range[self.robots[0]._ref_arm_joint_indexes].T
        cur, err = np.empty(4), np.zeros(6)
        for _ in range(iterations):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)  # mj_jacSite reads the com-based quantities: refresh them too
            mujoco.mju_mat2Quat(cur, d.site_xmat[self.tcp_site_id])
            err[:3] = np.asarray(pos) - d.site_xpos[self.tcp_site_id]
            rot_err = np.zeros(3)
            mujoco.mju_subQuat(rot_err, target, cur)  # TCP frame
            err[3:] = d.site_xmat[self.tcp_site_id].reshape(3, 3) @ rot_err
            if np.linalg.norm(err) < tol:
                break
            mujoco.mj_jacSite(m, d, jacp, jacr, self.tcp_site_id)
            jac = np.vstack((jacp[:, self.arm_qvel_idx], jacr[:, self.arm_qvel_idx]))
            dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err)
            d.qpos[self.arm_qpos_idx] = np.clip(d.qpos[self.arm_qpos_idx] + dq, lo, hi)
        else:
            raise ValueError(f"TCP pose {np.round(pos, 4)}, {np.round(quat, 4)} is not reachable (residual {np.linalg.norm(err):.2e})")
        d.qvel[self.arm_qvel_idx] = 0.0
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------- task API
    def gripper_width(self):
        """Finger opening in metres (sum of the two finger travels)."""
        return float(np.sum(self.sim.data._data.qpos[self.finger_qpos_idx]))  # raw MjData: no wrapper lookup

    def tcp_pose(self):
        """Current TCP (position (3,), quaternion xyzw (4,)) in the world frame."""
        return self.controller.tcp_pose()

    def reward(self, action=None):
        return float(self._check_success())

    def _check_success(self):
        return False

    def evaluate(self):
        """Named per-step quantities; tasks extend this dict. Every consumer reads success from here."""
        return self._evaluation(self._check_success())

    def _evaluation(self, success, quantities=()):
        """The evaluate() dict: success, unstable, then a task's `quantities` (a mapping), in their order. A task
        that computes its quantities for its success test passes both, so evaluate() computes them once."""
        out = OrderedDict(success=bool(success), unstable=self.termination_reason is not None)
        out.update(quantities)
        return out
