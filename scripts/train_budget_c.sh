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
# runs/NAME_c.log. A finished runs/NAME_c/final is evaluated, not retrained; an interrupted runs/NAME_c/checkpoint
# is continued (runs/NAME_b is then not needed). About 50 min (80 on a slower day) of training
# steps on this machine's 2 cores with --threads 2 (mpnet-intents), then about 10 min of evaluation.
source "$(dirname "$0")/train_common.sh"
continue_budget b c 3200 20
