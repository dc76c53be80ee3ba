#!/bin/bash
# Budget C: a budget-B run of scripts/train_shipped.sh resumed to 3200 steps (8 compositions x 6 queries
# per batch, a warm restart of the cosine schedule at step 1600), then calibrated on val and evaluated
# on test_unseen (with the threshold sweep) and test_seen, 1000 samples each.
#
#   scripts/train_budget_c.sh NAME [full|partial] [DATA] [compass-train args...]
#   e.g. scripts/train_budget_c.sh catft full data/small --set train.extra_purposes=true \
#          --set model.text.kind=hf --set model.text.path=DIR/mpnet-intents --threads 2
#
# Give the same compass-train arguments as the train_shipped.sh run it continues. Reads runs/NAME_b,
# writes runs/NAME_c (final/, eval_*.json, sweep_test_unseen.json, metrics.jsonl, curve.png) and
# runs/NAME_c.log. A finished runs/NAME_c/final is evaluated, not retrained. About 50 min of training
# steps on this machine's 2 cores with --threads 2 (mpnet-intents), then about 10 min of evaluation.
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?usage: scripts/train_budget_c.sh NAME [full|partial] [DATA]}
view=${2:-full}
data=${3:-data/small}
shift $(( $# < 3 ? $# : 3 ))
extra=("$@")
b="runs/${name}_b" c="runs/${name}_c"
[ -f "$b/checkpoint/trainer_state.pt" ] || { echo "no $b/checkpoint: run scripts/train_shipped.sh $name first" >&2; exit 2; }
export OMP_NUM_THREADS=1
if [ ! -f "$c/final/model.safetensors" ]; then
  mkdir -p "$c"
  [ -d "$c/checkpoint" ] || { cp -r "$b/checkpoint" "$c/" && cp "$b/metrics.jsonl" "$c/"; }
  .venv/bin/compass-train --config config/compassnet.yaml --data "$data" --threads 1 --no-progress \
    --set "train.view=$view" --set train.checkpoint_every_steps=100 --set train.log_every=10 \
    ${extra[@]+"${extra[@]}"} --out "$c" --resume --max-steps 3200 --epochs 20 --set train.batch_size=8 \
    --set train.queries_per_composition=6 > "$c.log" 2>&1
fi
E=(.venv/bin/python -m compass_perception.training.evaluate --data "$data" --threads 1 --no-progress --json
   --view "$view" --checkpoint "$c/final")
"${E[@]}" --split val --calibrate --max-samples 400 --out "$c/eval_val_calibration.json" > "$c/eval.log" 2>&1
for s in test_unseen test_seen; do
  "${E[@]}" --split "$s" --max-samples 1000 --out "$c/eval_$s.json" >> "$c/eval.log" 2>&1
done
"${E[@]}" --split test_unseen --sweep --max-samples 1000 --out "$c/sweep_test_unseen.json" >> "$c/eval.log" 2>&1
