"""compass-eval: evaluate a CompassNet checkpoint on a benchmark split.

Positives (queries some object satisfies): aIoU, AUC, SIM, MAE (LASO/IAGNet definitions, from
compass_perception.metrics) and target-instance accuracy; negatives (no object fits): abstention
accuracy and false activation; plus a per-affordance table. Evaluates at
train.eval_points_per_object (2048) points per object unless --points says otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Subset
from tqdm import tqdm

from compass_perception import metrics
from compass_perception.model.configuration_compassnet import VIEWS, save_config
from compass_perception.model.modeling_compassnet import (
    AFFORDANCE,
    CONFIG_FILE,
    LENGTHS,
    NEGATIVE,
    TARGET_INSTANCE,
    CompassNet,
    CompassNetOutput,
)
from compass_perception.model.predictor import weights_sha256

SPLITS = ("train", "val", "test_seen", "test_unseen")


def accumulate(acc: metrics.MetricAccumulator, out: CompassNetOutput, batch: dict) -> None:
    """Add one batch's samples to `acc` (metrics from compass_perception.metrics), by affordance."""
    aff = out.affordance.cpu().numpy()
    gt_all = batch[AFFORDANCE].cpu().numpy()
    lengths = batch[LENGTHS].tolist() if LENGTHS in batch else [aff.shape[1]] * aff.shape[0]
    names = batch.get("affordance_name") or [""] * aff.shape[0]
    styles = batch.get("style") or [""] * aff.shape[0]
    categories = batch.get("target_category") or [""] * aff.shape[0]
    for b, n in enumerate(lengths):
        acc.add(
            aff[b, :n],
            gt_all[b, :n],
            negative=bool(batch[NEGATIVE][b]),
            target_instance=int(batch[TARGET_INSTANCE][b]),
            pred_target_instance=int(out.target_instance[b]),
            best_instance=int(out.best_instance[b]),
            affordance=names[b],
            style=styles[b],
            category=categories[b],
            max_affordance=float(out.max_affordance[b]),
        )


def _finite(x: object) -> object:
    """NaN -> None so the JSON is strict."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def summarise(acc: metrics.MetricAccumulator) -> dict:
    """Overall figures, per-affordance and per-target-category tables (positives) and the per-style one."""
    res = acc.summary()
    for table, key in (("per_affordance", "affordance"), ("per_category", "category")):
        res[table] = {
            name: {k: v for k, v in row.items() if k not in ("abstention_accuracy", "false_activation", "n_negative")}
            for name, row in acc.breakdown(key).items()
            if row["n_positive"] > 0
        }
    res["per_style"] = acc.breakdown("style")
    return _finite(res)


def with_intents(queries: list[dict], path: str | Path, seed: int = 0) -> tuple[list[dict], int]:
    """`queries` with their texts replaced by written intents of the same meaning (compass-eval --intents).

    Each query gets one intent of its (target category, affordance) (a negative: of its absent category's,
    or a written negative; see training.intent_bank), drawn from the query id, and that intent's style.
    Queries no written intent means are left out; returns (queries, how many were left out).
    """
    from compass_perception.training.intent_bank import IntentBank

    bank = IntentBank(path, rate=1.0, evaluation=None)
    out, left = [], 0
    for q in queries:
        pool = bank.pool(q)
        if not pool:
            left += 1
            continue
        e = pool[int(np.random.default_rng([seed, int(q["id"].lstrip("q"))]).integers(len(pool)))]
        out.append({**q, "text": e["text"], "style": e["style"]})
    return out, left


def choose_threshold(max_affordance: np.ndarray, negative: np.ndarray, right: np.ndarray,
                     min_abstention: float | None = None) -> dict:
    """The abstention threshold on max affordance for one split's samples.

    It maximises the mean of target-instance accuracy (positives: not abstaining and `right`, the top
    instance is the target) and abstention accuracy (negatives) over a 0.02-0.98 grid. With
    `min_abstention` it instead maximises target-instance accuracy among the thresholds whose abstention
    accuracy is at least that (an operating point with a floor on abstention), and falls back to the
    balanced rule when none reaches it (`rule` says which applied).
    When several thresholds tie (a split the model separates cleanly, as val usually is: it shares the
    training phrasings), the middle one is taken: the largest margin to both classes, where the lowest
    would sit against the negatives and the highest against the positives.
    """
    m, neg, ok = np.asarray(max_affordance, float), np.asarray(negative, bool), np.asarray(right, bool)
    table, scores = [], []
    for thr in np.round(np.linspace(0.02, 0.98, 49), 4):
        pos_acc = float((ok[~neg] & (m[~neg] >= thr)).mean()) if (~neg).any() else float("nan")
        neg_acc = float((m[neg] < thr).mean()) if neg.any() else float("nan")
        scores.append(float(np.nanmean([pos_acc, neg_acc])))
        table.append((float(thr), pos_acc, neg_acc))
    rule, score = "balanced", scores
    if min_abstention is not None and any(na >= min_abstention for _, _, na in table):
        rule = f"best target accuracy with abstention >= {min_abstention:g}"
        score = [pa if na >= min_abstention else -1.0 for _, pa, na in table]
    best_score = max(score)
    tied = [i for i, sc in enumerate(score) if sc >= best_score - 1e-9]
    pick = tied[len(tied) // 2]
    return {"abstain_threshold": table[pick][0], "balanced_accuracy": scores[pick],
            "tied_thresholds": [table[i][0] for i in tied], "rule": rule, "sweep": table}


@torch.no_grad()
def calibrate_abstention(model: CompassNet, loader: DataLoader, progress: bool = True,
                         min_abstention: float | None = None) -> dict:
    """Pick head.abstain_threshold on a held-out split (val) with choose_threshold's rule."""
    model.eval()
    max_aff, negative, ranked = [], [], []
    for batch in tqdm(loader, disable=not progress, desc="calibrate", dynamic_ncols=True):
        out = model.predict(batch)
        max_aff += out.max_affordance.tolist()
        negative += batch[NEGATIVE].tolist()
        ranked += (out.best_instance == batch[TARGET_INSTANCE].to(out.best_instance.device)).tolist()
    return choose_threshold(np.asarray(max_aff), np.asarray(negative, bool), np.asarray(ranked, bool),
                            min_abstention)


