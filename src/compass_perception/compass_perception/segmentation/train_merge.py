"""compass-train-merge: train the geometric segmenter's region-merge model on rendered clutter frames.

    compass-train-merge --meshes /path/to/data --out my_merge_model

Training frames are `clutter.render_clutter` piles (seeds from --first-seed, default 20000: no overlap
with the benchmark's validation seeds 0-99 or its frozen seeds 1000-1059) built from the procedural
library and, with --meshes, from half of the mesh folder's objects (those whose folder name hashes even;
the other half is never seen in training). For each frame the segmenter over-segments as it does at run
time, and every pair of adjacent regions is one example: positive when both regions are mostly the same
ground-truth object. The threshold is then chosen on the validation frames (seeds --val-first-seed on,
all meshes) as the one with the most frames free of merges and splits. The output folder holds
weights.npz, config.json (threshold, features, training record) and a model card, README.md; point
`geometric.merge_model` at it, or copy it over the packaged default.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import multiprocessing
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from compass_perception.clutter import ClutterFrame, find_meshes, render_clutter
from compass_perception.perception import Perceiver, PerceptionConfig
from compass_perception.segmentation.geometric import GeometricConfig, GeometricSegmenter
from compass_perception.segmentation.merging import FEATURES, MergeModel
from compass_perception.segmentation.scoring import score_frame, summarise


def training_meshes(meshes: list[Path]) -> list[Path]:
    """The half of the mesh files used for training frames: folder names whose CRC-32 is even."""
    return [m for m in meshes if zlib.crc32(m.parent.name.encode()) % 2 == 0]


def pair_examples(segmenter: GeometricSegmenter, frame: ClutterFrame) -> tuple[np.ndarray, np.ndarray]:
    """Features (M, F) of the frame's adjacent region pairs and labels (M,) 1 = one ground-truth object.

    A region stands for the object holding most of its grid points; pairs where neither region is
    mostly an object (both table or background) are left out.
    """
    segmenter.keep_pairs, segmenter.last_pairs = True, None
    segmenter.segment(frame.rgb, frame.depth_m, frame.intrinsics)
    if segmenter.last_pairs is None:
        columns = len(FEATURES) + (segmenter.boundary_model is not None)
        return np.zeros((0, columns), np.float32), np.zeros(0, np.float32)
    stride, labels, pairs, features = segmenter.last_pairs
    truth = frame.instance[::stride, ::stride].ravel().astype(np.int64)  # the grid's pixels
    majority = region_majority(labels, truth)
    x, y = majority[pairs[:, 0]], majority[pairs[:, 1]]
    use = (x >= 0) | (y >= 0)
    return features[use], ((x == y) & (x >= 0))[use].astype(np.float32)


def map_frames(fn, work: list, jobs: int) -> list:
    """[fn(job) for job in work] with a progress bar, in `jobs` spawned processes when jobs > 1 (same order)."""
    if jobs > 1:
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            return list(tqdm(pool.imap(fn, work), total=len(work), desc="training frames", unit="frame"))
    return [fn(job) for job in tqdm(work, desc="training frames", unit="frame")]


_SEGMENTER: list[GeometricSegmenter] = []  # one per process, built on first use


def _frame_pairs(job: tuple[int, list[Path], str]) -> tuple[np.ndarray, np.ndarray]:
    """pair_examples of the frame of seed job[0] from meshes job[1], boundary model job[2], in this process."""
    seed, meshes, boundary = job
    if not _SEGMENTER:
        _SEGMENTER.append(GeometricSegmenter(dataclasses.replace(GeometricConfig(), merge_model="",
                                                                 boundary_model=boundary)))
    return pair_examples(_SEGMENTER[0], render_clutter(seed, meshes))


def region_majority(labels: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per region label (max + 1,): the ground-truth id (>= 0 object, < 0 not) most of its points have."""
    n = int(labels.max(initial=-1)) + 1
    inside = labels >= 0
    ids, truth_ids = labels[inside], truth[inside]
    offset = int(-truth_ids.min(initial=0))
    width = int(truth_ids.max(initial=0)) + offset + 1
    counts = np.bincount(ids * width + truth_ids + offset, minlength=n * width).reshape(n, width)
    return np.where(counts.sum(axis=1) > 0, counts.argmax(axis=1) - offset, -9)


