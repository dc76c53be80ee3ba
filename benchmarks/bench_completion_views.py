"""How deep grasps planned on completed single views reach into the hidden side of the true object.

    .venv/bin/python benchmarks/bench_completion_views.py --out benchmarks/results/completion_views.json

compass_grasp.synthetic.SINGLE_OBJECTS (box, cylinder, mug and knife, the grasp unit tests' objects:
exact signed distances, 2048 surface points) are seen from 24 cameras (12 azimuths x 2 heights, 0.45 m
out): a view keeps the points whose outward normal faces the camera. Each view is planned with
complete_to_plane (walls to the table, completion.extrude_to_plane) and camera-oriented normals.
Figures per object: views with a grasp, grasps, the deepest any finger or palm reaches inside the true
shape (sampled every 2 mm over each box), the share of grasp parts deeper than half a completion cell
plus 0.5 mm (the limit the unit test test_single_camera_view_with_completion holds for one view), and
the largest contact-to-surface error. Run it on two commits to compare a completion change.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from compass_grasp.antipodal import AntipodalConfig
from compass_grasp.planner import GraspConfig, plan_grasps
from compass_grasp.synthetic import SINGLE_OBJECTS, make_table, seen_from
from tqdm import tqdm

PARTS = ("left_finger", "right_finger", "palm")


def deepest(obj, grasps, gripper) -> np.ndarray:
    """(G, 3) how far each grasp's fingers and palm reach inside the true shape (0 when outside)."""
    centres, halves = gripper.boxes(grasps.widths, grasps.depths)
    out = np.zeros((len(grasps), len(PARTS)))
    for g in range(len(grasps)):
        for k in range(len(PARTS)):
            axes = [np.linspace(-h, h, max(2, int(np.ceil(2 * h / 0.002)) + 1)) for h in halves[g, k]]
            local = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3) + centres[g, k]
            out[g, k] = max(0.0, -obj.sdf(local @ grasps.rotations[g].T + grasps.translations[g]).min())
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    cameras = [np.array([0.45 * np.cos(a), 0.45 * np.sin(a), z])
               for a in np.linspace(0, 2 * np.pi, 12, endpoint=False) for z in (0.45, 0.3)]
    summary = {"views_per_object": len(cameras), "objects": {}}
    for name, make in SINGLE_OBJECTS.items():
        obj = make()
        table = make_table([obj], extent=0.4, seed=5)
        depths, contact_err, views = [], [], 0
        for camera in tqdm(cameras, desc=name, unit="view", leave=False):
            seen = seen_from(obj, camera)
            config = GraspConfig(complete_to_plane=True,
                                 antipodal=AntipodalConfig(normal_orientation="camera", camera_position=tuple(camera)))
            d = plan_grasps(seen, np.ones(len(seen)), np.zeros(len(seen), int), 0, table, config)
            if d.status != "ok":
                continue
            views += 1
            depths.append(deepest(obj, d.grasps, config.gripper))
            contact_err.append(np.abs(obj.sdf(d.grasps.contacts.reshape(-1, 3))).max())
        depth = np.concatenate(depths) if depths else np.zeros((0, 3))
        limit = GraspConfig().completion_spacing / 2 + 0.0005
        summary["objects"][name] = r = {
            "views_with_grasp": views, "grasps": len(depth),
            "deepest_mm": 1e3 * float(depth.max()) if len(depth) else None,
            "share_of_parts_beyond_limit": float((depth > limit).mean()) if len(depth) else None,
            "limit_mm": 1e3 * limit,
            "largest_contact_error_mm": 1e3 * float(max(contact_err)) if contact_err else None}
        print(f"[completion views] {name}: grasp in {views}/{len(cameras)} views, {r['grasps']} grasps, deepest "
              f"{r['deepest_mm'] or 0:.1f} mm inside, {100 * (r['share_of_parts_beyond_limit'] or 0):.2f}% of parts "
              f"beyond {r['limit_mm']:.1f} mm, contact error <= {r['largest_contact_error_mm'] or 0:.1f} mm",
              flush=True)
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
