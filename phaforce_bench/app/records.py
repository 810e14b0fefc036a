"""What an evaluation writes: its run record, its progress file while the trials run, and its two result files.

    record = run_record(policy, spec, executor_config, checkpoint, meta, env_overrides)
    records = TrialRecords(jsonl, record, log)    # jsonl None: nothing is written
    rows = records.resume(seed, trials)           # an interrupted evaluation's finished trials (--resume)
    records.start(rows); records.add(row) ...     # .<name>.partial: one line per finished trial
    records.finish(rows, summary, header)         # <name>.jsonl and <name>.summary.json, then the progress goes

Records say what they are: the summary and every trial line carry the run record (method, profile, tasks,
checkpoint and its SHA-256, config hash, code version, obs mode, executor settings), so tables are built from
records, never from file names. Both result files are written at the end, each by write-then-rename, with the same
`run_id`; a killed or failed evaluation leaves the previous results whole and its progress file to resume from.
"""

import dataclasses
import hashlib
import json
import os
import time
from pathlib import Path

from phaforce_bench.core.executor import EXECUTOR_VERSION
from phaforce_bench.lib.constants import SUCCESS_HOLD_STEPS
from phaforce_bench.lib.io import atomic_write_json, atomic_write_text
from phaforce_bench.lib.version import code_version
from phaforce_bench.reporting.summary import RecordError, summary_path, summary_record, trial_row


def file_sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_hash(config):
    """SHA-256 (first 16 hex digits) of the training recipe, the config's canonical JSON less its seed: trainings that
    differ only in their seed are one recipe's training seeds (one leaderboard row, pooled in the tables)."""
    recipe = {k: v for k, v in config.recipe_dict().items() if k != "seed"}
    text = json.dumps(recipe, sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_record(policy, spec, executor_config, checkpoint=None, meta=None, env_overrides=None, early_stop=True):
    """What an evaluation is: the method, profile, tasks, checkpoint, config, code and executor settings, the
    protocol (how long success must hold, whether the episode ends there) and the environment parameters changed
    from the task's (a sweep's point)."""
    meta = meta or {}
    trained = policy.task.signature() if policy.task is not None else {}
    record = {
        "method": policy.name,
        "profile": meta.get("profile"),
        "task": spec.name,
        "task_version": spec.version,
        "train_task": meta.get("train_task") or trained.get("name") or spec.demo_task,
        "checkpoint": str(checkpoint) if checkpoint else None,
        "checkpoint_sha256": file_sha256(checkpoint) if checkpoint else None,
        "config_hash": config_hash(policy.config),
        "train_seed": policy.config.seed,  # the training seed: the tables pool a cell's seeds
        "code_version": code_version(),
        "obs_mode": policy.config.obs_mode,
        "executor": dataclasses.asdict(executor_config),
        "executor_version": EXECUTOR_VERSION,
        "inference_steps": sorted({head.inference_steps for head in policy.diffusion_heads()}),  # DDIM steps
        "protocol": {"success_hold_steps": SUCCESS_HOLD_STEPS, "early_stop": bool(early_stop)},
    }
    if env_overrides:
        record["env_overrides"] = dict(env_overrides)
    # The run's identity (what an interrupted evaluation must share to be resumed) is everything but the code
    # version: recorded, not keyed, as in the runner; a commit between two sessions would otherwise restart a
    # half-done evaluation. Each trial line keeps the record, code version included, it was run under.
    identity = {k: v for k, v in record.items() if k != "code_version"}
    record["run_id"] = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:12]
    return record


def progress_path(jsonl):
    """.<name>.jsonl.partial beside <name>.jsonl: the finished trials of an evaluation under way."""
    jsonl = Path(jsonl)
    return jsonl.with_name(f".{jsonl.name}.partial")


def _is_json(line):
    try:
        json.loads(line)
    except json.JSONDecodeError:
        return False
    return True


class TrialRecords:
    """The files of one evaluation of the run `record`: `jsonl` (None: write nothing), its summary and progress."""

    def __init__(self, jsonl, record, log=print):
        self.out = Path(jsonl) if jsonl else None
        self.partial = progress_path(self.out) if self.out else None
        self.record = record
        self.log = log

    def resume(self, seed, trials):
        """The leading trials of the progress file that this evaluation would produce: same run record (run_id),
        trial i with seed + i. A torn last line (a kill mid-write) ends the list; a file holding a line that is not
        a trial is set aside (renamed .<name>.partial.malformed-<time>, with a warning) and the work redone."""
        if not self.partial or not self.partial.exists():
            return []
        try:
            lines = self.partial.read_text().splitlines()
        except (OSError, UnicodeDecodeError) as e:
            return self._set_aside(f"not readable ({e})")
        rows = []
        for i, line in enumerate(lines[:trials]):
            if i == len(lines) - 1 and not _is_json(line):
                break  # the torn last line of a killed evaluation: the trial is run again
            try:
                row = trial_row(self.partial, i + 1, line)
            except RecordError as e:
                return self._set_aside(str(e).removeprefix(f"{self.partial}: "))
            if (row.get("run", {}).get("run_id") != self.record["run_id"] or row.get("trial") != i
                    or row["seed"] != seed + i):
                if not rows:
                    self.log(f"{self.partial}: the progress of another evaluation (run, seeds): starting over")
                break
            rows.append(row)
        if rows:
            self.log(f"resuming after {len(rows)} finished trials of {self.partial}")
        return rows

    def _set_aside(self, why):
        """Rename the progress file out of the way (kept for a look, never read again) and start over."""
        aside = self.partial.with_name(f"{self.partial.name}.malformed-{time.strftime('%Y%m%d-%H%M%S')}")
        os.replace(self.partial, aside)
        self.log(f"warning: {self.partial}: {why}; set aside as {aside.name}, the evaluation starts over")
        return []

    def start(self, rows):
        """A progress file holding `rows` (the resumed trials; none for a fresh start)."""
        if self.partial:
            self.partial.parent.mkdir(parents=True, exist_ok=True)
            self.partial.write_text("".join(json.dumps(r) + "\n" for r in rows))

    def add(self, row):
        """One finished trial: progress a reader can follow; the results file is written only at the end."""
        if self.partial:
            with self.partial.open("a") as f:
                f.write(json.dumps(row) + "\n")

    def finish(self, rows, summary, header=None):
        """The trials file and the summary (with `header`), each by write-then-rename; then the progress goes."""
        if not self.out:
            return
        atomic_write_text(self.out, "".join(json.dumps(r) + "\n" for r in rows))
        atomic_write_json(summary_path(self.out), summary_record(summary, self.record, header))
        os.unlink(self.partial)