def fit(features: np.ndarray, labels: np.ndarray, hidden: int, epochs: int, seed: int,
        members: int = 5) -> MergeModel:
    """A merge model of `members` perceptrons fitted with Adam on binary cross-entropy.

    Member j starts from seed + j; the threshold is 0.5 until one is chosen on validation frames.
    """
    mean, std = features.mean(axis=0), features.std(axis=0) + 1e-6
    x = torch.from_numpy((features - mean) / std)
    y = torch.from_numpy(labels)
    fitted = []
    for member in range(members):
        torch.manual_seed(seed + member)
        net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], hidden), torch.nn.ReLU(),
                                  torch.nn.Linear(hidden, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, 1))
        optimiser = torch.optim.Adam(net.parameters(), 3e-3, weight_decay=1e-4)
        for _ in tqdm(range(epochs), desc=f"member {member + 1}/{members}", unit="epoch"):
            for idx in torch.randperm(len(x)).split(512):
                loss = torch.nn.functional.binary_cross_entropy_with_logits(net(x[idx])[:, 0], y[idx])
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
        fitted.append(tuple((m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
                            for m in net if isinstance(m, torch.nn.Linear)))
    return MergeModel(mean.astype(np.float32), std.astype(np.float32), tuple(fitted), 0.5)


def choose_threshold(model: MergeModel, seeds: range, meshes: list[Path], thresholds: list[float],
                     boundary_model: str = GeometricConfig.boundary_model) -> tuple[float, list[dict]]:
    """The threshold with the most clean validation frames (ties: most objects found), and the table of all."""
    perceiver = Perceiver(PerceptionConfig(geometric=dataclasses.replace(GeometricConfig(), merge_model="",
                                                                         boundary_model=boundary_model)))
    scores: dict[float, list] = {t: [] for t in thresholds}
    for seed in tqdm(seeds, desc="validation frames", unit="frame"):
        frame = render_clutter(seed, meshes)
        for t in thresholds:
            perceiver.segmenter.merge_model = dataclasses.replace(model, threshold=t)
            result = perceiver.process(frame.rgb, frame.depth_m, frame.intrinsics)
            scores[t].append(score_frame([o.mask for o in result.objects], frame.instance))
    table = [{"threshold": t, **summarise(s)} for t, s in scores.items()]
    best = max(table, key=lambda r: (r["clean_frame_share"], r["found_share"]))
    return float(best["threshold"]), table


def model_card(card: dict) -> str:
    """README.md of a trained merge model."""
    val = next(r for r in card["validation"] if r["threshold"] == card["threshold"])
    seeds = f"{card['seed']}-{card['seed'] + card['members'] - 1}"
    train = f"{card['first_seed']}-{card['first_seed'] + card['train_frames'] - 1}"
    val_seeds = f"{card['val_first_seed']}-{card['val_first_seed'] + card['val_frames'] - 1}"
    return f"""# Region-merge model of the geometric segmenter

Decides whether two adjacent over-segmented regions are one object (`compass_perception.segmentation.merging`).
The mean of {card["members"]} two-hidden-layer perceptrons ({card["hidden"]} units each, seeds {seeds}) over
{card.get("feature_count", len(FEATURES))} region-pair features (config.json lists them{card.get("boundary_note", "")}).

- **Trained by:** `{card["command"]}` at commit {card["commit"]} (MESHES: a folder of real meshes laid
  out as household/*/textured.obj and tools_parts/*/mesh.ply).
- **Training data:** {card["train_frames"]} rendered clutter frames (seeds {train}, 4-8 touching objects,
  RealSense-like depth noise), {card["train_mesh_files"]} of {card["mesh_files"]} mesh files plus the procedural
  library; {card["examples"]} region pairs, {100 * card["positive_share"]:.1f}% one object.
- **Weights:** weights.npz, sha256 {card["weights_sha256"]}.
- **Threshold:** {card["threshold"]}, chosen on {card["val_frames"]} validation frames (seeds {val_seeds}, all mesh
  files) by the share of frames with no merge and no split: {100 * val["clean_frame_share"]:.1f}% there,
  {val["objects_found"]}/{val["objects"]} objects found, mean IoU of matched objects {val["mean_iou_matched"]:.3f}.
- **Limits:** trained on rendered frames only; the features are geometric and colour statistics, nothing
  about object categories. Frames unlike the renderer's (another camera, lighting or table) may be served
  worse; the command renders its own frames, so retraining adapts it to other meshes (--meshes), not to
  another camera.
"""


def main(argv: list[str] | None = None) -> int:
    """Render training frames, fit the model, choose its threshold on validation frames, write the folder."""
    p = argparse.ArgumentParser(prog="compass-train-merge", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--meshes", type=Path, default=None,
                   help="data folder with household/*/textured.obj and tools_parts/*/mesh.ply (default: "
                   "procedural objects only)")
    p.add_argument("--out", type=Path, required=True, help="output folder (weights.npz, config.json, README.md)")
    p.add_argument("--frames", type=int, default=1200, help="training frames (default 1200)")
    p.add_argument("--first-seed", type=int, default=20000, help="first training frame seed (default 20000)")
    p.add_argument("--val-frames", type=int, default=100, help="validation frames for the threshold (default 100)")
    p.add_argument("--val-first-seed", type=int, default=0, help="first validation frame seed (default 0)")
    p.add_argument("--thresholds", type=float, nargs="+", default=[0.5, 0.6, 0.7, 0.8, 0.9],
                   help="candidate thresholds (default 0.5 0.6 0.7 0.8 0.9)")
    p.add_argument("--hidden", type=int, default=32, help="hidden units per layer (default 32)")
    p.add_argument("--epochs", type=int, default=60, help="passes over the examples (default 60)")
    p.add_argument("--members", type=int, default=5, help="perceptrons trained from successive seeds whose "
                   "probabilities are averaged (default 5)")
    p.add_argument("--seed", type=int, default=0, help="initialisation and shuffling seed")
    p.add_argument("--jobs", type=int, default=1, help="processes rendering training frames (default 1)")
    p.add_argument("--boundary-model", default=GeometricConfig.boundary_model,
                   help="the segmenter's boundary network while training (geometric.boundary_model: \"default\" = "
                   f"the shipped one, a folder, \"\" = none; default {GeometricConfig.boundary_model!r})")
    args = p.parse_args(argv)
    if min(args.frames, args.val_frames, args.epochs, args.hidden, args.members, args.jobs) < 1:
        p.error("--frames, --val-frames, --epochs, --hidden, --members and --jobs must be >= 1")
    if not all(0.0 < t < 1.0 for t in args.thresholds):
        p.error("--thresholds must lie in (0, 1)")
    meshes = find_meshes(args.meshes) if args.meshes else []
    if args.meshes and not meshes:
        p.error(f"no household/*/textured.obj or tools_parts/*/mesh.ply under {args.meshes}")
    train_meshes = training_meshes(meshes)
    # the code that runs is the code at the start (a commit made during the run is not it)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or "unknown"
    started = time.time()
    work = [(seed, train_meshes, args.boundary_model)
            for seed in range(args.first_seed, args.first_seed + args.frames)]
    chunks = map_frames(_frame_pairs, work, args.jobs)
    features = np.concatenate([c[0] for c in chunks])
    labels = np.concatenate([c[1] for c in chunks])
    if len(np.unique(labels)) < 2:
        raise SystemExit("compass-train-merge: the training frames gave region pairs of one class only; "
                         "render more frames (--frames)")
    print(f"[train-merge] {len(labels)} region pairs from {args.frames} frames, {100 * labels.mean():.1f}% one "
          f"object ({time.time() - started:.0f} s)", flush=True)
    model = fit(features, labels, args.hidden, args.epochs, args.seed, args.members)
    val_seeds = range(args.val_first_seed, args.val_first_seed + args.val_frames)
    threshold, table = choose_threshold(model, val_seeds, meshes, sorted(args.thresholds), args.boundary_model)
    for row in table:
        print(f"[train-merge] threshold {row['threshold']}: clean frames {100 * row['clean_frame_share']:.1f}%, "
              f"found {row['objects_found']}/{row['objects']}, merges in {row['frames_with_merge']} frames, "
              f"splits in {row['frames_with_split']}", flush=True)
    given = list(sys.argv[1:] if argv is None else argv)
    if args.meshes:  # the card names the mesh folder by role, not by this machine's path
        given = ["MESHES" if Path(v) == args.meshes else v for v in given]
    card = {"command": " ".join(["compass-train-merge", *given]),
            "commit": commit, "hidden": args.hidden, "epochs": args.epochs, "seed": args.seed,
            "members": args.members, "boundary_model": args.boundary_model,
            "train_frames": args.frames, "first_seed": args.first_seed, "mesh_files": len(meshes),
            "train_mesh_files": len(train_meshes), "examples": int(len(labels)),
            "positive_share": float(labels.mean()), "feature_count": int(features.shape[1]),
            "boundary_note": "; the last is the boundary network's, checkpoints/region_boundary"
            if features.shape[1] > len(FEATURES) else "",
            "val_frames": args.val_frames,
            "val_first_seed": args.val_first_seed, "validation": table}
    final = dataclasses.replace(model, threshold=threshold)
    final.save(args.out, card)
    digest = hashlib.sha256((args.out / "weights.npz").read_bytes()).hexdigest()
    (args.out / "README.md").write_text(model_card({**card, "threshold": threshold, "weights_sha256": digest}))
    print(f"[train-merge] threshold {threshold} chosen on validation; wrote {args.out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
