"""The training dataset: label windows, padding, env-identical features, demo splits and bad input."""

import json

import h5py
import numpy as np
import pytest
import torch

from phaforce_bench.core.data import SequenceDataset, obs_from_history, proprio_from_env, split_demos
from phaforce_bench.core.dataset import DatasetError, write_episode
from phaforce_bench.lib.geometry import action10_to_action8, quat_normalize, quat_to_mat, quat_to_rot6d
from phaforce_bench.core.rollout import rollout
from phaforce_bench.core.registry import get_task

TASK = "table-press"
CAMS = ("wrist", "left", "right")

# Hand-computed label windows for one 10-step demo (K_f = 2, delta = 3).
CONTACT = [0, 0, 0, 0, 0, 1, 0, 0, 0, 1]
PHASE = [0, 0, 0, 1, 1, 1, 1, 2, 2, 2]
CONTACT_TARGET = [0, 0, 0, 1, 1, 0, 0, 1, 1, 1]  # OR of contact[t+1], contact[t+2], clamped to step 9
PHASE_TARGET = [1, 1, 1, 1, 2, 2, 2, 2, 2, 2]  # phase[min(t + 3, 9)]


def write_dataset(path, demos, task=TASK, obs_mode="state"):
    """A dataset by hand in dataset.py's layout; demos: list of dicts of per-step arrays (missing ones are random)."""
    rng = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs.update(task=task, obs_mode=obs_mode, total=sum(len(d["labels/phase"]) for d in demos),
                          env_args=json.dumps({"env_name": "TablePress", "type": 1, "env_kwargs": {}}),
                          phases=json.dumps(["approach", "press", "done"]))
        for i, demo in enumerate(demos):
            n = len(demo["labels/phase"])
            quat = quat_normalize(rng.normal(size=(n, 4)))
            arrays = {
                "actions": np.concatenate([rng.normal(size=(n, 3)), quat_normalize(rng.normal(size=(n, 4))),
                                           rng.uniform(0, 0.08, (n, 1))], 1),
                "obs/wrench": rng.normal(size=(n, 6)),
                "obs/tcp_pose": np.concatenate([rng.normal(size=(n, 3)), quat], 1),
                "obs/gripper_width": rng.uniform(0, 0.08, (n, 1)),
                "obs/object_state": rng.normal(size=(n, 3)),
                "labels/contact": np.zeros(n, np.uint8),
                **({f"obs/{c}_image": rng.integers(0, 256, (n, 8, 6, 3), dtype=np.uint8) for c in CAMS}
                   if obs_mode == "image" else {}),
                **demo,
            }
            group = data.create_group(f"demo_{i}")
            group.attrs["num_samples"] = n
            for key, value in arrays.items():
                group.create_dataset(key, data=np.asarray(value))
    return path


def labelled(n, **arrays):
    return {"labels/phase": np.zeros(n, np.int64), "labels/contact": np.zeros(n, np.uint8), **arrays}


@pytest.fixture(scope="module")
def two_demo_file(tmp_path_factory):
    demo0 = labelled(10, **{"labels/contact": np.array(CONTACT, np.uint8), "labels/phase": np.array(PHASE)})
    return write_dataset(tmp_path_factory.mktemp("data") / "two.hdf5", [demo0, labelled(6)])


@pytest.fixture(scope="module")
def image_file(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("data") / "image.hdf5", [labelled(5), labelled(4)], obs_mode="image")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One table-press expert episode written by dataset.write_episode, plus the env's own obs at every step."""
    spec = get_task(TASK)
    env = spec.make_env("state")
    seen = []

    class Recorder:  # the expert, keeping a copy of each observation it acts on
        def __init__(self):
            self.expert = spec.make_expert(env, np.random.default_rng(1))

        def __getattr__(self, name):
            return getattr(self.expert, name)

        def reset(self, obs):
            self.expert.reset(obs)

        def act(self, obs):
            seen.append({k: np.array(v) for k, v in obs.items()})
            return self.expert.act(obs)

    episode = rollout(env, spec, Recorder, seed=3, record_images=False)
    env.close()
    path = tmp_path_factory.mktemp("data") / "press.hdf5"
    with h5py.File(path, "w") as f:
        f.create_group("data").attrs.update(task=TASK, obs_mode="state", total=episode.length)
        write_episode(f["data"].create_group("demo_0"), episode, spec.labeller(episode.signals, episode.geometry), 1.0)
    return path, episode, seen


