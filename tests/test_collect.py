"""`collect`: robomimic-layout demos with labels, resumable, crash-safe, with clear errors on bad files."""

import json
from dataclasses import replace

import h5py
import numpy as np
import pytest

import phaforce_bench.app.collect as collect_mod
from phaforce_bench.app.collect import collect
from phaforce_bench.core.dataset import DatasetError, load_demo, read_metadata, validate_dataset, wrench_history
from phaforce_bench.core.rollout import rollout_expert
from phaforce_bench.core.registry import get_task, register_task
from phaforce_tiny_task.expert import TablePressExpert
from tests import reach_task  # noqa: F401  (registers table-reach at run time)

TASK = "table-press"


def quiet(*args, **kwargs):
    pass


def run_collect(out, episodes, **kwargs):
    kwargs.setdefault("progress", False)
    return collect(TASK, episodes, out, log=quiet, **kwargs)


def test_collect_writes_the_robomimic_layout_with_labels(tmp_path):
    out = tmp_path / "tp.hdf5"
    summary = run_collect(out, 2)
    assert summary["kept"] == 2 and summary["success_rate"] == 1.0
    meta = validate_dataset(out, get_task(TASK))
    assert meta["task"] == TASK and meta["obs_mode"] == "state"
    assert meta["env_args"]["env_name"] == "TablePress"
    assert meta["phases"] == ["approach", "press", "done"]
    assert "+" in meta["code_version"]
    with h5py.File(out) as f:
        demo = f["data/demo_1"]
        assert demo.attrs["seed"] == 1 and demo.attrs["success"]
        n = demo.attrs["num_samples"]
        for key, shape in [("actions", (n, 8)), ("obs/wrench", (n, 6)), ("obs/tcp_pose", (n, 7)),
                           ("obs/gripper_width", (n, 1)), ("obs/object_state", (n, 3)), ("labels/contact", (n,)),
                           ("labels/phase", (n,)), ("rewards", (n,)), ("dones", (n,)), ("evaluate/success", (n,))]:
            assert demo[key].shape == shape, key
        assert set(np.unique(demo["labels/phase"][()])) == {0, 1, 2}
        assert json.loads(demo.attrs["geometry"])["table_top_z"] == 0.8
        assert f["data"].attrs["total"] == sum(f["data"][k].attrs["num_samples"] for k in f["data"])


def test_episode_i_uses_seed_s_plus_i(tmp_path):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 2, seed=40)
    with h5py.File(out) as f:
        assert [f[f"data/demo_{i}"].attrs["seed"] for i in range(2)] == [40, 41]


def test_rerunning_adds_only_the_missing_episodes(tmp_path, monkeypatch):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 2)
    with h5py.File(out) as f:
        first = f["data/demo_0/actions"][()]
    ran = []
    original = collect_mod._run_episode
    monkeypatch.setattr(collect_mod, "_run_episode", lambda job: ran.append(job[0]) or original(job))
    run_collect(out, 3)
    assert ran == [2]
    run_collect(out, 3)
    assert ran == [2]  # nothing left to do
    with h5py.File(out) as f:
        assert sorted(f["data"].keys()) == ["demo_0", "demo_1", "demo_2"]
        np.testing.assert_array_equal(f["data/demo_0/actions"][()], first)


def test_a_killed_run_leaves_a_readable_file_of_whole_episodes_and_resumes(tmp_path, monkeypatch):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 1)
    original = collect_mod._run_episode

    def dies_on_third(job):
        if job[0] == 2:
            raise KeyboardInterrupt  # the run is killed while episode 2 is running
        return original(job)

    monkeypatch.setattr(collect_mod, "_run_episode", dies_on_third)
    with pytest.raises(KeyboardInterrupt):
        run_collect(out, 4)
    validate_dataset(out)  # readable, whole episodes only
    with h5py.File(out) as f:
        kept = sorted(f["data"].keys())
    assert kept in (["demo_0"], ["demo_0", "demo_1"])
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))
    monkeypatch.setattr(collect_mod, "_run_episode", original)
    run_collect(out, 4)
    with h5py.File(out) as f:
        assert sorted(f["data"].keys()) == ["demo_0", "demo_1", "demo_2", "demo_3"]


