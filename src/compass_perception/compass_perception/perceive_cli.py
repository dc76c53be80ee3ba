"""compass-perceive: the perception pipeline on one RGB(-D) frame from files (same core as the node)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml
from compass_common.camera import Intrinsics

from compass_perception.depth.sanity import check_depth_units
from compass_perception.depth.sensor import raw_depth_to_metres
from compass_perception.overlay import draw_overlay
from compass_perception.perception import (
    DEPTH_SOURCES,
    SEGMENTERS,
    Perceiver,
    PerceptionConfig,
    PerceptionResult,
    empty_result_warning,
    flatten_node_yaml,
)


def build_parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    parser = argparse.ArgumentParser(
        prog="compass-perceive",
        description="Segment objects in one colour (+ depth) frame and back-project them to per-object "
                    "camera-frame clouds. Prints a summary (or JSON) and writes an overlay PNG and the clouds.",
    )
    parser.add_argument("--color", required=True, type=Path, help="colour image (PNG/JPEG, read as RGB)")
    parser.add_argument("--depth", type=Path,
                        help="depth registered to colour: 16-bit PNG or .npy (uint16 or float); needed unless "
                             "--depth-source depth_anything")
    parser.add_argument("--intrinsics", nargs=4, type=float, required=True, metavar=("FX", "FY", "CX", "CY"),
                        help="pinhole intrinsics in pixels, OpenCV convention (pixel (u, v) centred at (u, v))")
    parser.add_argument("--depth-scale", type=float, default=None, metavar="S",
                        help="metres per depth unit (default 0.001 for integer depth, 1.0 for float depth)")
    parser.add_argument("--segmenter", choices=SEGMENTERS, default=None, help="segmentation backend")
    parser.add_argument("--depth-source", choices=DEPTH_SOURCES, default=None,
                        help="depth source (default sensor, i.e. --depth)")
    parser.add_argument("--params-file", type=Path, default=None,
                        help="a perception_node YAML (perception_node: ros__parameters: ...) to take settings "
                             "from, e.g. config/perception_node.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override one perception setting by its dotted name, value in YAML syntax, e.g. "
                             "--set grounded_sam.phrases='[knife, cup]' (repeatable)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    parser.add_argument("--out", type=Path, default=Path("compass_perceive_out"),
                        help="folder for overlay.png and objects.npz (default ./compass_perceive_out)")
    return parser


def load_settings(params_file: Path | None, overrides: list[str]) -> dict[str, object]:
    """Flat perception settings from a node parameter file plus NAME=VALUE overrides."""
    settings: dict[str, object] = {}
    if params_file is not None:
        settings.update(flatten_node_yaml(yaml.safe_load(params_file.read_text()), perception_only=True))
    for item in overrides:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        settings[name.strip()] = yaml.safe_load(value)
    return settings


def read_color(path: Path) -> np.ndarray:
    """RGB (H, W, 3) uint8 from an image file."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read colour image '{path}' (missing or not an image)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def read_depth(path: Path, scale: float | None) -> np.ndarray:
    """Metric depth (H, W) float32 (NaN invalid) from a 16-bit PNG or a .npy file.

    ValueError, naming the scale used and the likely fix, when no pixel is valid or the median valid
    depth is outside 0.1-10 m (depth/sanity.py).
    """
    if path.suffix.lower() == ".npy":
        if not path.is_file():
            raise ValueError(f"cannot read depth '{path}': no such file")
        raw = np.load(path, allow_pickle=False)
    else:
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise ValueError(f"cannot read depth image '{path}' (missing or not an image)")
        if raw.ndim == 3:
            raise ValueError(f"depth image '{path}' has {raw.shape[2]} channels; expected one (16-bit PNG)")
    depth = raw_depth_to_metres(raw, scale)
    used = scale if scale is not None else (0.001 if np.issubdtype(raw.dtype, np.integer) else 1.0)
    default = "" if scale is not None else f", the default for {raw.dtype}"
    assumed = f"--depth-scale {used:g} (metres per unit{default})"
    if not np.isfinite(depth).any():
        raise ValueError(f"depth '{path}' has no valid pixel (every value is 0 or NaN); with {assumed}: check "
                         "that it is the depth image and not empty")
    verdict = check_depth_units(depth)
    if not verdict.ok:
        inverted = 0.1 <= verdict.median_m / used**2 <= 10.0  # units per metre given (Open3D's depth_scale)
        if inverted and used != 1.0:
            fix = (f"; the scale looks inverted (--depth-scale is metres per unit, not units per metre as "
                   f"Open3D's depth_scale): try --depth-scale {1 / used:g}")
        elif verdict.likely != "unknown unit":
            fix = f"; try --depth-scale {used * verdict.fix_factor:g}"
        else:
            fix = "; pass the --depth-scale (metres per unit) that turns its values into metres"
        raise ValueError(f"depth '{path}' read with {assumed}: {verdict.message}{fix}")
    return depth