# ---------------------------------------------------------------------------------- label windows
def test_contact_target_is_the_or_over_the_next_kf_steps_and_phase_target_is_phase_at_t_plus_delta(two_demo_file):
    ds = SequenceDataset(two_demo_file, contact_future_window=2, phase_offset=3, demos=["demo_0"])
    items = [ds[i] for i in range(len(ds))]
    assert [int(x["contact"]) for x in items] == CONTACT
    assert [int(x["phase"]) for x in items] == PHASE
    assert [float(x["contact_target"]) for x in items] == CONTACT_TARGET
    assert [int(x["phase_target"]) for x in items] == PHASE_TARGET
    assert items[0]["contact_target"].dtype == torch.float32 and items[0]["phase_target"].dtype == torch.int64


# ---------------------------------------------------------------------------------------- padding
def test_observations_repeat_frame_0_before_the_episode_start_of_each_demo(two_demo_file):
    ds = SequenceDataset(two_demo_file, n_obs_steps=3)
    with h5py.File(two_demo_file) as f:
        state1 = f["data/demo_1/obs/object_state"][()].astype(np.float32)
    first_of_demo1 = int(np.flatnonzero(ds.index[:, 0] == 1)[0])
    for t, frames in ((0, [0, 0, 0]), (1, [0, 0, 1]), (4, [2, 3, 4])):
        np.testing.assert_array_equal(ds[first_of_demo1 + t]["obs"]["object_state"].numpy(), state1[frames])


def test_actions_repeat_the_last_one_past_the_episode_end_and_are_marked_as_pad(two_demo_file):
    ds = SequenceDataset(two_demo_file, horizon=4, demos=["demo_1"])
    with h5py.File(two_demo_file) as f:
        wrench = f["data/demo_1/obs/wrench"][()].astype(np.float32)
    item = ds[4]  # t = 4 of 6 steps: a_4, a_5, then a_5 twice
    np.testing.assert_array_equal(item["action"].numpy(), ds.stats()["action"][[4, 5, 5, 5]])
    np.testing.assert_array_equal(item["action_is_pad"].numpy(), [False, False, True, True])
    np.testing.assert_array_equal(item["wrench_future"].numpy(), wrench[[4, 5, 5, 5]])
    assert not ds[2]["action_is_pad"].any()


# ------------------------------------------------------------------ features identical to the env's
def test_wrench_hist_equals_the_envs_wrench_hist_observation(recorded):
    path, episode, seen = recorded
    ds = SequenceDataset(path, task=TASK, n_obs_steps=2)
    assert len(ds) == len(seen) == episode.length
    assert np.ptp(episode.signals["wrench"][:, 2]) > 5.0  # the press makes the history non-trivial
    for t in range(len(ds)):
        frames = [seen[max(t - 1, 0)]["wrench_hist"], seen[t]["wrench_hist"]]  # frames t-1, t
        np.testing.assert_array_equal(ds[t]["obs"]["wrench_hist"].numpy(), np.stack(frames).astype(np.float32))


def test_obs_from_history_gives_exactly_the_datasets_obs_for_the_same_steps(recorded):
    path, _, seen = recorded
    ds = SequenceDataset(path, n_obs_steps=3)
    for t in (0, 1, 2, 10, len(ds) - 1):  # 0 and 1: fewer frames than n_obs at the episode start
        obs = obs_from_history(seen[: t + 1], "state", n_obs_steps=3)
        item = ds[t]["obs"]
        assert obs.keys() == item.keys()
        for key in obs:
            assert obs[key].dtype == item[key].numpy().dtype
            np.testing.assert_array_equal(obs[key], item[key].numpy(), err_msg=f"{key} at t={t}")


def test_obs_from_history_in_image_mode_matches_the_dataset(image_file):
    ds = SequenceDataset(image_file, obs_mode="image", n_obs_steps=2, demos=["demo_1"])
    with h5py.File(image_file) as f:
        g = f["data/demo_1"]
        wrench_hist = ds[0]["obs"]["wrench_hist"][0].numpy()  # frame 0's history
        hist = [{"wrench_hist": wrench_hist, "tcp_pose": g["obs/tcp_pose"][0],
                 "gripper_width": g["obs/gripper_width"][0],
                 **{f"{c}_image": g[f"obs/{c}_image"][0] for c in CAMS}}]
    obs, item = obs_from_history(hist, "image", CAMS, 2), ds[0]["obs"]
    assert sorted(obs) == sorted(item) == sorted(["wrench_hist", "proprio"] + [f"{c}_image" for c in CAMS])
    for key in obs:
        np.testing.assert_array_equal(obs[key], item[key].numpy(), err_msg=key)
    assert obs["wrist_image"].dtype == np.uint8 and ds.shapes()["wrist_image"] == (8, 6, 3)


def test_obs_from_history_names_the_missing_key_and_the_mode(recorded):
    _, _, seen = recorded
    with pytest.raises(ValueError, match=r"'wrist_image'.*'image'"):
        obs_from_history(seen[:2], "image", CAMS, 2)
    with pytest.raises(ValueError, match=r"'object_state'.*'state'"):
        obs_from_history([{k: v for k, v in seen[0].items() if k != "object_state"}], "state", n_obs_steps=2)


