"""How well the geometric segmenter separates the objects of rendered table scenes, against their ground truth.

    .venv/bin/python benchmarks/bench_segmentation.py --scenes 40 --out benchmarks/results/segmentation.json

Each scene is compass-render-scene's frame for one seed (a benchmark composition on a table, one camera,
sensor depth with 1 mm noise), segmented with config/stack.yaml's perception settings, once as configured
and once with geometric.overhang_height 0 (overhanging parts left as objects of their own), so both
figures come from the same frames in the same run. A mask belongs to the ground-truth objects holding at
least 10% of its pixels. Counted per setting: scenes with exactly one mask per visible object (and no
other mask), objects split over several masks, masks covering two objects, masks on no object (table or
background), objects with no mask. --plane-distance adds settings with other plane distances.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from compass_bringup.paths import config_file
from compass_bringup.pipeline import PipelineConfig
from compass_perception.render_scene import build_recording
from compass_perception.segmentation.base import mask_owners
from compass_perception.segmentation.geometric import GeometricSegmenter
from tqdm import tqdm


def score(masks, truth: np.ndarray, categories: list[str]) -> dict:
    """Split / merged / missed objects of one frame."""
    owners = mask_owners(masks, truth)
    visible = sorted(int(s) for s in np.unique(truth[truth >= 0]))
    per = {s: sum(s in o for o in owners) for s in visible}
    split = [categories[s] for s, n in per.items() if n > 1]
    missed = [categories[s] for s, n in per.items() if n == 0]
    merged = sum(len(o) > 1 for o in owners)
    spurious = sum(not o for o in owners)  # mostly table or background
    return {"masks": len(masks), "objects": len(visible), "split": split, "missed": missed, "merged_masks": merged,
            "spurious_masks": spurious, "exact": not split and not missed and not merged and not spurious}


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenes", type=int, default=40, help="scene seeds 0 .. N-1 (default 40)")
    p.add_argument("--plane-distance", type=float, nargs="*", default=[], metavar="M",
                   help="also segment with geometric.plane_distance set to each of these (metres)")
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    perception = PipelineConfig.from_params_file(config_file("stack.yaml")).perception
    settings = {"configured": perception.geometric, "overhang_height_0": replace(perception.geometric,
                                                                                  overhang_height=0.0)}
    for d in args.plane_distance:
        settings[f"plane_distance_{d:g}"] = replace(perception.geometric, plane_distance=d)
    segmenters = {k: GeometricSegmenter(v, perception.workspace) for k, v in settings.items()}
    rows = {k: [] for k in settings}
    for seed in tqdm(range(args.scenes), desc="scenes", unit="scene"):
        rec = build_recording(seed)
        for key, seg in segmenters.items():
            r = score(seg.segment(rec.view.rgb, rec.view.depth_m, rec.intrinsics), rec.view.instance,
                      rec.layout.categories)
            rows[key].append({"seed": seed, **r})
    summary = {"scenes": args.scenes, "overhang_height": perception.geometric.overhang_height,
               "plane_distance": perception.geometric.plane_distance, "settings": {}}
    for key, rs in rows.items():
        s = {"exact_scenes": sum(r["exact"] for r in rs), "objects": sum(r["objects"] for r in rs),
             "objects_split": sum(len(r["split"]) for r in rs),
             "masks_over_two_objects": sum(r["merged_masks"] for r in rs),
             "spurious_masks": sum(r["spurious_masks"] for r in rs),
             "objects_missed": sum(len(r["missed"]) for r in rs),
             "split": {r["seed"]: r["split"] for r in rs if r["split"]},
             "missed": {r["seed"]: r["missed"] for r in rs if r["missed"]}}
        summary["settings"][key] = s
        print(f"[segmentation] {key}: {s['exact_scenes']}/{args.scenes} scenes exact; of {s['objects']} visible "
              f"objects {s['objects_split']} split, {s['objects_missed']} missed; {s['masks_over_two_objects']} "
              f"masks over two objects, {s['spurious_masks']} masks on no object; split: {s['split']}", flush=True)
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
