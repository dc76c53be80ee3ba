"""compass-grasp-frame: the whole stack (perception -> CompassNet -> grasp) on one RGB(-D) frame from files."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
from compass_common.camera import Intrinsics
from compass_grasp.grasp_set import rotation_to_quaternion
from compass_perception.perceive_cli import read_color, read_depth, summary
from compass_perception.perception import SEGMENTERS
from compass_perception.visualize import draw_result

from compass_bringup.paths import config_file
from compass_bringup.pipeline import Pipeline, PipelineConfig, PipelineResult

DEFAULT_PARAMS = config_file("stack.yaml")


def build_parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    p = argparse.ArgumentParser(prog="compass-grasp-frame", description=__doc__)
    p.add_argument("--color", type=Path, required=True, help="colour image (PNG/JPEG, read as RGB)")
    p.add_argument("--depth", type=Path, help="depth registered to colour: 16-bit PNG or .npy")
    p.add_argument("--intrinsics", nargs=4, type=float, required=True, metavar=("FX", "FY", "CX", "CY"),
                   help="pinhole intrinsics in pixels, OpenCV convention")
    p.add_argument("--depth-scale", type=float, default=None, metavar="S",
                   help="metres per depth unit (default 0.001 for integer depth, 1.0 for float depth)")
    p.add_argument("--intent", required=True, help="the intent, e.g. 'I need thin vegetable slices'")
    p.add_argument("--segmenter", choices=SEGMENTERS, help="override the parameter file's segmenter")
    p.add_argument("--checkpoint", type=Path, help="CompassNet checkpoint directory (default: shipped)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS if DEFAULT_PARAMS.is_file() else None,
                   help="stack parameter file (default config/stack.yaml)")
    p.add_argument("--frame-id", default="camera_color_optical_frame", help="frame of the output pose")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", type=Path, default=None,
                   help="folder to write overlay.png into (default: no picture is written)")
    return p


#: What the numbers of the grasp JSON are (it says so itself, so the file is readable without this source).
GRASP_UNITS = {
    "position": "metres, gripper origin in frame_id",
    "quaternion": "x, y, z, w (scalar last, as geometry_msgs/Quaternion): gripper frame in frame_id, "
                  "gripper x = approach, y = closing direction",
    "width": "metres, jaw opening",
}


def grasp_json(result: PipelineResult, frame_id: str) -> dict | None:
    """The chosen grasp as JSON (None unless status is ok)."""
    if result.status != "ok" or result.decision is None or result.decision.best is None:
        return None
    g = result.decision.grasps[result.decision.best]
    quat = rotation_to_quaternion(g.rotations)[0]
    return {
        "position": [round(float(v), 5) for v in g.translations[0]],
        "quaternion": [round(float(v), 6) for v in quat],
        "units": GRASP_UNITS,
        "width": round(float(g.widths[0]), 5),
        "grasp_score": round(float(g.grasp_scores[0]), 4),
        "affordance": round(float(g.affordances[0]), 4),
        "score": round(float(g.scores[0]), 4),
        "object_id": int(g.object_ids[0]),
        "frame_id": frame_id,
    }


def result_json(result: PipelineResult, frame_id: str) -> dict:
    """The documented JSON of compass-grasp-frame."""
    aff = result.affordance
    return {
        "status": result.status,
        "reason": result.reason,
        "objects": summary(result.perception)["objects"],
        "target_instance": int(aff.target_instance),
        "instance_scores": {str(i): round(s, 4) for i, s in zip(aff.instance_ids, aff.instance_scores, strict=True)},
        "max_affordance": round(aff.max_affordance, 4),
        "grasp": grasp_json(result, frame_id),
        "timings_ms": {k: round(v, 2) for k, v in result.timings_ms.items()},
    }


def picture(rgb: np.ndarray, intrinsics: Intrinsics, result: PipelineResult, intent: str, config) -> np.ndarray:
    """Overlay: affordance heat map, chosen gripper, intent and decision."""
    aff = result.affordance
    grasp, boxes = None, None
    if result.status == "ok":
        g = result.decision.grasps[result.decision.best]
        grasp = {"translation": g.translations[0], "rotation": g.rotations[0]}
        centres, halves = config.grasp.gripper.boxes(g.widths, g.depths)
        boxes = (centres[0], halves[0])
    decision = f"-> {aff.target_label} #{aff.target_instance}" if aff.target_instance >= 0 else "-> abstain"
    title = f"{intent}\n{decision}  [{result.status}] max affordance {aff.max_affordance:.2f}"
    return draw_result(rgb, intrinsics, aff.points, aff.affordance, title, grasp, boxes)


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-grasp-frame."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if not args.intent.strip():
            raise ValueError("--intent must not be empty")
        config = PipelineConfig.from_params_file(args.params)
        if args.segmenter:
            config = replace(config, perception=replace(config.perception, segmenter=args.segmenter))
        if args.checkpoint:
            config = replace(config, affordance=replace(config.affordance, checkpoint=str(args.checkpoint)))
        rgb = read_color(args.color)
        depth = read_depth(args.depth, args.depth_scale) if args.depth is not None else None
        fx, fy, cx, cy = args.intrinsics
        intrinsics = Intrinsics(fx, fy, cx, cy, rgb.shape[1], rgb.shape[0])
        result = Pipeline(config).run(rgb, depth, intrinsics, args.intent)
    except (ValueError, FileNotFoundError) as exc:
        print(f"compass-grasp-frame: error: {exc}", file=sys.stderr)
        return 2
    out = result_json(result, args.frame_id)
    overlay = None
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        overlay = args.out / "overlay.png"
        cv2.imwrite(str(overlay),
                    cv2.cvtColor(picture(rgb, intrinsics, result, args.intent, config), cv2.COLOR_RGB2BGR))
    out["overlay"] = str(overlay) if overlay else None
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{out['status']}: {out['reason']}")
        if out["grasp"]:
            g = out["grasp"]
            print(f"  grasp on #{g['object_id']} at {g['position']} m, quat (x y z w) {g['quaternion']}, "
                  f"width {g['width']:.3f} m, "
                  f"score {g['score']:.3f} (grasp {g['grasp_score']:.2f} x affordance {g['affordance']:.2f})")
        if overlay:
            print(f"  overlay: {overlay}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