def test_proprio_is_position_rot6d_width(recorded):
    _, _, seen = recorded
    s = proprio_from_env(seen[0]["tcp_pose"], seen[0]["gripper_width"])
    assert s.shape == (10,) and s.dtype == np.float32
    np.testing.assert_allclose(s, np.r_[seen[0]["tcp_pose"][:3], quat_to_rot6d(seen[0]["tcp_pose"][3:]),
                                        seen[0]["gripper_width"]], atol=1e-7)


def test_actions_in_the_10d_space_round_trip_to_the_executed_8d_actions(recorded):
    path, episode, _ = recorded
    ds = SequenceDataset(path, horizon=16)
    a8 = action10_to_action8(ds[0]["action"].numpy())  # a_0..a_15
    np.testing.assert_allclose(a8[:, :3], episode.actions[:16, :3], atol=1e-6)
    np.testing.assert_allclose(a8[:, 7], episode.actions[:16, 7], atol=1e-7)
    np.testing.assert_allclose(quat_to_mat(a8[:, 3:7]), quat_to_mat(episode.actions[:16, 3:7]), atol=1e-6)  # q ~ -q


# ------------------------------------------------------------------------- shapes, stats, loader
def test_shapes_and_stats_cover_every_step_of_the_selected_demos(two_demo_file):
    ds = SequenceDataset(two_demo_file, wrench_window=5, demos=["demo_1", "demo_0"])
    assert len(ds) == 16 and ds.demos == ("demo_1", "demo_0") and ds.task.name == TASK and ds.obs_mode == "state"
    assert ds.shapes() == {"wrench_hist": (5, 6), "proprio": (10,), "object_state": (3,)}
    assert {k: v.shape for k, v in ds.stats().items()} == {
        "action": (16, 10), "proprio": (16, 10), "wrench": (16, 6), "object_state": (16, 3)}
    assert ds.metadata["task"] == TASK
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4)))
    assert batch["obs"]["wrench_hist"].shape == (4, 2, 5, 6) and batch["action"].shape == (4, 16, 10)
    assert batch["contact_target"].shape == (4,)


# --------------------------------------------------------------------------------------- splits
def test_split_demos_is_deterministic_disjoint_and_leaves_none_empty(tmp_path):
    path = write_dataset(tmp_path / "ten.hdf5", [labelled(3) for _ in range(10)])
    train, val = split_demos(path, 0.2, seed=0)
    assert (train, val) == split_demos(path, 0.2, seed=0)
    assert len(val) == 2 and not set(train) & set(val) and sorted(train + val) == sorted(f"demo_{i}" for i in range(10))
    two = write_dataset(tmp_path / "two.hdf5", [labelled(3), labelled(3)])
    assert sorted(map(len, split_demos(two, 0.1))) == [1, 1]


# ------------------------------------------------------------------------------------ bad input
def test_a_dataset_of_another_task_is_refused(two_demo_file):
    with pytest.raises(DatasetError, match=r"two\.hdf5.*'table-press'.*'usb'"):
        SequenceDataset(two_demo_file, task="usb")


def test_image_mode_on_a_state_dataset_names_the_missing_key_and_the_mode(two_demo_file):
    with pytest.raises(DatasetError, match=r"two\.hdf5.*'demo_0'.*'obs/wrist_image'.*'image'"):
        SequenceDataset(two_demo_file, obs_mode="image")


def test_non_finite_values_are_refused_naming_demo_and_key(tmp_path):
    wrench = np.zeros((4, 6))
    wrench[2, 1] = np.nan
    path = write_dataset(tmp_path / "nan.hdf5", [labelled(4), labelled(4, **{"obs/wrench": wrench})])
    with pytest.raises(DatasetError, match=r"nan\.hdf5.*'demo_1'.*'obs/wrench'"):
        SequenceDataset(path)
    state = np.zeros((4, 3))
    state[0, 0] = np.inf
    path = write_dataset(tmp_path / "inf.hdf5", [labelled(4, **{"obs/object_state": state})])
    with pytest.raises(DatasetError, match=r"inf\.hdf5.*'demo_0'.*'obs/object_state'"):
        SequenceDataset(path)


def test_an_unknown_demo_name_is_refused(two_demo_file):
    with pytest.raises(DatasetError, match=r"two\.hdf5.*demo_7"):
        SequenceDataset(two_demo_file, demos=["demo_0", "demo_7"])


