# Sourced by scripts/train_shipped.sh, train_budget_c.sh and train_budget_d.sh (not run on its own): their
# arguments, the compass-train and compass-eval commands every budget shares, and the evaluation.
#
#   SCRIPT NAME [full|partial] [DATA] [compass-train args...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
name=${1:?usage: $(basename "$0") NAME [full|partial] [DATA] [compass-train args...]}
view=${2:-full}
data=${3:-data/small}
shift $(( $# < 3 ? $# : 3 ))
extra=("$@")  # more compass-train arguments (--set overrides), for every budget
export OMP_NUM_THREADS=1
mkdir -p runs  # the scripts log to runs/NAME_*.log before compass-train makes its directory
T=(.venv/bin/compass-train --config config/compassnet.yaml --data "$data" --threads 1 --no-progress
   --set "train.view=$view" --set train.checkpoint_every_steps=100 --set train.log_every=10 ${extra[@]+"${extra[@]}"})
# multi-query batches of budgets B and C: 8 compositions x 6 queries
MULTI_QUERY=(--set train.batch_size=8 --set train.queries_per_composition=6)
E=(.venv/bin/python -m compass_perception.training.evaluate --data "$data" --threads 1 --no-progress --json
   --view "$view")

# evaluate_run DIR: calibrate DIR/final on val (400 samples), then test_unseen and test_seen (1000 each).
evaluate_run() {
  local d=$1 s
  "${E[@]}" --checkpoint "$d/final" --split val --calibrate --max-samples 400 \
    --out "$d/eval_val_calibration.json" > "$d/eval.log" 2>&1
  for s in test_unseen test_seen; do
    "${E[@]}" --checkpoint "$d/final" --split "$s" --max-samples 1000 --out "$d/eval_$s.json" >> "$d/eval.log" 2>&1
  done
}

# seed_checkpoint FROM_DIR TO_DIR: copy FROM_DIR's checkpoint and metrics log into TO_DIR for a --resume there,
# unless TO_DIR/checkpoint holds a trainer state (its own, to continue). A checkpoint/ without one (a copy cut
# short) is copied over: --resume would start it from step 0.
seed_checkpoint() {
  [ -f "$2/checkpoint/trainer_state.pt" ] ||
    { mkdir -p "$2/checkpoint" && cp -r "$1/checkpoint/." "$2/checkpoint/" && cp "$1/metrics.jsonl" "$2/"; }
}

# continue_budget FROM TO STEPS EPOCHS: resume runs/NAME_FROM to STEPS multi-query steps as runs/NAME_TO (the
# cosine schedule restarts warm over the longer total), calibrate, evaluate and sweep test_unseen. A finished
# runs/NAME_TO/final is evaluated, not retrained; an interrupted runs/NAME_TO/checkpoint is continued (then
# runs/NAME_FROM is not needed).
continue_budget() {
  local from="runs/${name}_$1" to="runs/${name}_$2" steps=$3 epochs=$4
  [ -f "$from/checkpoint/trainer_state.pt" ] || [ -f "$to/checkpoint/trainer_state.pt" ] ||
    [ -f "$to/final/model.safetensors" ] || { echo "no $from/checkpoint: train runs/${name}_$1 first" >&2; exit 2; }
  if [ ! -f "$to/final/model.safetensors" ]; then
    seed_checkpoint "$from" "$to"
    "${T[@]}" --out "$to" --resume --max-steps "$steps" --epochs "$epochs" "${MULTI_QUERY[@]}" > "$to.log" 2>&1
  fi
  evaluate_run "$to"
  "${E[@]}" --checkpoint "$to/final" --split test_unseen --sweep --max-samples 1000 --out "$to/sweep_test_unseen.json" \
    >> "$to/eval.log" 2>&1
}
