"""Evaluation protocol v3: a trial succeeds when the task's success condition has held for 0.5 s (12 control steps at
f_c = 24 Hz), and the episode ends there; a momentary success does not count; --no-early-stop runs to the horizon
and counts the end state (the protocol before v3), the hold's step recorded either way."""

import numpy as np
import pytest

from phaforce_bench.core.rollout import rollout
from phaforce_bench.lib.constants import CONTROL_FREQ, SUCCESS_HOLD_S, SUCCESS_HOLD_STEPS
from phaforce_bench.core.registry import get_task

SPEC = get_task("table-press")


class ScriptedSuccessEnv:
    """An environment whose success condition follows `pattern` (one bool per step), nothing else simulated."""

    class _Sim:
        def get_state(self):
            return np.zeros(3)

    def __init__(self, pattern):
        self.pattern, self.t, self.sim = list(pattern), 0, self._Sim()

    def _obs(self):
        return {"wrench": np.zeros(6), "tcp_pose": np.r_[np.zeros(3), 0, 0, 0, 1.0], "gripper_width": np.zeros(1),
                "object_state": np.zeros(3)}

    def reset(self, seed=None):
        self.t = 0
        return self._obs()

    def task_geometry(self):
        return {}

    def object_state(self):
        return np.zeros(3)

    def step(self, action):
        success = self.pattern[self.t]
        self.t += 1
        done = self.t >= len(self.pattern)
        return self._obs(), 0.0, done, {"evaluate": {"success": success}, "termination_reason": "horizon" if done else None}


class Idle:
    phase, done = "approach", False

    def reset(self, obs):
        pass

    def act(self, obs):
        return np.zeros(8)


def run(pattern, **kwargs):
    return rollout(ScriptedSuccessEnv(pattern), SPEC, Idle, seed=0, record_images=False, max_steps=len(pattern),
                   **kwargs)


def test_the_hold_is_half_a_second_of_control_steps():
    assert SUCCESS_HOLD_S == 0.5 and SUCCESS_HOLD_STEPS == 12 == SUCCESS_HOLD_S * CONTROL_FREQ


def test_an_episode_ends_once_success_has_held_for_the_hold_and_that_is_its_success():
    pattern = [False] * 5 + [True] * 5 + [False] * 5 + [True] * 40
    ep = run(pattern, success_hold=12, stop_on_success=True)
    assert ep.success and ep.termination_reason == "success"
    assert ep.success_step == 15 + 11 and ep.length == 27  # the 12th step of the second, long enough hold


def test_a_momentary_success_does_not_count_even_at_the_horizon():
    touch = [False] * 20 + [True] * 11 + [False] * 20 + [True] * 5  # seated twice, never for 12 steps
    ep = run(touch, success_hold=12, stop_on_success=True)
    assert not ep.success and ep.success_step is None and ep.length == len(touch)
    assert ep.termination_reason == "horizon" and ep.evaluations[-1]["success"]  # seated at the end, not held


def test_without_the_early_stop_the_episode_runs_on_and_counts_its_end_state():
    held_then_lost = [False] * 5 + [True] * 30 + [False] * 10
    ep = run(held_then_lost, success_hold=12, stop_on_success=False)
    assert ep.length == len(held_then_lost) and ep.success_step == 16  # recorded all the same
    assert not ep.success  # the state at the end: the count before v3
    assert run([False] * 5 + [True] * 3, success_hold=12).success  # ... and a momentary end state counted then


def test_an_expert_rollout_counts_no_holds_and_stops_by_itself():
    ep = run([True] * 30)  # the defaults: the scripted experts' (datasets do not change under v3)
    assert ep.length == 30 and ep.success and ep.success_step is None
    with pytest.raises(ValueError, match="success_hold"):
        run([True], stop_on_success=True)


def test_an_evaluation_records_the_protocol_and_each_trials_hold(tmp_path):
    import json

    from phaforce_bench.app.evaluate import evaluate
    from tests.test_evaluate import HoverPolicy

    rows = {}
    for early_stop in (True, False):
        path = tmp_path / f"e_{early_stop}.jsonl"
        summary = evaluate(HoverPolicy(), SPEC, trials=1, seed=3, jsonl=path, log=lambda *a: None,
                           early_stop=early_stop)
        rows[early_stop] = json.loads(path.read_text())
        assert summary["successes_at_end"] == 0
    for early_stop, row in rows.items():
        assert row["run"]["protocol"] == {"success_hold_steps": 12, "early_stop": early_stop}
        assert row["success_step"] is None and row["success_at_end"] is False
    assert rows[True]["run"]["run_id"] != rows[False]["run"]["run_id"]  # never resumed one from the other


def test_the_gymnasium_env_terminates_at_held_success_not_at_a_touch():
    from robosuite_tasks.gym_env import ContactRichGymEnv

    class Inner:
        def __init__(self, pattern):
            self.pattern, self.t = pattern, 0

        def step(self, action):
            self.t += 1
            return {}, 0.0, False, {"evaluate": {"success": self.pattern[self.t - 1], "unstable": False}}

    gym_env = ContactRichGymEnv.__new__(ContactRichGymEnv)
    gym_env.env, gym_env._held = Inner([True] * 11 + [False] + [True] * 12), 0
    action = np.r_[np.zeros(3), 0, 0, 0, 1.0, 0.0]
    ends = [gym_env.step(action)[2] for _ in range(24)]
    assert ends == [False] * 23 + [True]


def test_the_headroom_rule_is_twice_the_median_and_1_3_times_the_longest_in_whole_seconds():
    from phaforce_bench.core.figures import headroom_horizon

    assert headroom_horizon([100, 200, 300]) == 408  # max(2 x 200, 1.3 x 300) = 400 steps -> 17 s
    assert headroom_horizon([100, 110, 400]) == 528  # 1.3 x 400 = 520 -> 22 s
    assert headroom_horizon([240, 240]) == 480  # exactly 20 s stays 20 s


def test_each_tasks_horizon_has_the_headroom_over_its_experts_committed_demonstrations():
    """results/tasks/horizons.json (`phaforce-bench diag horizons --seeds 0-79`, the run profiles' demonstration
    seeds) holds each expert's episode lengths; the declared horizon is what they were measured at, with the rule's
    headroom."""
    import json
    from pathlib import Path

    record = json.loads((Path(__file__).resolve().parents[1] / "results" / "tasks" / "horizons.json").read_text())
    assert set(record["results"]) == {"charger", "usb", "drawer", "wipe-id", "wipe-ood"}
    for name, r in record["results"].items():
        spec = get_task(name)
        demos = [n for n in r["lengths"] if n <= spec.horizon]
        assert r["horizon"] == spec.horizon and len(demos) >= 0.95 * r["episodes"], name
        assert spec.horizon >= 2 * np.median(demos) and spec.horizon >= 1.3 * max(demos), name
