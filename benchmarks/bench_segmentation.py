"""How well the geometric segmenter separates the objects of rendered table scenes, against their ground truth.

    .venv/bin/python benchmarks/bench_segmentation.py --scenes 200 --out benchmarks/results/segmentation.json

Each scene is compass-render-scene's frame for one seed (a benchmark composition on a table, one camera,
sensor depth with 1 mm noise; seeds --first-scene onwards: 0-199 is the stored evaluation set, 200-299
the validation set parameters are chosen on), segmented with config/stack.yaml's perception settings, once as configured
and once with geometric.overhang_height 0 (overhanging parts left as objects of their own), so both
figures come from the same frames in the same run. A mask belongs to the ground-truth objects holding at
least 10% of its pixels. Counted per setting: scenes with exactly one mask per visible object (and no
other mask), objects split over several masks, masks covering two objects, masks on no object (table or
background), objects with no mask. --plane-distance adds settings with other plane distances.

With --clutter DATA_DIR (a folder holding household/ and tools_parts/, or "none" for procedural objects
only), it measures cluttered frames instead (compass_perception.clutter: 4-8 touching objects, 1280x720,
D435-like depth noise, a wall or a robot arm in two thirds of them), through the whole Perceiver with
config/perception_node.yaml's settings (plus --set overrides):

    .venv/bin/python benchmarks/bench_segmentation.py --clutter /path/to/data --first-seed 1000 --frames 60 \
        --out benchmarks/results/segmentation_clutter.json

It prints mean IoU of matched instances, objects found, frames with a merge or a split (definitions in
compass_perception.segmentation.scoring) and the perception latency (p50, p90) per frame. Parameters
are chosen on validation seeds (--first-seed 0 --frames 100); seeds 1000-1059 are the frozen evaluation
set, never tuned on. The JSON also counts, per object name, how often it was missed, split or merged.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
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


def visible_ids(truth: np.ndarray, min_pixels: int = 300) -> list[int]:
    """Object ids scored in a frame (scoring.score_frame's visible objects, in its order)."""
    ids, counts = np.unique(truth[truth >= 0], return_counts=True)
    return [int(k) for k in ids[counts >= min_pixels]]


def covered(objects, truth: np.ndarray, split: bool, cover: float = 0.2) -> list[int]:
    """Object ids split over two or more masks (split) or sharing a mask with another object (merge).

    Covering as in scoring.score_frame: the mask holds `cover` of the object, the object `cover` of the mask.
    """
    out = set()
    vis = visible_ids(truth)
    size = {k: int((truth == k).sum()) for k in vis}
    per_mask = []
    for o in objects:
        owned = truth[o.mask]
        hits = {k: int((owned == k).sum()) for k in vis}
        per_mask.append([k for k, n in hits.items() if n >= cover * size[k] and n >= cover * owned.size])
    for k in vis:
        if split and sum(k in m for m in per_mask) >= 2:
            out.add(k)
        if not split and any(k in m and len(m) >= 2 for m in per_mask):
            out.add(k)
    return sorted(out)


def failures_by_object(rows: list[dict]) -> dict[str, dict[str, int]]:
    """Per object name: frames it was visible in, missed (IoU < 0.5), split, merged; worst first."""
    table: dict[str, dict[str, int]] = {}
    for row in rows:
        for name, iou in zip(row["visible"], row["ious"], strict=True):
            t = table.setdefault(name, {"visible": 0, "missed": 0, "split": 0, "merged": 0})
            t["visible"] += 1
            t["missed"] += iou < 0.5
        for name in row["split"]:
            table[name]["split"] += 1
        for name in row["merged"]:
            table[name]["merged"] += 1
    return dict(sorted(table.items(), key=lambda kv: -(kv[1]["missed"] + kv[1]["split"] + kv[1]["merged"])))


def clutter(args: argparse.Namespace) -> int:
    """The cluttered-frame benchmark: whole-Perceiver masks and latency on rendered piles."""
    import numpy as np
    from compass_perception.clutter import find_meshes, render_clutter
    from compass_perception.perceive_cli import load_settings
    from compass_perception.perception import Perceiver, PerceptionConfig
    from compass_perception.segmentation.scoring import score_frame, summarise

    meshes = [] if str(args.clutter) == "none" else find_meshes(args.clutter)
    if str(args.clutter) != "none" and not meshes:
        raise SystemExit(f"bench_segmentation: no household/*/textured.obj or tools_parts/*/mesh.ply under "
                         f"{args.clutter}")
    config = PerceptionConfig.from_flat(load_settings(args.params_file, args.set))
    perceiver = Perceiver(config)
    scores, rows, total_ms, seg_ms, cpu_ms = [], [], [], [], []
    load_before = os.getloadavg()[0]
    for seed in tqdm(range(args.first_seed, args.first_seed + args.frames), desc="frames", unit="frame"):
        frame = render_clutter(seed, meshes)
        start, cpu = time.perf_counter(), time.process_time()
        result = perceiver.process(frame.rgb, frame.depth_m, frame.intrinsics)
        total_ms.append((time.perf_counter() - start) * 1e3)
        cpu_ms.append((time.process_time() - cpu) * 1e3)
        seg_ms.append(result.timings["segmentation_ms"])
        s = score_frame([o.mask for o in result.objects], frame.instance)
        scores.append(s)
        rows.append({"seed": seed, "objects": s.objects, "masks": s.masks, "found": s.found,
                     "ious": [round(i, 3) for i in s.ious], "merges": s.merges, "splits": s.splits,
                     "names": frame.names, "visible": [frame.names[k] for k in visible_ids(frame.instance)],
                     "split": [frame.names[k] for k in covered(result.objects, frame.instance, split=True)],
                     "merged": [frame.names[k] for k in covered(result.objects, frame.instance, split=False)],
                     "wall": frame.wall, "arm": frame.arm,
                     "perception_ms": round(total_ms[-1], 1), "perception_cpu_ms": round(cpu_ms[-1], 1)})
    summary = summarise(scores)
    summary["failures_by_object"] = failures_by_object(rows)
    summary.update({
        "perception_ms_p50": float(np.median(total_ms)), "perception_ms_p90": float(np.percentile(total_ms, 90)),
        "segmentation_ms_p50": float(np.median(seg_ms)),
        # CPU time of the process per frame: on a shared machine the wall time above includes waiting for a core
        "perception_cpu_ms_p50": float(np.median(cpu_ms)), "perception_cpu_ms_p90": float(np.percentile(cpu_ms, 90)),
    })
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    doc = {"command": " ".join(["python", *sys.argv]), "commit": commit,
           "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
           "load_average_1min_before": round(load_before, 2), "load_average_1min_after": round(os.getloadavg()[0], 2),
           "image": "1280x720", "mesh_files": len(meshes), "first_seed": args.first_seed, "frames": args.frames,
           "settings": {k: v for k, v in config.flat().items() if k.startswith(("geometric.", "segmenter"))},
           "summary": summary, "per_frame": rows}
    print(f"[clutter] {summary['frames']} frames, {summary['objects']} objects: mean IoU of matched instances "
          f"{summary['mean_iou_matched']:.3f}; objects found {summary['objects_found']}/{summary['objects']} "
          f"({100 * summary['found_share']:.1f}%); frames with a merge {summary['frames_with_merge']}, with a split "
          f"{summary['frames_with_split']}, with neither {100 * summary['clean_frame_share']:.1f}%; perception "
          f"p50 {summary['perception_ms_p50']:.0f} ms, p90 {summary['perception_ms_p90']:.0f} ms (segmentation "
          f"p50 {summary['segmentation_ms_p50']:.0f} ms; CPU time p50 {summary['perception_cpu_ms_p50']:.0f} ms); "
          f"load {load_before:.2f}", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenes", type=int, default=40, help="number of scenes (default 40)")
    p.add_argument("--first-scene", type=int, default=0, help="first scene seed (default 0: the evaluation set "
                                                               "0-199; choose parameters on 200-299)")
    p.add_argument("--plane-distance", type=float, nargs="*", default=[], metavar="M",
                   help="also segment with geometric.plane_distance set to each of these (metres)")
    p.add_argument("--clutter", type=Path, default=None, metavar="DATA_DIR",
                   help="measure cluttered frames instead, with real meshes from DATA_DIR (household/, "
                        "tools_parts/) or 'none' for procedural objects only")
    p.add_argument("--first-seed", type=int, default=1000, help="clutter: first frame seed (default 1000, the "
                                                                 "evaluation set; tune on 0-29)")
    p.add_argument("--frames", type=int, default=60, help="clutter: frames (default 60)")
    p.add_argument("--params-file", type=Path, default=None,
                   help="clutter: perception settings from a perception_node YAML (default: the code's defaults, "
                        "= config/perception_node.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="clutter: override one perception setting, e.g. --set geometric.plane_distance=0.003")
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    if args.clutter is not None:
        return clutter(args)
    perception = PipelineConfig.from_params_file(config_file("stack.yaml")).perception
    settings = {"configured": perception.geometric, "overhang_height_0": replace(perception.geometric,
                                                                                  overhang_height=0.0)}
    for d in args.plane_distance:
        settings[f"plane_distance_{d:g}"] = replace(perception.geometric, plane_distance=d)
    segmenters = {k: GeometricSegmenter(v, perception.workspace) for k, v in settings.items()}
    rows = {k: [] for k in settings}
    for seed in tqdm(range(args.first_scene, args.first_scene + args.scenes), desc="scenes", unit="scene"):
        rec = build_recording(seed)
        for key, seg in segmenters.items():
            r = score(seg.segment(rec.view.rgb, rec.view.depth_m, rec.intrinsics), rec.view.instance,
                      rec.layout.categories)
            rows[key].append({"seed": seed, **r})
    summary = {"scenes": args.scenes, "first_scene": args.first_scene,
               "overhang_height": perception.geometric.overhang_height,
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
