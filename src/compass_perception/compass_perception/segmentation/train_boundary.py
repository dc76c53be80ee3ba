"""compass-train-boundary: train the geometric segmenter's boundary network on rendered clutter frames.

    compass-train-boundary --meshes /path/to/data --out my_boundary_model

Training frames are `clutter.render_clutter` piles (seeds from --first-seed, default 20000, as
compass-train-merge: no overlap with the validation seeds 0-199 or the frozen seeds 1000-1059) built from
the procedural library and, with --meshes, from the half of the mesh folder's objects compass-train-merge
trains on. For each frame the segmenter computes its grid as at run time (`boundary.boundary_inputs`), and
every right and down pair of neighbouring object points is one example: one object or not, from the
ground-truth instances. The output folder holds model.safetensors, config.json and a model card,
README.md; point `geometric.boundary_model` at it (and train a merge model with it, compass-train-merge),
or copy it over the packaged default. The model card records the wall time (22 minutes for the shipped
one on two cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from compass_perception.clutter import find_meshes, render_clutter
from compass_perception.segmentation.boundary import (
    INPUTS,
    OBJECT_CHANNEL,
    BoundaryModel,
    BoundaryNet,
    boundary_loss,
    edge_targets,
)
from compass_perception.segmentation.geometric import GeometricConfig, GeometricSegmenter
from compass_perception.segmentation.train_merge import map_frames, training_meshes


def frame_example(seed: int, meshes: list[Path]) -> tuple[np.ndarray, np.ndarray]:
    """The segmenter's network input (7, h, w) float16 for frame `seed` and its ground truth (h, w) int8."""
    segmenter = GeometricSegmenter(dataclasses.replace(GeometricConfig(), merge_model="", boundary_model=""))
    segmenter.keep_inputs = True
    frame = render_clutter(seed, meshes)
    segmenter.segment(frame.rgb, frame.depth_m, frame.intrinsics)
    if segmenter.last_inputs is None:  # no table or no object point: nothing to learn from
        return np.zeros((0,), np.float16), np.zeros((0,), np.int8)
    stride, inputs = segmenter.last_inputs
    truth = frame.instance[::stride, ::stride][: inputs.shape[1], : inputs.shape[2]]
    return inputs.astype(np.float16), np.clip(truth, -2, 127).astype(np.int8)


def _example(job: tuple[int, list[Path]]) -> tuple[np.ndarray, np.ndarray]:
    return frame_example(*job)


def render_examples(seeds: range, meshes: list[Path], jobs: int) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (N, 7, h, w) and ground truth (N, h, w) of the frames that have any object point."""
    done = [d for d in map_frames(_example, [(seed, meshes) for seed in seeds], jobs) if d[0].ndim == 3]
    shape = done[0][0].shape
    done = [d for d in done if d[0].shape == shape]  # one camera: every grid is the same size
    return np.stack([d[0] for d in done]), np.stack([d[1] for d in done])


def fit(inputs: np.ndarray, truth: np.ndarray, width: int, steps: int, batch: int, lr: float,
        seed: int) -> tuple[BoundaryNet, list[float]]:
    """A BoundaryNet trained with AdamW and a one-cycle schedule on random batches, mirrored at random."""
    torch.manual_seed(seed)
    net = BoundaryNet(width)
    optimiser = torch.optim.AdamW(net.parameters(), lr, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, lr, total_steps=steps, pct_start=0.1)
    x_all, t_all = torch.from_numpy(inputs), torch.from_numpy(truth)
    losses = []
    bar = tqdm(range(steps), desc="boundary net", unit="step")
    for _ in bar:
        pick = torch.randint(0, len(x_all), (batch,))
        x, t = x_all[pick].float(), t_all[pick].long()
        if torch.rand(()) < 0.5:  # a mirrored table is as likely
            x, t = x.flip(-1), t.flip(-1)
        loss = boundary_loss(net(x), t, x[:, OBJECT_CHANNEL] > 0.5)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        schedule.step()
        losses.append(float(loss.detach()))
        bar.set_postfix(loss=f"{np.mean(losses[-50:]):.3f}")
    return net.eval(), losses


def edge_accuracy(net: BoundaryNet, inputs: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """On held-out frames: the share of one-object pairs kept (p >= 0.5) and of two-object pairs cut."""
    kept = cut = n_same = n_diff = 0
    with torch.inference_mode():
        for x, t in zip(inputs, truth, strict=True):
            x_t = torch.from_numpy(x[None]).float()
            p = torch.sigmoid(net(x_t))
            targets = edge_targets(torch.from_numpy(t[None]).long(), x_t[:, OBJECT_CHANNEL] > 0.5)
            for prob, (target, mask) in zip((p[:, 0, :, :-1], p[:, 1, :-1, :]), targets, strict=True):
                same, pr = target[mask] > 0.5, prob[mask]
                kept += int((pr[same] >= 0.5).sum())
                cut += int((pr[~same] < 0.5).sum())
                n_same += int(same.sum())
                n_diff += int((~same).sum())
    return {"one_object_pairs_kept": kept / max(n_same, 1), "two_object_pairs_cut": cut / max(n_diff, 1),
            "one_object_pairs": n_same, "two_object_pairs": n_diff}


def model_card(card: dict) -> str:
    """README.md of a trained boundary model."""
    train = f"{card['first_seed']}-{card['first_seed'] + card['train_frames'] - 1}"
    check = card["check"]
    return f"""# Boundary network of the geometric segmenter

