#!/usr/bin/env bash
# One method, `cpu` profile, on every task: train on the collected state datasets, then 20 evaluation
# trials per task (seeds 1000-1019, disjoint from the demonstration seeds).
# Each task's declaration says which task's demonstrations train its policy (TaskSpec.train_task:
# Wipe-OOD is evaluated with the policy trained on wipe-id demonstrations, the paper's protocol).
# phaforce_wo_fast is not trained again: it is derived from the finished phaforce run of the same task
# (the same CAP and Slow networks, bit for bit; python -m phaforce_bench.app.runner.derive).
# With CURVES=1 the checkpoints the profile keeps along the way (policy_step<N>.pt) are evaluated too,
# into results/archive/learning/ (the learning curves: benchmarks/plot_learning_curves.py).
# The final evaluations go to results/archive/protocol_v2/per_method/, where its protocol-v2 records are kept
# (EVALS and CURVES_DIR name other folders).
# Resumable: a finished run or evaluation is skipped, an interrupted training run or evaluation resumes.
# Usage: [CURVES=1] bash benchmarks/cpu_runs.sh METHOD [TASK ...]
#   (two shells at a time, one core each, on disjoint tasks: two runs of one task would race)
set -euo pipefail
cd "$(dirname "$0")/.."
method=$1; shift
tasks=${*:-charger usb drawer wipe-id wipe-ood}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
evals=${EVALS:-results/archive/protocol_v2/per_method}
curves=${CURVES_DIR:-results/archive/learning}
mkdir -p runs "$evals"
for task in $tasks; do
  demo=$(python -c "from phaforce_bench.core.registry import get_task; print(get_task('$task').demo_task)")
  out=runs/${method}_${demo}
  if [ -f "$out/done" ]; then :
  elif [ "$method" = phaforce_wo_fast ]; then python -m phaforce_bench.app.runner.derive phaforce_wo_fast "runs/phaforce_${demo}" "$out"
  elif [ -f "$out/train_state.pt" ]; then phaforce-bench train --method "$method" --task "$demo" --data "data/$demo.hdf5" --profile cpu --out "$out" --resume
  else phaforce-bench train --method "$method" --task "$demo" --data "data/$demo.hdf5" --profile cpu --out "$out"
  fi
  touch "$out/done"
  [ -f "$evals/eval_${method}_${task}.summary.json" ] ||
    phaforce-bench eval --checkpoint "$out/policy.pt" --task "$task" --trials 20 --seed 1000 --out "$evals/eval_${method}_${task}.jsonl" --resume
  [ "${CURVES:-0}" = 1 ] || continue
  mkdir -p "$curves"
  for ckpt in "$out"/policy_step*.pt; do
    [ -f "$ckpt" ] || continue
    step=${ckpt##*policy_step}; step=${step%.pt}
    jsonl=$curves/curve_${method}_${task}_step${step}.jsonl
    [ -f "${jsonl%.jsonl}.summary.json" ] ||
      phaforce-bench eval --checkpoint "$ckpt" --task "$task" --trials 20 --seed 1000 --out "$jsonl"
  done
done