@torch.no_grad()
def evaluate(model: CompassNet, loader: DataLoader, progress: bool = True) -> dict:
    """Run the model over a loader and summarise."""
    model.eval()
    acc = metrics.MetricAccumulator()
    t0 = time.time()
    for batch in tqdm(loader, disable=not progress, desc="eval", dynamic_ncols=True):
        accumulate(acc, model.predict(batch), batch)
    res = summarise(acc)
    res["wall_s"] = round(time.time() - t0, 1)
    return res


def build_parser() -> argparse.ArgumentParser:
    """CLI of compass-eval."""
    p = argparse.ArgumentParser(prog="compass-eval", description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="checkpoint dir (runs/NAME/final)")
    p.add_argument("--text-path", help="local text encoder dir of a checkpoint trained with text.kind hf")
    p.add_argument("--data", required=True, help="benchmark root")
    p.add_argument("--split", default="test_unseen", choices=SPLITS)
    p.add_argument("--points", type=int, help="points per object (default: the config's eval_points_per_object)")
    p.add_argument("--view", choices=VIEWS,
                   help="default: the config's train.view (perceived: the partial view as the perception stage "
                        "hands it over, without the table band and flying pixels)")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument(
        "--max-samples", type=int, help="evaluate N evenly spaced samples of the split (same subset every run)"
    )
    p.add_argument(
        "--calibrate", action="store_true",
        help="choose head.abstain_threshold on this split (use val) and write it into the checkpoint's config",
    )
    p.add_argument(
        "--min-abstention", type=float, metavar="A",
        help="with --calibrate: the threshold with the best target accuracy among those whose abstention "
        "accuracy is at least A (e.g. 0.9) instead of the best balanced accuracy",
    )
    p.add_argument(
        "--sweep", action="store_true",
        help="print target-instance and abstention accuracy at every threshold of the calibration grid, to "
        "choose an operating point (compassnet node parameter abstain_threshold); changes nothing",
    )
    p.add_argument(
        "--intents", metavar="FILE",
        help="replace every query's text by a written intent of the same meaning from FILE (e.g. the frozen "
        "evaluation intents, benchmark/people_intents.json); queries none means are left out and counted",
    )
    p.add_argument("--threads", type=int, help="torch CPU threads")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", help="also write the JSON result to this file")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-eval."""
    args = build_parser().parse_args(argv)
    if args.calibrate and args.sweep:
        print("compass-eval: --calibrate and --sweep are exclusive", file=sys.stderr)
        return 2
    if args.min_abstention is not None and (not args.calibrate or not 0 < args.min_abstention < 1):
        print("compass-eval: --min-abstention needs --calibrate and a value between 0 and 1", file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    from compass_perception.benchmark.dataset import CompassDataset, collate

    try:
        model = CompassNet.from_pretrained(args.checkpoint, text_path=args.text_path)
        t = model.experiment.train
        points = args.points or t.eval_points_per_object
        view = args.view or t.view
        ds = CompassDataset(Path(args.data), args.split, points_per_object=points, view=view, seed=t.seed)
        left_out = 0
        if args.intents:
            ds.queries, left_out = with_intents(ds.queries, args.intents, t.seed)
            if not ds.queries:
                raise ValueError(f"no query of {args.split} has a written intent in {args.intents}")
    except (ValueError, FileNotFoundError) as exc:
        print(f"compass-eval: {exc}", file=sys.stderr)
        return 2
    if args.max_samples and args.max_samples < len(ds):
        ds = Subset(ds, np.linspace(0, len(ds) - 1, args.max_samples).round().astype(int).tolist())
    loader = DataLoader(ds, batch_size=args.batch_size, collate_fn=collate)
    if args.sweep:
        table = calibrate_abstention(model, loader, progress=not args.no_progress)["sweep"]
        res = {"checkpoint": str(args.checkpoint), "split": args.split, "n_samples": len(ds), "view": view,
               "checkpoint_threshold": model.cfg.head.abstain_threshold,
               "sweep": [{"threshold": t, "target_accuracy": pa, "abstention_accuracy": na} for t, pa, na in table]}
        if args.out:
            Path(args.out).write_text(json.dumps(res, indent=1))
        if args.json:
            print(json.dumps(res))
        else:
            print(f"{'threshold':>9} {'target':>7} {'abstain':>7}   (checkpoint: {res['checkpoint_threshold']})")
            for t, pa, na in table:
                print(f"{t:9.2f} {pa:7.3f} {na:7.3f}")
        return 0
    if args.calibrate:
        if args.split.startswith("test"):
            print("compass-eval: calibrate on val (or train), never on a test split", file=sys.stderr)
            return 2
        res = calibrate_abstention(model, loader, progress=not args.no_progress, min_abstention=args.min_abstention)
        exp = model.experiment
        old = exp.model.head.abstain_threshold
        exp.model.head.abstain_threshold = res["abstain_threshold"]
        save_config(exp, Path(args.checkpoint) / CONFIG_FILE)
        res.update(previous_threshold=old, checkpoint=str(args.checkpoint), split=args.split, n_samples=len(ds))
        if args.out:
            Path(args.out).write_text(json.dumps(res, indent=1))
        print(json.dumps(res) if args.json else f"abstain_threshold {old} -> {res['abstain_threshold']} "
              f"({res['rule']}; balanced accuracy {res['balanced_accuracy']:.3f} on {args.split})")
        return 0
    res = evaluate(model, loader, progress=not args.no_progress)
    res.update(
        checkpoint=str(args.checkpoint), split=args.split, points_per_object=points, view=view,
        fusion=model.cfg.fusion, intents=args.intents, left_out_without_intent=left_out,
        threshold=model.cfg.head.abstain_threshold, data=str(args.data),
        checkpoint_sha256=weights_sha256(args.checkpoint),
    )
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1))
    if args.json:
        print(json.dumps(res))
    else:
        for key in ("aiou", "auc", "sim", "mae", "target_instance_accuracy", "choice_accuracy", "abstention_accuracy",
                    "false_activation"):
            val = res.get(key)
            print(f"{key:>22}: {'n/a' if val is None else f'{val:.4f}'}")
        print(f"{'affordance':>12} {'n':>5} {'aIoU':>7} {'AUC':>7} {'SIM':>7} {'MAE':>7} {'target':>7}")
        for name, r in res["per_affordance"].items():
            keys = ("aiou", "auc", "sim", "mae", "target_instance_accuracy")
            vals = [r[k] if r[k] is not None else float("nan") for k in keys]
            print(f"{name:>12} {r['n_positive']:>5} " + " ".join(f"{v:7.3f}" for v in vals))
    return 0


if __name__ == "__main__":
    sys.exit(main())