def test_the_same_training_command_trains_the_same_network_whatever_the_global_rng(two_demo_file, tmp_path):
    """torch seeds its default generator randomly at start-up: the initial weights must come from config.seed."""
    import torch

    from phaforce_bench.app.train import train_method

    weights = []
    for run, noise in enumerate((1, 2)):
        torch.manual_seed(noise)  # a different process, or other work before training
        policy, _ = train_method("dp", two_demo_file, tmp_path / f"run{run}", profile="smoke",
                                 overrides={"train_steps": 2, "batch_size": 4}, progress=False, log=lambda *a: None)
        weights.append(policy.state_dict())
    for key, value in weights[0].items():
        assert torch.equal(value, weights[1][key]), key


# ------------------------------------------------------------------------- the gripper in s_t and a_t
def test_without_the_gripper_in_proprio_the_planner_sees_position_and_rot6d_only(recorded):
    path, _, seen = recorded
    s = proprio_from_env(seen[0]["tcp_pose"], seen[0]["gripper_width"], gripper_obs="none")
    np.testing.assert_array_equal(s, proprio_from_env(seen[0]["tcp_pose"], seen[0]["gripper_width"])[:9])
    ds = SequenceDataset(path, n_obs_steps=2, gripper_obs="none")
    assert ds.shapes()["proprio"] == (9,)
    for t in (0, 5):  # deployment builds the same 9-D proprio
        obs = obs_from_history(seen[: t + 1], "state", n_obs_steps=2, gripper_obs="none")
        np.testing.assert_array_equal(obs["proprio"], ds[t]["obs"]["proprio"].numpy())
    with pytest.raises(ValueError, match="gripper_obs='bits'"):
        proprio_from_env(seen[0]["tcp_pose"], seen[0]["gripper_width"], gripper_obs="bits")


def test_with_gripper_levels_every_width_target_is_one_of_the_declared_levels(two_demo_file):
    from phaforce_bench.core.data import snap_to_levels

    np.testing.assert_array_equal(snap_to_levels([0.08, 0.05, 0.03, 0.0, 0.1], (0.08, 0.0)), [0.08, 0.08, 0.0, 0.0, 0.08])
    plain = SequenceDataset(two_demo_file)
    snapped = SequenceDataset(two_demo_file, gripper_levels=(0.08, 0.0))
    widths = snapped._action[:, -1]
    assert set(np.unique(widths)) <= {np.float32(0.08), np.float32(0.0)}
    np.testing.assert_array_equal(widths, snap_to_levels(plain._action[:, -1], (0.08, 0.0)).astype(np.float32))
    np.testing.assert_array_equal(snapped._action[:, :9], plain._action[:, :9])  # the pose targets are untouched


def test_the_binary_gripper_observation_is_one_bit_holding_at_the_tasks_declared_width(recorded):
    path, _, seen = recorded
    widths = np.array([[0.08], [0.066], [0.064], [0.0495]])
    s = proprio_from_env(np.tile(seen[0]["tcp_pose"], (4, 1)), widths, gripper_obs="binary", held_below=0.065)
    assert s.shape == (4, 10)
    np.testing.assert_array_equal(s[:, 9], [0.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(s[:, :9], proprio_from_env(np.tile(seen[0]["tcp_pose"], (4, 1)), widths, "none"))
    for bad in (None, 0.0):
        with pytest.raises(ValueError, match="gripper_held_below"):
            proprio_from_env(seen[0]["tcp_pose"], seen[0]["gripper_width"], gripper_obs="binary", held_below=bad)
    for name in ("drawer", "wipe-id", "wipe-ood", "charger", "usb"):  # every project task declares its threshold
        assert get_task(name).gripper_held_below > 0, name


def test_the_grasp_window_bit_is_on_only_while_the_fingers_hold_an_object_of_the_tasks_size(recorded):
    # "binary" reads a gripper closed on nothing (1 mm) as holding, which lets a close in mid-air feed itself back;
    # the grasp window's bit goes off again once the fingers close past the object
    path, _, seen = recorded
    widths = np.array([[0.08], [0.064], [0.0495], [0.031], [0.029], [0.001]])
    pose = np.tile(seen[0]["tcp_pose"], (6, 1))
    s = proprio_from_env(pose, widths, gripper_obs="grasp_window", held_below=0.065, held_above=0.03)
    np.testing.assert_array_equal(s[:, 9], [0.0, 1.0, 1.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(proprio_from_env(pose, widths, "binary", held_below=0.065)[:, 9],
                                  [0.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    for bad in (0.0, 0.065, 0.08):
        with pytest.raises(ValueError, match="gripper_held_above"):
            proprio_from_env(pose, widths, gripper_obs="grasp_window", held_below=0.065, held_above=bad)
    wipe = get_task("wipe-id")  # 20 mm under the sponge's 5 cm, the labeller's grasp tolerance
    assert 0 < wipe.gripper_held_above < 0.0495 < wipe.gripper_held_below == get_task("wipe-ood").gripper_held_below
