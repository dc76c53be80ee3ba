#!/bin/bash
# Trains (and evaluates) a shipped CompassNet checkpoint the way BENCHMARKS.md reports it:
#   budget A: 900 steps x batch 16, one query per item;
#   budget B: budget A resumed to 1600 steps with 8 compositions x 6 queries per batch (multi-query).
# Then calibrates the abstention threshold on val and evaluates test_unseen and test_seen (1000 samples).
#
#   scripts/train_shipped.sh NAME [full|partial] [DATA] [compass-train args...]
#   e.g. scripts/train_shipped.sh match full data/small --set model.head.match_instance_level=false
#
# Writes runs/NAME_a and runs/NAME_b (each: final/, eval_*.json, metrics.jsonl, curve.png) and logs
# beside them. About 40 min per view on this machine's 2 cores with both views run side by side.
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?usage: scripts/train_shipped.sh NAME [full|partial] [DATA]}
view=${2:-full}
data=${3:-data/small}
shift $(( $# < 3 ? $# : 3 ))
extra=("$@")  # more compass-train arguments (--set overrides), for both budgets
export OMP_NUM_THREADS=1
T=(.venv/bin/compass-train --config config/compassnet.yaml --data "$data" --threads 1 --no-progress
   --set "train.view=$view" --set train.checkpoint_every_steps=100 --set train.log_every=10 ${extra[@]+"${extra[@]}"})
E=(.venv/bin/python -m compass_perception.training.evaluate --data "$data" --threads 1 --no-progress --json
   --view "$view")
"${T[@]}" --out "runs/${name}_a" --max-steps 900 > "runs/${name}_a.log" 2>&1
mkdir -p "runs/${name}_b"
cp -r "runs/${name}_a/checkpoint" "runs/${name}_b/" && cp "runs/${name}_a/metrics.jsonl" "runs/${name}_b/"
"${T[@]}" --out "runs/${name}_b" --resume --max-steps 1600 --set train.batch_size=8 \
  --set train.queries_per_composition=6 > "runs/${name}_b.log" 2>&1
for r in b a; do
  d="runs/${name}_$r"
  "${E[@]}" --checkpoint "$d/final" --split val --calibrate --max-samples 400 \
    --out "$d/eval_val_calibration.json" > "$d/eval.log" 2>&1
  for s in test_unseen test_seen; do
    "${E[@]}" --checkpoint "$d/final" --split "$s" --max-samples 1000 --out "$d/eval_$s.json" >> "$d/eval.log" 2>&1
  done
done
