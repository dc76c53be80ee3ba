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
# A budget whose final/ exists is not retrained, and one whose checkpoint/ holds a trainer state is continued, so
# a run cut short (or split over sessions) goes on where it stopped.
source "$(dirname "$0")/train_common.sh"
[ -f "runs/${name}_a/final/model.safetensors" ] ||
  "${T[@]}" --out "runs/${name}_a" --resume --max-steps 900 > "runs/${name}_a.log" 2>&1
if [ ! -f "runs/${name}_b/final/model.safetensors" ]; then
  seed_checkpoint "runs/${name}_a" "runs/${name}_b"
  "${T[@]}" --out "runs/${name}_b" --resume --max-steps 1600 "${MULTI_QUERY[@]}" > "runs/${name}_b.log" 2>&1
fi
for r in b a; do
  evaluate_run "runs/${name}_$r"
done
