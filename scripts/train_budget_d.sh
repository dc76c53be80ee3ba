#!/bin/bash
# Budget D: a budget-C run of scripts/train_budget_c.sh resumed to 4800 steps (8 compositions x 6 queries
# per batch; the cosine schedule restarts at a quarter of its peak at step 3200), then calibrated on val and
# evaluated on test_unseen (with the threshold sweep) and test_seen, 1000 samples each.
#
#   scripts/train_budget_d.sh NAME [full|partial] [DATA] [compass-train args...]
#
# Give the same compass-train arguments as the runs it continues. Reads runs/NAME_c, writes runs/NAME_d and
# runs/NAME_d.log (as train_budget_c.sh: a finished run is evaluated, an interrupted one continued). About
# 70 min of training steps on this machine's 2 cores with --threads 2 (mpnet-intents-held), then about 10 min
# of evaluation.
source "$(dirname "$0")/train_common.sh"
continue_budget c d 4800 30
