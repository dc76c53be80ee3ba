r"""Run table rows (ablations, baselines) with one budget: train, calibrate abstention on val, evaluate.

    python -m compass_perception.training.ablations --data data/small --out runs/ablations \\
        --max-steps 250 --rows full global_baseline no_ici ...

Every row uses config/compassnet.yaml plus its config/ablations/<row>.yaml ("full" = the paper's model,
config/ablations/paper.yaml; "intent_match" = config/compassnet.yaml itself, the paper's model plus the
project's intent matching), the same data, seed and step budget. Writes <out>/<row>/{final/, eval_val_calibration.json,
eval_test_seen.json, eval_test_unseen.json} by calling compass-train and compass-eval in processes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO_CONFIG = Path(__file__).resolve().parents[4] / "config"
ROWS = (
    "full", "no_ici", "no_background", "no_group_loss", "no_gated_propagation",
    "no_bcr", "no_tg_softmax", "no_tp_hardneg", "global_baseline", "intent_match",
)


def row_config(row: str, config_dir: Path) -> Path:
    """The YAML that defines a row."""
    if row == "intent_match":
        return config_dir / "compassnet.yaml"
    return config_dir / "ablations" / ("paper.yaml" if row == "full" else f"{row}.yaml")


def run(cmd: list[str], log: Path) -> None:
    """Run a command, appending its output to `log`; raise on failure."""
    with log.open("a") as fh:
        fh.write("$ " + " ".join(cmd) + "\n")
        fh.flush()
        subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, check=True)


def evaluate_row(ck: Path, data: str, out: Path, eval_samples: int, val_samples: int, threads: int, log: Path) -> None:
    """Calibrate on val, then evaluate test_seen and test_unseen into JSON files beside the run."""
    py = sys.executable
    common = ["--data", data, "--threads", str(threads), "--no-progress", "--json"]
    run([py, "-m", "compass_perception.training.evaluate", "--checkpoint", str(ck), "--split", "val", "--calibrate",
         "--max-samples", str(val_samples), "--out", str(out / "eval_val_calibration.json"), *common], log)
    for split in ("test_seen", "test_unseen"):
        run([py, "-m", "compass_perception.training.evaluate", "--checkpoint", str(ck), "--split", split,
             "--max-samples", str(eval_samples), "--out", str(out / f"eval_{split}.json"), *common], log)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--rows", nargs="+", default=list(ROWS), choices=ROWS)
    p.add_argument("--max-steps", type=int, required=True, help="the budget of every row")
    p.add_argument("--eval-samples", type=int, default=600, help="evenly spaced test samples per split")
    p.add_argument("--val-samples", type=int, default=400, help="val samples for the abstention threshold")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--config-dir", default=str(REPO_CONFIG))
    p.add_argument("--eval-only", action="store_true", help="skip training (rows already trained)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for row in args.rows:
        rdir = out / row
        rdir.mkdir(exist_ok=True)
        log = rdir / "train.log"
        if not args.eval_only and not (rdir / "final" / "model.safetensors").is_file():
            run([sys.executable, "-m", "compass_perception.training.train", "--config",
                 str(row_config(row, Path(args.config_dir))), "--data", args.data, "--out", str(rdir),
                 "--max-steps", str(args.max_steps), "--threads", str(args.threads), "--no-progress"], log)
        evaluate_row(rdir / "final", args.data, rdir, args.eval_samples, args.val_samples, args.threads, log)
        (rdir / "row.json").write_text(json.dumps({"row": row, "max_steps": args.max_steps,
                                                    "eval_samples": args.eval_samples}))
        print(f"row {row} done", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
