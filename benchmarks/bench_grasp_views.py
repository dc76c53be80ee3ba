"""How often the grasp planner finds a grasp on each object a single camera view shows, per category.

    .venv/bin/python benchmarks/bench_grasp_views.py --scenes 40 --out benchmarks/results/grasp_views.json

The stack without the model: each seed's rendered table scene (compass_perception.render_scene, the
demo's scenes: benchmark objects, one RGB-D camera) goes through config/stack.yaml's perception (the
geometric segmenter, back-projection, sampling), and every segmented object that covers exactly one
ground-truth object is planned on with config/stack.yaml's grasp settings and affordance 1 on all of its
points (any grasp on the object counts). Figures: objects with a grasp, per category, the reasons of
the misses (the most frequent rejection in the planner's message), and how many best grasps have a
finger within 1.5 cm of the object's whole true surface (hidden faces included; the demo's test of a
grasp "on the object"): a grasp whose fingers are all farther closes on completed geometry that is not
there, e.g. under an overhang. Also plan_grasps' wall time per object (p50 / p95; the machine's load
moves it). A setting can be compared in the same run with --set (several --set flags make one variant
each).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from compass_bringup.paths import config_file
from compass_bringup.pipeline import PipelineConfig
from compass_grasp.cli import load_settings
from compass_grasp.config import config_from_flat, config_to_flat
from compass_grasp.planner import plan_grasps
from compass_perception.benchmark.sampling import sample_surface
from compass_perception.perception import Perceiver
from compass_perception.render_scene import build_recording
from compass_perception.segmentation.base import mask_owners
from tqdm import tqdm

#: The sampler's pair-funnel counts in order, and what it means when a count is the first to reach 0.
FUNNEL_STAGES = (("anchors", "no usable surface normals"), ("within_width", "no point within the contact width"),
                 ("antipodal", "no opposed surfaces"), ("above_plane", "contacts too low for the fingers"))


def miss_reason(decision) -> str:
    """The main cause of a no-grasp decision.

    No contact pair at all: the first test of the sampler's pair funnel (decision.stats["pair_funnel"])
    that no anchor passed. Otherwise the most frequent rejection in the message, or its parenthesised note.
    """
    funnel = decision.stats.get("pair_funnel")
    if funnel and not decision.stats.get("rejected"):
        first_zero = next((label for key, label in FUNNEL_STAGES if funnel.get(key, 1) == 0), "none sampled")
        return "no antipodal contact pair: " + first_zero
    reason = decision.reason
    note = re.search(r"\(([^()]*)\)", reason)
    if not note:
        return reason
    counts = [(int(m.group(1)), m.group(2)) for m in re.finditer(r"(\d+) ([^,]+)", note.group(1))]
    return max(counts)[1] if counts else note.group(1)


def finger_gap(decision, surface: np.ndarray) -> float:
    """Distance (m) from the nearer finger of the best grasp (centre -+ width / 2 along closing) to `surface`."""
    g = decision.grasps
    fingers = g.translations[0] + np.outer([-0.5, 0.5], g.rotations[0][:, 1] * g.widths[0])
    return float(min(np.linalg.norm(surface - f, axis=1).min() for f in fingers))


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenes", type=int, default=40, help="scene seeds 0 .. N-1 (default 40)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="also plan with this grasp setting changed (compass-grasp-plan's names), e.g. "
                   "complete_to_plane=false or antipodal.friction_coef=0.4")
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    stack = PipelineConfig.from_params_file(config_file("stack.yaml"))
    perceiver = Perceiver(stack.perception)
    settings = {"configured": stack.grasp}
    try:  # the same name=value parsing as compass-grasp-plan --set, over config/stack.yaml's settings
        for item in args.set:
            settings[item] = config_from_flat({**config_to_flat(stack.grasp), **load_settings(None, [item])})
    except ValueError as exc:
        raise SystemExit(str(exc)) from exc
    rows = {k: [] for k in settings}
    for seed in tqdm(range(args.scenes), desc="scenes", unit="scene"):
        rec = build_recording(seed)
        seen = perceiver.process(rec.view.rgb, rec.view.depth_m, rec.intrinsics)
        owners = mask_owners([o for o in seen.objects], rec.view.instance)
        objects = [(o, next(iter(w))) for o, w in zip(seen.objects, owners, strict=True) if len(w) == 1]
        if not objects:
            continue
        to_cam = np.linalg.inv(rec.camera_to_table)
        rng = np.random.default_rng([seed, 11])
        surfaces = {slot: sample_surface(rec.layout.world[slot], 4096, rng)[0] @ to_cam[:3, :3].T + to_cam[:3, 3]
                    for _, slot in objects}
        points = np.concatenate([o.points for o, _ in objects])
        instance = np.concatenate([np.full(len(o.points), k) for k, (o, _) in enumerate(objects)])
        for key, cfg in settings.items():
            for k, (_, slot) in enumerate(objects):
                t0 = time.perf_counter()
                d = plan_grasps(points, (instance == k).astype(np.float64), instance, k, seen.scene_points, cfg)
                ms = 1e3 * (time.perf_counter() - t0)
                rows[key].append({"seed": seed, "category": rec.layout.categories[slot], "status": d.status,
                                  "reason": miss_reason(d) if d.status != "ok" else "",
                                  "finger_gap": finger_gap(d, surfaces[slot]) if d.status == "ok" else None,
                                  "ms": ms})
    summary = {"scenes": args.scenes, "settings": {}}
    for key, rs in rows.items():
        per = defaultdict(lambda: [0, 0])
        for r in rs:
            per[r["category"]][0] += r["status"] == "ok"
            per[r["category"]][1] += 1
        reasons = Counter(r["reason"] for r in rs if r["status"] != "ok")
        summary["settings"][key] = {
            "objects": len(rs), "with_grasp": sum(r["status"] == "ok" for r in rs),
            "best_grasp_on_surface": sum(r["finger_gap"] is not None and r["finger_gap"] < 0.015 for r in rs),
            "plan_ms_p50": float(np.median([r["ms"] for r in rs])) if rs else None,
            "plan_ms_p95": float(np.percentile([r["ms"] for r in rs], 95)) if rs else None,
            "per_category": {c: {"with_grasp": v[0], "objects": v[1]} for c, v in sorted(per.items())},
            "misses": dict(reasons.most_common()), "rows": rs}
        s = summary["settings"][key]
        failing = ", ".join(f"{c} {v['with_grasp']}/{v['objects']}" for c, v in s["per_category"].items()
                            if v["with_grasp"] < v["objects"])
        off = [f"{r['category']} (seed {r['seed']})" for r in rs
               if r["finger_gap"] is not None and r["finger_gap"] >= 0.015]
        print(f"[grasp views] {key}: grasp on {s['with_grasp']}/{s['objects']} objects, best grasp on the true surface "
              f"on {s['best_grasp_on_surface']} (off it: {', '.join(off) or 'none'}); misses: {failing or 'none'}; "
              f"plan_grasps p50 {s['plan_ms_p50']:.0f} ms, p95 {s['plan_ms_p95']:.0f} ms", flush=True)
        for reason, n in reasons.most_common(4):
            print(f"    {n} x {reason}", flush=True)
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