def check_frame(rgb: np.ndarray, depth: np.ndarray | None, intrinsics: tuple[float, float, float, float]
                ) -> Intrinsics:
    """The frame's Intrinsics; ValueError when depth and colour differ in size or intrinsics are unusable."""
    if depth is not None and depth.shape != rgb.shape[:2]:
        raise ValueError(f"depth is {depth.shape[1]}x{depth.shape[0]} but colour is {rgb.shape[1]}x{rgb.shape[0]}: "
                         "the depth must be registered to the colour image (same size, e.g. the driver's "
                         "aligned_depth_to_color stream)")
    fx, fy, cx, cy = intrinsics
    try:
        return Intrinsics(fx, fy, cx, cy, rgb.shape[1], rgb.shape[0])
    except ValueError as exc:
        raise ValueError(f"--intrinsics FX FY CX CY: {exc} (take them from the colour stream's CameraInfo K: "
                         "fx = K[0], fy = K[4], cx = K[2], cy = K[5])") from exc


def summary(result: PerceptionResult) -> dict[str, object]:
    """JSON-ready description of the objects and timings."""
    return {
        "objects": [
            {
                "instance_id": o.instance_id, "label": o.label, "score": round(o.score, 4),
                "bbox": list(o.bbox), "n_points": int(o.points.shape[0]), "n_mask_pixels": o.n_mask_pixels,
                "centroid": [round(float(c), 5) for c in o.centroid],
                "extent": [round(float(e), 4) for e in o.points.max(axis=0) - o.points.min(axis=0)],
            }
            for o in result.objects
        ],
        "scene_points": int(result.scene_points.shape[0]),
        "timings_ms": {k: round(v, 2) for k, v in result.timings.items()},
    }


def run(args: argparse.Namespace) -> dict[str, object]:
    """Load the frame, run the Perceiver, write the outputs; returns the summary."""
    settings = load_settings(args.params_file, args.set)
    if args.segmenter:
        settings["segmenter"] = args.segmenter
    if args.depth_source:
        settings["depth_source"] = args.depth_source
    config = PerceptionConfig.from_flat(settings)
    rgb = read_color(args.color)
    depth = read_depth(args.depth, args.depth_scale) if args.depth is not None else None
    intrinsics = check_frame(rgb, depth, tuple(args.intrinsics))
    perceiver = Perceiver(config)
    result = perceiver.process(rgb, depth, intrinsics)
    out = summary(result)
    warning = empty_result_warning(result, perceiver)
    out["warnings"] = [warning] if warning else []
    args.out.mkdir(parents=True, exist_ok=True)
    overlay_path = args.out / "overlay.png"
    cv2.imwrite(str(overlay_path), cv2.cvtColor(draw_overlay(rgb, result.objects), cv2.COLOR_RGB2BGR))
    arrays = {"scene_points": result.scene_points}
    for o in result.objects:
        arrays[f"object_{o.instance_id}_points"] = o.points
        arrays[f"object_{o.instance_id}_colors"] = o.colors
    np.savez_compressed(args.out / "objects.npz", **arrays)
    out["overlay"] = str(overlay_path)
    out["clouds"] = str(args.out / "objects.npz")
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-perceive."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out = run(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"compass-perceive: error: {exc}", file=sys.stderr)
        return 2
    for warning in out["warnings"]:
        print(f"compass-perceive: warning: {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{len(out['objects'])} object(s); overlay: {out['overlay']}; clouds: {out['clouds']}")
        for o in out["objects"]:
            size = " x ".join(f"{100 * e:.1f}" for e in o["extent"])
            print(f"  #{o['instance_id']} {o['label']} score {o['score']:.2f} bbox {o['bbox']} "
                  f"{o['n_mask_pixels']} mask pixels, {o['n_points']} points, size {size} cm, centroid {o['centroid']}")
        print("  timings (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in out["timings_ms"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
