#!/usr/bin/env bash
# The three abstention-threshold calibrations of a trained run that BENCHMARKS.md's targets lines read, on val:
#   eval_val_calibration_floor.json      `--min-abstention 0.9` on val's queries as stored (400 samples)
#   eval_val_calibration_templates.json  the same rule on every val query of a held-out purpose, rewritten
#                                        in the calibration phrasing partition (--calibration-templates)
#   eval_val_calibration_purposes.json   the same queries with their purposes swapped for calibration-only
#                                        ones too (--calibration-templates --calibration-purposes)
# Each calibrates a copy of RUN/final (final_floor, final_templates, final_purposes: --calibrate writes the threshold into
# the checkpoint's config) and is skipped where its JSON exists. The test_unseen operating point is read off
# RUN/sweep_test_unseen.json at the threshold, by benchmarks/make_benchmarks_md.py.
#
#   scripts/calibrate_floor.sh DATA RUN [RUN...]      e.g. scripts/calibrate_floor.sh data/small runs/cathft_c
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
data=${1:?usage: $(basename "$0") DATA RUN [RUN...]}
shift
[ $# -gt 0 ] || { echo "usage: $(basename "$0") DATA RUN [RUN...]" >&2; exit 2; }
export OMP_NUM_THREADS=1
E=(.venv/bin/python -m compass_perception.training.evaluate --data "$data" --threads 1 --no-progress --json
   --split val --calibrate --min-abstention 0.9)
for run in "$@"; do
  [ -f "$run/final/model.safetensors" ] || { echo "no $run/final/model.safetensors: train $run first" >&2; exit 2; }
  for kind in floor templates purposes; do
    out="$run/eval_val_calibration_$kind.json"
    [ -f "$out" ] && { echo "$out exists: skipped"; continue; }
    rm -rf "$run/final_$kind" && cp -r "$run/final" "$run/final_$kind"
    case $kind in
      floor) opts=(--max-samples 400) ;;
      templates) opts=(--calibration-templates) ;;
      purposes) opts=(--calibration-templates --calibration-purposes) ;;
    esac
    "${E[@]}" --checkpoint "$run/final_$kind" "${opts[@]}" --out "$out" > "$run/eval_$kind.log" 2>&1
    echo "$out: abstain_threshold $(.venv/bin/python -c 'import json,sys; print(json.load(open(sys.argv[1]))["abstain_threshold"])' "$out")"
  done
done
