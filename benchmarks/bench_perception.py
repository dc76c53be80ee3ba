"""Per-stage latency of the perception pipeline (depth, segmentation, back-projection, sampling, scene).

Frames are rendered table scenes (open3d RaycastingScene, four objects) at --width x --height.
Paths:
  geometric  sensor depth + geometric segmenter (the weight-free default);
  learned    Depth Anything + Grounded-SAM with tiny random checkpoints (pipeline overhead only), or,
             with --full-size, randomly initialised models of the real architectures (GroundingDINO-T,
             SAM ViT-B, Depth Anything V2-Small at their default input sizes): same compute as the real
             weights, so the timings stand for the real models' cost on this machine.
Models are written with save_pretrained into a temporary folder and loaded through the production code.

Example: OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_perception.py --paths geometric learned
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))

from compass_perception.depth.depth_anything import DepthAnythingSettings  # noqa: E402
from compass_perception.perception import STAGES, Perceiver, PerceptionConfig  # noqa: E402
from compass_perception.segmentation.grounded_sam import GroundedSamConfig  # noqa: E402
from unit.perception.perception_synthetic import render_table_scene  # noqa: E402
from unit.perception.perception_tiny_models import (  # noqa: E402
    bert_vocab_file,
    save_tiny_depth_anything,
    save_tiny_grounding_dino,
    save_tiny_sam,
)

PHRASES = ("box", "cylinder", "ball")


def save_full_size(root: Path) -> dict[str, Path]:
    """Random-weight GroundingDINO-T, SAM ViT-B and Depth Anything V2-Small (metric) with default processors."""
    import shutil

    import torch
    from transformers import (
        BertTokenizerFast,
        DepthAnythingConfig,
        DepthAnythingForDepthEstimation,
        DPTImageProcessor,
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessor,
        GroundingDinoProcessor,
        SamConfig,
        SamModel,
        SamProcessor,
    )

    torch.manual_seed(0)
    paths = {k: root / k for k in ("gdino", "sam", "depth")}
    paths["gdino"].mkdir(parents=True)
    shutil.copy(bert_vocab_file(), paths["gdino"] / "vocab.txt")
    GroundingDinoForObjectDetection(GroundingDinoConfig()).save_pretrained(paths["gdino"])
    GroundingDinoProcessor(image_processor=GroundingDinoImageProcessor(),
                           tokenizer=BertTokenizerFast.from_pretrained(paths["gdino"])).save_pretrained(paths["gdino"])
    SamModel(SamConfig()).save_pretrained(paths["sam"])
    from transformers import SamImageProcessor

    SamProcessor(image_processor=SamImageProcessor()).save_pretrained(paths["sam"])
    # Depth Anything V2-Small: DINOv2-S backbone, features 64, metric head (indoor max 20 m).
    from transformers import Dinov2Config

    backbone = Dinov2Config(image_size=518, hidden_size=384, num_attention_heads=6, out_indices=[3, 6, 9, 12],
                            apply_layernorm=True, reshape_hidden_states=False)
    config = DepthAnythingConfig(backbone_config=backbone, neck_hidden_sizes=[48, 96, 192, 384],
                                 fusion_hidden_size=64, head_hidden_size=32, depth_estimation_type="metric",
                                 max_depth=20)
    DepthAnythingForDepthEstimation(config).save_pretrained(paths["depth"])
    DPTImageProcessor(size={"height": 518, "width": 518}, keep_aspect_ratio=True, ensure_multiple_of=14,
                      do_pad=False, resample=3).save_pretrained(paths["depth"])
    return paths


def learned_config(paths: dict[str, Path], device: str) -> PerceptionConfig:
    """Grounded-SAM + Depth Anything with thresholds at 0 so SAM decodes up to max_detections boxes."""
    return PerceptionConfig(
        segmenter="grounded_sam", depth_source="depth_anything",
        grounded_sam=GroundedSamConfig(grounding_dino_path=str(paths["gdino"]), sam_path=str(paths["sam"]),
                                       phrases=PHRASES, box_threshold=0.0, text_threshold=0.0,
                                       max_detections=8, min_mask_pixels=1, device=device),
        depth_anything=DepthAnythingSettings(depth_anything_path=str(paths["depth"]), device=device),
    )


def run(perceiver: Perceiver, frame, repeats: int, warmup: int, name: str, use_sensor_depth: bool) -> dict:
    """Timings (ms) per stage over repeats: p50, p90, mean; plus objects found."""
    depth = frame.depth if use_sensor_depth else None
    for _ in range(warmup):
        perceiver.process(frame.rgb, depth, frame.intrinsics)
    rows, n_objects = [], []
    for _ in tqdm(range(repeats), desc=name, file=sys.stderr, leave=False):
        result = perceiver.process(frame.rgb, depth, frame.intrinsics)
        rows.append(result.timings)
        n_objects.append(len(result.objects))
    keys = [f"{s}_ms" for s in STAGES] + ["total_ms"]
    stats = {k: {"p50": float(np.percentile([r[k] for r in rows], 50)),
                 "p90": float(np.percentile([r[k] for r in rows], 90)),
                 "mean": float(np.mean([r[k] for r in rows]))} for k in keys}
    return {"path": name, "repeats": repeats, "objects": int(np.median(n_objects)), "stages": stats}


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=720)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--paths", nargs="+", choices=["geometric", "learned"], default=["geometric", "learned"])
    parser.add_argument("--full-size", action="store_true",
                        help="learned path with random-weight full-size architectures (slow on CPU)")
    parser.add_argument("--device", default="cpu", help="torch device of the learned path (cpu, cuda)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of a table")
    parser.add_argument("--out", type=Path, default=None,
                        help="also write the JSON document (with commit and command) here")
    args = parser.parse_args(argv)

    frame = render_table_scene(args.width, args.height)
    report = {"frame": f"{args.width}x{args.height}", "machine": platform.processor() or platform.machine(),
              "cpus": os.cpu_count(), "omp_threads": os.environ.get("OMP_NUM_THREADS"),
              "load_before": round(os.getloadavg()[0], 2), "results": []}
    if "geometric" in args.paths:
        report["results"].append(run(Perceiver(PerceptionConfig()), frame, args.repeats, args.warmup,
                                     "geometric", use_sensor_depth=True))
    if "learned" in args.paths:
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            if args.full_size:
                paths = save_full_size(root)
            else:
                paths = {"gdino": save_tiny_grounding_dino(root / "gdino"), "sam": save_tiny_sam(root / "sam"),
                         "depth": save_tiny_depth_anything(root / "depth")}
            name = "learned-full-size-random" if args.full_size else "learned-tiny"
            report["results"].append(run(Perceiver(learned_config(paths, args.device)), frame, args.repeats,
                                         args.warmup, name, use_sensor_depth=False))
    report["load_after"] = round(os.getloadavg()[0], 2)
    if args.out:
        import subprocess

        report["commit"] = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                                          text=True).stdout.strip()
        report["command"] = " ".join(["python", *sys.argv])
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"frame {report['frame']}, {report['cpus']} CPUs, OMP_NUM_THREADS={report['omp_threads']}, "
          f"1-min load average {report['load_before']} before, {report['load_after']} after")
    header = f"{'path':26s} {'objects':>7s} " + " ".join(f"{s:>15s}" for s in [*STAGES, "total"])
    print(header + "\n" + "-" * len(header))
    for res in report["results"]:
        cells = [f"{res['stages'][f'{s}_ms']['p50']:7.1f}/{res['stages'][f'{s}_ms']['p90']:<7.1f}"
                 for s in [*STAGES, "total"]]
        print(f"{res['path']:26s} {res['objects']:7d} " + " ".join(f"{c:>15s}" for c in cells))
    print("cells: p50/p90 milliseconds over", args.repeats, "frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