def test_spawned_workers_produce_the_same_episodes(tmp_path):
    # table-reach is registered at run time (tests/reach_task.py): spawned workers find it by importing its module.
    collect("table-reach", 2, tmp_path / "a.hdf5", workers=2, imports=["tests.reach_task"], log=quiet, progress=False)
    collect("table-reach", 2, tmp_path / "b.hdf5", workers=1, log=quiet, progress=False)
    with h5py.File(tmp_path / "a.hdf5") as a, h5py.File(tmp_path / "b.hdf5") as b:
        for k in ("demo_0", "demo_1"):
            np.testing.assert_array_equal(a[f"data/{k}/actions"][()], b[f"data/{k}/actions"][()])


def test_a_simulation_instability_is_a_recorded_failure_not_a_crash(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning log (MUJOCO_LOG.TXT) to the cwd
    class UnstableExpert(TablePressExpert):
        def _act(self, obs):
            if self.t == 5:
                self.env.sim.data.qvel[:] = np.nan  # the state blows up mid-episode
            return super()._act(obs)

    register_task(replace(get_task(TASK), name="table-press-unstable", expert=UnstableExpert))
    summary = collect("table-press-unstable", 1, tmp_path / "u.hdf5", keep_failures=True, log=quiet, progress=False)
    assert summary["successes"] == 0
    assert summary["failures"][0].startswith("sim_instability")
    with h5py.File(tmp_path / "u.hdf5") as f:
        assert f["data/demo_0"].attrs["termination_reason"].startswith("sim_instability")


def test_the_recorded_wrench_reproduces_the_envs_wrench_history():
    spec = get_task(TASK)
    env = spec.make_env("state")
    obs = env.reset(seed=3)
    expert = spec.make_expert(env, np.random.default_rng(0))
    expert.reset(obs)
    wrenches, hists = [], []
    for _ in range(50):
        wrenches.append(obs["wrench"])
        hists.append(obs["wrench_hist"])
        obs, *_ = env.step(expert.act(obs))
    np.testing.assert_allclose(wrench_history(np.array(wrenches)), np.array(hists))


def test_labels_come_from_recorded_signals_and_agree_with_the_expert():
    spec = get_task(TASK)
    episode = rollout_expert(spec.make_env("state"), spec, seed=11)
    contact, phase = spec.labeller(episode.signals, episode.geometry)
    assert len(contact) == len(phase) == episode.length
    assert np.mean(phase == episode.expert_phase) > 0.9


# ------------------------------------------------------------------ bad input
def test_an_unknown_task_is_rejected_with_the_known_names(tmp_path):
    with pytest.raises(ValueError, match=r"unknown task 'nope'.*table-press"):
        collect("nope", 1, tmp_path / "x.hdf5", log=quiet, progress=False)


def test_a_corrupt_existing_file_is_named_and_left_untouched(tmp_path):
    out = tmp_path / "tp.hdf5"
    out.write_bytes(b"not an hdf5 file")
    with pytest.raises(DatasetError, match="tp.hdf5.*not a readable HDF5"):
        run_collect(out, 1)
    assert out.read_bytes() == b"not an hdf5 file"


def test_a_truncated_file_is_named(tmp_path):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 1)
    data = out.read_bytes()
    out.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="tp.hdf5"):
        validate_dataset(out)


def test_a_dataset_of_another_task_or_seed_is_refused(tmp_path):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 1)
    with pytest.raises(DatasetError, match="seed"):
        run_collect(out, 1, seed=5)
    spec = get_task(TASK)
    other = replace(spec, name="other")
    with pytest.raises(DatasetError, match="task 'table-press', expected 'other'"):
        validate_dataset(out, other)


def test_a_missing_key_is_named_with_file_demo_and_key(tmp_path):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 1)
    with h5py.File(out, "a") as f:
        del f["data/demo_0/obs/wrench"]
    with pytest.raises(DatasetError, match=r"tp.hdf5: demo 'demo_0' is missing key 'obs/wrench'"):
        validate_dataset(out)


def test_a_nan_in_a_recorded_signal_is_named(tmp_path):
    out = tmp_path / "tp.hdf5"
    run_collect(out, 1)
    with h5py.File(out, "a") as f:
        f["data/demo_0/obs/tcp_pose"][7, 2] = np.nan
    with pytest.raises(DatasetError, match=r"demo 'demo_0' key 'obs/tcp_pose' has a non-finite value at index \(7, 2\)"):
        validate_dataset(out)
    with h5py.File(out) as f:
        with pytest.raises(DatasetError, match="non-finite"):
            load_demo(f, out, "demo_0")
    assert read_metadata(out)["task"] == TASK
