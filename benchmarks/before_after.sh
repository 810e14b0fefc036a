#!/usr/bin/env bash
# The code before and after, on one machine (issue 24; BENCHMARKS.md, "Speed and scale, fifth session").
# usage: benchmarks/before_after.sh BEFORE_DIR AFTER_DIR OUT_DIR
#   BEFORE_DIR, AFTER_DIR: worktrees of the two commits, each with its own .venv (pip install -e . there) and its
#   results/quick/data/charger.hdf5 (from its own `phaforce-bench run --profile quick`, timed with /usr/bin/time -v).
# Run it on a quiet machine: every figure is one run, one torch thread per process.
set -euo pipefail
before=$(realpath "$1"); after=$(realpath "$2"); out=$(realpath -m "$3"); mkdir -p "$out"
export MUJOCO_GL=egl OMP_NUM_THREADS=1
harness="$after/phaforce_bench/app/perf.py"  # one harness for both: perf --substeps's substep_rate, loaded as a file
for side in before after; do
  dir=${!side}; t="$out/$side"; rm -rf "$t"; mkdir -p "$t"
  (
    cd "$dir"; . .venv/bin/activate; data=results/quick/data/charger.hdf5
    python - "$harness" "$t/substeps.json" <<'PY'
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("perf_harness", sys.argv[1])
perf = importlib.util.module_from_spec(spec); spec.loader.exec_module(perf)
rates = {t: perf.substep_rate(t, 240, 5) for t in ("charger", "usb", "drawer", "wipe-id", "wipe-ood")}
print(perf.format_substep_rates(rates)); json.dump(rates, open(sys.argv[2], "w"), indent=1)
PY
    train() { phaforce-bench train --task charger --data $data --profile cpu --set checkpoint_every=1000 "$@"; }
    train --method dp --steps 300 --out "$t/dp" > "$t/dp.log" 2>&1
    pf=(--method phaforce --steps 300 --set cap_train_steps=200 --set fast_train_steps=200)
    train "${pf[@]}" --out "$t/pf" > "$t/pf.log" 2>&1
    train --method dp_force --steps 300 --out "$t/dpf" > "$t/dpf.log" 2>&1
    train --method rdp --steps 300 --set tokenizer_train_steps=600 --out "$t/rdp" > "$t/rdp.log" 2>&1
    train --method dp --steps 800 --out "$t/dp_sbs" > "$t/dp_sbs.log" 2>&1 &  # side by side
    train "${pf[@]}" --out "$t/pf_sbs" > "$t/pf_sbs.log" 2>&1
    wait
    for task in charger usb drawer wipe-id wipe-ood; do  # expert episodes, one worker
      start=$(date +%s.%N)
      phaforce-bench collect --task $task --episodes 4 --seed 5000 --workers 1 --out "$t/c_$task.hdf5" > "$t/c_$task.log" 2>&1
      echo "$side collect $task: $(python -c "print(round($(date +%s.%N) - $start, 1))") s"
    done
  )
  for f in "$t"/*/log*.csv; do echo "$side ${f#$out/} $(tail -1 "$f")"; done  # step, loss, lr, samples/s, elapsed
done
