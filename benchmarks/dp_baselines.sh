#!/usr/bin/env bash
# DP and DP (force-concat), `cpu` profile, on every task: train on the collected state datasets, then
# 20 evaluation trials per task (seeds 1000-1019, disjoint from the demonstration seeds).
# Wipe-OOD follows the paper's protocol: the policy trained on wipe-id demonstrations is evaluated on
# the raised board. Resumable: a finished run is skipped, an interrupted one resumes.
# Usage: bash benchmarks/dp_baselines.sh METHOD   (run dp and dp_force in two shells: one core each)
set -euo pipefail
cd "$(dirname "$0")/.."
method=$1
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p runs results
for task in charger usb drawer wipe-id; do
  out=runs/${method}_${task}
  if [ -f "$out/policy.pt" ] && [ ! -f "$out/train_state.pt" -o -f "$out/done" ]; then :
  elif [ -f "$out/train_state.pt" ]; then phaforce-bench train --method "$method" --task "$task" --data "data/$task.hdf5" --profile cpu --out "$out" --resume
  else phaforce-bench train --method "$method" --task "$task" --data "data/$task.hdf5" --profile cpu --out "$out"
  fi
  touch "$out/done"
  evals=$task; [ "$task" = wipe-id ] && evals="wipe-id wipe-ood"
  for e in $evals; do
    [ -f "results/eval_${method}_${e}.summary.json" ] && continue
    phaforce-bench eval --checkpoint "$out/policy.pt" --task "$e" --trials 20 --seed 1000 --out "results/eval_${method}_${e}.jsonl"
  done
done
