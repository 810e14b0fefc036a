"""`phaforce-bench leaderboard results/*/`: results folders merged into one ranked table.

One row per method and recipe, ranked by the average success rate over the tasks it was evaluated on (a task
evaluated for several training seeds counts their mean; the row shows how many seeds), ties broken by the mean
wiping score. A recipe is a profile's: a profile's overrides for one task (TASK_PROFILES, e.g. the cpu profile's
longer wiping training) are part of the profile, so a method trained by a profile is one row over every task, its
config hashes (the config less its seed) listed per task where they differ. A record whose config hash is not the
one the profile gives for its task (a training's --set or --steps, or a record of the profile as it was before a
change to it) is a recipe of its own: a row apart, marked "changed" beside its profile. A record of no known
profile or method is keyed by its config hash alone. Each row names its code version(s). Runs are merged only
where they measure the same thing: a task's version (TaskSpec.version) and the executor's version must agree
across every record, or the merge is refused with the folders that differ.
A method registered from outside the package (an entry point or register_method) is a row like any other.
"""

from phaforce_bench.reporting.summary import (RecordError, check_versions, pool_train_seeds, read_summary, seed_rates,
                                              success_percent, train_seed)
from phaforce_bench.reporting.tables import MISSING, TASKS, Table, method_label, summary_files

WIPING_TASKS = ("wipe-id", "wipe-ood")


def _records(folders):
    out = []
    for folder in folders:
        for path in summary_files([folder]):  # a run's folder: its eval/
            out.append((path, *read_summary(path)))
    return out


PROFILE_RECIPE = "profile"  # a row's recipe: the profile's own for every task


def _recipe(run, profile_hash, hashes):
    """PROFILE_RECIPE where the record's config hash is its profile's for its training task, else the hash."""
    config = run.get("config_hash") or "?"
    profile = run.get("profile")
    if profile is None or profile_hash is None:
        return config
    key = (run["method"], profile, run.get("train_task") or run["task"])
    if key not in hashes:
        hashes[key] = profile_hash(*key)
    return PROFILE_RECIPE if hashes[key] == config else config


def _hash_cell(row, tasks):
    """A row's config hash, or its hashes each with the tasks it trained (`tasks` order) where they differ."""
    by_hash = {}
    for task in tasks:
        if task in row["hashes"]:
            by_hash.setdefault(row["hashes"][task], []).append(task)
    if len(by_hash) == 1:
        return next(iter(by_hash))
    return "; ".join(f"{h} ({', '.join(ts)})" for h, ts in by_hash.items())


def leaderboard(folders, profile_hash=None):
    """The ranked Table of the records in `folders` (results folders of `run`, or folders of eval summaries).
    profile_hash(method, profile, task): the config hash `profile` gives `method`'s training for `task`, None where
    it cannot say (the application's, app.leaderboard.profile_hash: resolving a profile is the application's);
    without it each config hash is a recipe of its own."""
    records = _records(folders)
    check_versions(records)
    rows, hashes = {}, {}
    for path, run, results in records:
        key = (run["method"], run.get("profile") or "?", _recipe(run, profile_hash, hashes))
        row = rows.setdefault(key, {"tasks": {}, "code": set(), "folders": set(), "hashes": {}})
        per_seed = row["tasks"].setdefault(run["task"], {})
        config = run.get("config_hash") or "?"
        if train_seed(run) in per_seed:
            raise RecordError(f"{path}: a second evaluation of {key[0]} ({key[1]}, config {config}) on {run['task']}"
                              + (f" with training seed {train_seed(run)}" if train_seed(run) is not None else ""))
        per_seed[train_seed(run)] = results
        row["hashes"][run["task"]] = config
        row["code"].add(run.get("code_version") or "?")
        row["folders"].add(str(path.parent))
    ranked = []
    for (method, profile, recipe), row in rows.items():
        row["tasks"] = {t: pool_train_seeds(per_seed) for t, per_seed in row["tasks"].items()}
        rates = [success_percent(r) for r in row["tasks"].values()]
        scores = [row["tasks"][t]["metrics"].get("wiping_score") for t in WIPING_TASKS if t in row["tasks"]]
        scores = [s for s in scores if s is not None]
        ranked.append((sum(rates) / len(rates), sum(scores) / len(scores) if scores else float("-inf"), method,
                       profile, recipe, row))
    # A row evaluated on more tasks ranks first: an average over one task (e.g. a quick run's charger) does not
    # outrank a whole study's average over five harder ones.
    ranked.sort(key=lambda r: (-len(r[5]["tasks"]), -r[0], -r[1], r[2]))
    present = {t for row in rows.values() for t in row["tasks"]}
    tasks = [t for t in TASKS if t in present] + sorted(present - set(TASKS))  # the paper's, then anyone's own
    table = Table("leaderboard", "Methods ranked by the number of tasks evaluated, then the average success rate over "
                  "them (ties: mean wiping score); SR in % of the trials, the mean over the training seeds where a "
                  "task has several. One row per method and profile: a profile's recipe for each task is the "
                  "profile's (Config: the config hash, or each hash with its tasks where the profile trains some "
                  "tasks differently); \"changed\": a recipe other than the profile's (e.g. a training's --set), "
                  "ranked apart.",
                  ["#", "Method", "Profile", "Config", "Code", "Seeds", "Tasks"] + tasks + ["Avg SR", "Wiping score"],
                  csv_columns=["rank", "method", "profile", "recipe", "config_hash", "code_versions", "seeds", "tasks"]
                  + [f"{t}_sr" for t in tasks] + ["avg_sr", "wiping_score"])
    for rank, (avg, score, method, profile, recipe, row) in enumerate(ranked, 1):
        config = _hash_cell(row, tasks)
        changed = profile != "?" and profile_hash is not None and recipe != PROFILE_RECIPE
        shown = f"{profile}, changed" if changed else profile
        srs = {t: success_percent(r) for t, r in row["tasks"].items()}
        code = ", ".join(sorted(row["code"]))
        has_score = score != float("-inf")
        counts = sorted({len(seed_rates(r)) for r in row["tasks"].values()})
        seeds = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
        table.add([str(rank), method_label(method), shown, config, code, seeds, str(len(srs))]
                  + [f"{srs[t]:.0f}" if t in srs else MISSING for t in tasks]
                  + [f"{avg:.1f}", f"{score:.2f}" if has_score else MISSING],
                  {"rank": rank, "method": method, "profile": profile,
                   "recipe": "changed" if changed else (PROFILE_RECIPE if recipe == PROFILE_RECIPE else None),
                   "config_hash": config, "code_versions": code,
                   "seeds": seeds, "tasks": len(srs), **{f"{t}_sr": srs.get(t) for t in tasks}, "avg_sr": avg,
                   "wiping_score": score if has_score else None})
    return table