For every pair of neighbouring grid points, the probability that both lie on one object
(`compass_perception.segmentation.boundary`): a three-level U-Net of width {card["width"]} over
{len(INPUTS)} input channels (config.json lists them), {card["parameters"]} parameters.

- **Trained by:** `{card["command"]}` at commit {card["commit"]} (MESHES: a folder of real meshes laid
  out as household/*/textured.obj and tools_parts/*/mesh.ply).
- **Training data:** {card["train_frames"]} rendered clutter frames (seeds {train}, 4-8 touching objects,
  RealSense-like depth noise), {card["train_mesh_files"]} of {card["mesh_files"]} mesh files plus the procedural
  library; {card["steps"]} steps of {card["batch"]} frames, AdamW at {card["lr"]} (one-cycle), pairs on two objects
  weighted 10x.
- **Held-out check:** on the last {card["check_frames"]} training-seed frames, never trained on:
  {100 * check["one_object_pairs_kept"]:.1f}% of the {check["one_object_pairs"]} one-object pairs kept and
  {100 * check["two_object_pairs_cut"]:.1f}% of the {check["two_object_pairs"]} two-object pairs cut at p = 0.5.
- **Weights:** model.safetensors, sha256 {card["weights_sha256"]}.
- **Use:** `geometric.boundary_cut` (chosen on the validation frames, docs/perception.md) and the merge
  model, trained with this network in place (compass-train-merge), decide with it.
- **Limits:** trained on rendered frames only (flat-shaded colours, the renderer's noise model); a real
  camera's textures and lighting are out of its training distribution.
"""


def main(argv: list[str] | None = None) -> int:
    """Render training frames, fit the network, check it on held-out frames, write the folder."""
    p = argparse.ArgumentParser(prog="compass-train-boundary", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--meshes", type=Path, default=None,
                   help="data folder with household/*/textured.obj and tools_parts/*/mesh.ply (default: "
                   "procedural objects only)")
    p.add_argument("--out", type=Path, required=True, help="output folder (model.safetensors, config.json, README.md)")
    p.add_argument("--frames", type=int, default=1200, help="training frames (default 1200)")
    p.add_argument("--check-frames", type=int, default=50,
                   help="frames after the training ones for the held-out check (default 50)")
    p.add_argument("--first-seed", type=int, default=20000, help="first training frame seed (default 20000)")
    p.add_argument("--steps", type=int, default=1200, help="optimiser steps (default 1200)")
    p.add_argument("--batch", type=int, default=8, help="frames per step (default 8)")
    p.add_argument("--width", type=int, default=12, help="channels of the first level (default 12)")
    p.add_argument("--lr", type=float, default=2e-3, help="peak learning rate (default 2e-3)")
    p.add_argument("--jobs", type=int, default=2, help="processes rendering frames (default 2)")
    p.add_argument("--threads", type=int, default=2, help="torch threads for training (default 2)")
    p.add_argument("--seed", type=int, default=0, help="initialisation and batch seed")
    args = p.parse_args(argv)
    if min(args.frames, args.check_frames, args.steps, args.batch, args.width, args.jobs, args.threads) < 1:
        p.error("--frames, --check-frames, --steps, --batch, --width, --jobs and --threads must be >= 1")
    if not args.lr > 0:
        p.error("--lr must be > 0")
    meshes = find_meshes(args.meshes) if args.meshes else []
    if args.meshes and not meshes:
        p.error(f"no household/*/textured.obj or tools_parts/*/mesh.ply under {args.meshes}")
    train_meshes = training_meshes(meshes)
    torch.set_num_threads(args.threads)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or "unknown"
    started = time.time()
    seeds = range(args.first_seed, args.first_seed + args.frames + args.check_frames)
    inputs, truth = render_examples(seeds, train_meshes, args.jobs)
    n_train = len(inputs) - args.check_frames
    if n_train < 1:
        raise SystemExit("compass-train-boundary: too few frames with objects; render more (--frames)")
    print(f"[train-boundary] {n_train} training and {args.check_frames} check frames ({time.time() - started:.0f} s)",
          flush=True)
    net, losses = fit(inputs[:n_train], truth[:n_train], args.width, args.steps, args.batch, args.lr, args.seed)
    check = edge_accuracy(net, inputs[n_train:], truth[n_train:])
    print(f"[train-boundary] held-out frames: {100 * check['one_object_pairs_kept']:.1f}% of one-object pairs kept, "
          f"{100 * check['two_object_pairs_cut']:.1f}% of two-object pairs cut", flush=True)
    given = list(sys.argv[1:] if argv is None else argv)
    if args.meshes:  # the card names the mesh folder by role, not by this machine's path
        given = ["MESHES" if Path(v) == args.meshes else v for v in given]
    card = {"command": " ".join(["compass-train-boundary", *given]), "commit": commit, "width": args.width,
            "parameters": sum(p.numel() for p in net.parameters()), "steps": args.steps, "batch": args.batch,
            "lr": args.lr, "seed": args.seed, "train_frames": n_train, "first_seed": args.first_seed,
            "check_frames": args.check_frames, "mesh_files": len(meshes), "train_mesh_files": len(train_meshes),
            "final_loss": float(np.mean(losses[-50:])), "check": check, "wall_s": round(time.time() - started)}
    model = BoundaryModel(net, card)
    model.save(args.out)
    digest = hashlib.sha256((args.out / "model.safetensors").read_bytes()).hexdigest()
    (args.out / "README.md").write_text(model_card({**card, "weights_sha256": digest}))
    print(f"[train-boundary] wrote {args.out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
