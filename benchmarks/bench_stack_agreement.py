"""How often the whole stack's decision matches the ground truth, over several rendered table scenes.

    .venv/bin/python benchmarks/bench_stack_agreement.py --seeds 0 1 2 3 4 5 6 7 \
        --out benchmarks/results/stack_agreement.json

Runs compass-demo's scene for each seed (render a held-out test_seen composition to RGB-D, run
compass-stack in processes on its replay, ask the two pair intents and the abstention intent) and counts
decisions that match the recording's ground truth: the grasp is on the intended object, or the stack
abstains on the intent nothing affords. Each seed takes about a minute on this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from compass_bringup.ros.demo import run_demo


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(8)), help="scene seeds (default 0-7)")
    p.add_argument("--work", type=Path, default=None, help="folder for the recordings and pictures (default: temp)")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for each answer")
    p.add_argument("--checkpoint", default=None, help="CompassNet checkpoint (default: config/stack.yaml's)")
    p.add_argument("--text-path", default=None, help="its text encoder directory, for a checkpoint trained with "
                   "one outside the packages (text.kind hf)")
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="compass_agreement_"))
    base_domain = 60 + os.getpid() % 20
    scenes = []
    for k, seed in enumerate(args.seeds):
        os.environ["ROS_DOMAIN_ID"] = str(base_domain + k % 10)  # a fresh domain per scene
        s = run_demo(work / f"seed{seed}", seed, args.timeout, args.checkpoint, args.text_path)
        scenes.append({"seed": seed, "pair": s["pair"], "objects": s["objects"], "picture": s["picture"],
                       "answers": [{k2: a[k2] for k2 in ("intent", "expected", "chosen", "correct")}
                                   for a in s["answers"]]})
    pos = [a for s in scenes for a in s["answers"] if a["expected"] != "abstain"]
    neg = [a for s in scenes for a in s["answers"] if a["expected"] == "abstain"]
    both = sum(all(a["correct"] for a in s["answers"] if a["expected"] != "abstain") for s in scenes)
    summary = {
        "seeds": args.seeds, "checkpoint": args.checkpoint or "config/stack.yaml's",
        "decisions_correct": sum(a["correct"] for a in pos + neg), "decisions": len(pos) + len(neg),
        "positive_correct": sum(a["correct"] for a in pos), "positives": len(pos),
        "abstention_correct": sum(a["correct"] for a in neg), "negatives": len(neg),
        "scenes_with_both_pair_intents_right": both, "scenes": scenes,
    }
    print(f"[agreement] {summary['decisions_correct']}/{summary['decisions']} decisions right "
          f"({summary['positive_correct']}/{len(pos)} grasps on the intended object, "
          f"{summary['abstention_correct']}/{len(neg)} abstentions); both pair intents right in "
          f"{both}/{len(scenes)} scenes", flush=True)
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
