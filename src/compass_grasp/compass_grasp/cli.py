"""compass-grasp-plan: plan_grasps on files, the offline twin of grasp_node (same core, same parameter file).

Input: an .npz with `points` (N, 3), `affordance` (N,), `instance` (N,), optionally `target_instance`
(scalar) and `scene_points` (S, 3); or `--demo` for the synthetic mug / box / cylinder / knife scene with
the mug's handle afforded. Settings: `--params-file config/grasp_node.yaml` (the node's file; node-only
keys are ignored) plus `--set name=value` overrides. Output: a table or `--json`, and with `--output`
an .npz of the ranked GraspSet arrays.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import yaml

from compass_grasp.config import config_from_flat, config_to_flat
from compass_grasp.grasp_set import GraspSet
from compass_grasp.planner import GraspDecision, plan_grasps
from compass_grasp.synthetic import four_object_scene


def _flatten(tree: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def load_settings(params_file: str | None, overrides: list[str]) -> dict[str, object]:
    """Flat grasp settings from a node parameter file (`grasp_node: ros__parameters:`) and name=value pairs."""
    known = config_to_flat()
    values: dict[str, object] = {}
    if params_file:
        tree = yaml.safe_load(Path(params_file).read_text()) or {}
        node = next(iter(tree.values()), {}) if isinstance(tree, dict) else {}
        if not isinstance(node, dict) or "ros__parameters" not in node:
            raise ValueError(f"{params_file}: expected '<node_name>: ros__parameters: ...'")
        values.update({k: v for k, v in _flatten(node["ros__parameters"]).items() if k in known})
    for item in overrides:
        name, sep, text = item.partition("=")
        if not sep or name not in known:
            raise ValueError(f"--set {item!r}: expected name=value with a grasp setting name (e.g. gripper.max_width)")
        values[name] = yaml.safe_load(text)
    return values


def _load_input(path: str, target: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray | None]:
    with np.load(path) as data:
        for key in ("points", "affordance", "instance"):
            if key not in data:
                raise ValueError(f"{path}: missing array '{key}' (have: {sorted(data.files)})")
        if target is None and "target_instance" in data:
            target = int(data["target_instance"])
        scene = data["scene_points"] if "scene_points" in data else None
        points, affordance, instance = data["points"], data["affordance"], data["instance"]
    if target is None:
        raise ValueError(f"{path}: no 'target_instance' array; pass --target")
    return points, affordance, instance, target, scene


def summary(decision: GraspDecision, top_k: int) -> dict[str, object]:
    """JSON-ready summary: status, reason, stats and the best `top_k` grasps (pose xyz + quaternion xyzw)."""
    g = decision.grasps[:top_k]
    poses = g.to_poses()
    return {
        "status": decision.status,
        "reason": decision.reason,
        "target_instance": decision.target_instance,
        "support_plane": None if decision.support_plane is None else decision.support_plane.tolist(),
        "stats": {k: v for k, v in decision.stats.items() if isinstance(v, int | float | bool | dict)},
        "grasps": [
            {
                "score": float(g.scores[k]),
                "grasp_score": float(g.grasp_scores[k]),
                "affordance": float(g.affordances[k]),
                "width": float(g.widths[k]),
                "depth": float(g.depths[k]),
                "pose": [float(v) for v in poses[k]],
            }
            for k in range(len(g))
        ],
    }


def main(argv: list[str] | None = None) -> int:
    """Run the command; returns the exit status (0, or 2 for bad input)."""
    parser = argparse.ArgumentParser(
        prog="compass-grasp-plan", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--input", help=".npz with points, affordance, instance [, target_instance, scene_points]")
    source.add_argument("--demo", action="store_true", help="synthetic 4-object scene, mug handle afforded")
    parser.add_argument("--target", type=int, help="target instance (overrides the file's target_instance)")
    parser.add_argument("--params-file", help="node parameter file, e.g. config/grasp_node.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a setting")
    parser.add_argument("--top-k", type=int, default=5, help="grasps listed (default 5)")
    parser.add_argument("--output", help="write the ranked grasps (GraspSet arrays) to this .npz")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    args = parser.parse_args(argv)
    try:
        config = config_from_flat(load_settings(args.params_file, args.set))
        if args.demo:
            scene = four_object_scene(2048)
            mug = scene.objects[0]
            affordance = np.zeros(len(scene.points))
            affordance[scene.instance == 0] = np.where(mug.part_mask("handle"), 1.0, 0.05)
            points, instance, target, scene_points = scene.points, scene.instance, 0, scene.scene_points
        else:
            points, affordance, instance, target, scene_points = _load_input(args.input, args.target)
        if args.demo and args.target is not None:
            target = args.target
        decision = plan_grasps(points, affordance, instance, target, scene_points, config)
    except (OSError, ValueError) as exc:
        print(f"compass-grasp-plan: error: {exc}", file=sys.stderr)
        return 2
    if args.output:
        np.savez(args.output, **{f.name: getattr(decision.grasps, f.name) for f in fields(GraspSet)})
    report = summary(decision, args.top_k)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(decision.reason)
        for k, grasp in enumerate(report["grasps"]):
            x, y, z = grasp["pose"][:3]
            print(
                f"  #{k}: score {grasp['score']:.3f} (confidence {grasp['grasp_score']:.3f} x affordance "
                f"{grasp['affordance']:.3f}) at ({x:.3f}, {y:.3f}, {z:.3f}) m, width {grasp['width'] * 100:.1f} cm"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
