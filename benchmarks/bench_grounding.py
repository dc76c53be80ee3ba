r"""Grounding of one checkpoint where a robot user meets it: the comparison table's rows, stored with provenance.

    .venv/bin/python benchmarks/bench_grounding.py \
        --checkpoint src/compass_perception/compass_perception/checkpoints/compassnet --name compassnet \
        --procedural data/small_s2027 --real data/real_heldout

Rows (each one compass-eval run, stored by benchmarks/record.py as benchmarks/results/grounding/NAME/ROW.json
with commit, command, load and the checkpoint's weights sha256):
  procedural         procedural test_unseen of a split generated with its own seed, one camera view
  procedural_people  the same scenes, every query's text replaced by a frozen evaluation intent people wrote
  procedural_perceived  the same view as the perception stage hands it over (--view perceived, as the real
                     rows below), the benchmark's phrasings
  procedural_perceived_people  the same, people's intents
  real_full          held-out real objects (compass-dataset generate --real-only --real-split heldout),
                     test_unseen, full surfaces
  real_view          the same, one noisy camera view
  real_people        the same view, people's intents
  real_perceived     the same view as the perception stage hands it over (--view perceived: the table band
                     and the flying pixels the stack removes are removed), the benchmark's phrasings
  real_perceived_people  the same, people's intents (the headline row: what the stack sees and hears; its
                     per-style table holds the explicit-name figure)
Every row uses the checkpoint's own abstention threshold, chosen on validation data before these runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
import record  # noqa: E402

PEOPLE = REPO / "src" / "compass_perception" / "compass_perception" / "benchmark" / "people_intents.json"
ROWS = {
    "procedural": ("procedural", "partial", False),
    "procedural_people": ("procedural", "partial", True),
    "procedural_perceived": ("procedural", "perceived", False),
    "procedural_perceived_people": ("procedural", "perceived", True),
    "real_full": ("real", "full", False),
    "real_view": ("real", "partial", False),
    "real_people": ("real", "partial", True),
    "real_perceived": ("real", "perceived", False),
    "real_perceived_people": ("real", "perceived", True),
}


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="checkpoint directory")
    p.add_argument("--name", required=True, help="results folder name under benchmarks/results/grounding/")
    p.add_argument("--procedural", required=True, help="procedural benchmark generated with a new seed")
    p.add_argument("--real", required=True, help="held-out real benchmark (generate --real-only --real-split heldout)")
    p.add_argument("--rows", nargs="+", choices=sorted(ROWS), default=list(ROWS))
    p.add_argument("--max-samples", type=int, default=1000, help="evenly spaced samples per row")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    out = REPO / "benchmarks" / "results" / "grounding" / args.name
    out.mkdir(parents=True, exist_ok=True)
    for row in args.rows:
        data, view, people = ROWS[row]
        cmd = [sys.executable, "-m", "compass_perception.training.evaluate", "--checkpoint", args.checkpoint,
               "--data", getattr(args, data), "--split", "test_unseen", "--view", view,
               "--max-samples", str(args.max_samples), "--threads", str(args.threads), "--json", "--no-progress"]
        if people:
            cmd += ["--intents", str(PEOPLE.relative_to(REPO))]
        print(f"{row}: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
        rc = record.main(["--out", str(out / f"{row}.json"), "--", *cmd])
        if rc != 0:
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
