"""compass-train: train CompassNet (or a baseline/ablation config) on the Compass benchmark.

The paper's recipe: AdamW + warm-up/cosine schedule, module-specific learning rates (ICI 3e-4, BCR 1e-4,
text encoder 1e-6 when unfrozen), gradient clipping 1.0 (backbones) and 5.0 (auxiliary modules).
Runs on the CPU, on CUDA when present, and under torchrun (DistributedDataParallel, gloo or nccl)
without code changes. Writes to --out: train.log-friendly metrics.jsonl, curve.png, checkpoint/
(resumable: model + trainer_state.pt), final/ (model.safetensors + config.yaml).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset, DistributedSampler, Subset
from tqdm import tqdm

from compass_perception.model.configuration_compassnet import ExperimentConfig, load_config
from compass_perception.model.modeling_compassnet import CompassNet

STATE_FILE = "trainer_state.pt"


PACKAGE_DIR = Path(__file__).resolve().parents[1]


def resolve_resource(path: str) -> Path:
    """A config path as given when it exists, else relative to the compass_perception package.

    So a recipe can name the shipped `checkpoints/...` and `benchmark/...` files from any working directory.
    """
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    inside = PACKAGE_DIR / p
    if inside.exists():
        return inside
    raise FileNotFoundError(f"{path} exists neither as given nor inside {PACKAGE_DIR}")


def seed_everything(seed: int) -> None:
    """Seed python and torch (the benchmark dataset draws from its own seeded generators)."""
    random.seed(seed)
    torch.manual_seed(seed)


def setup_distributed() -> tuple[int, int, torch.device]:
    """(rank, world_size, device) from torchrun's environment; single process when it is absent."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    cuda = torch.cuda.is_available()
    if world > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if cuda else "gloo")
    if cuda:
        torch.cuda.set_device(local)
        return (dist.get_rank() if world > 1 else 0), world, torch.device("cuda", local)
    return (dist.get_rank() if world > 1 else 0), world, torch.device("cpu")


def build_optimizer(model: CompassNet, cfg: ExperimentConfig) -> torch.optim.Optimizer:
    """AdamW with one parameter group per role (lr by module, as in the paper)."""
    t = cfg.train
    lrs = {"backbone": t.lr_ici, "ici": t.lr_ici, "bcr": t.lr_bcr, "text": t.lr_text}
    groups = [
        {"params": ps, "lr": lrs[name], "name": name} for name, ps in model.parameter_groups().items() if ps
    ]
    return torch.optim.AdamW(groups, weight_decay=t.weight_decay)


def bank_weights(train_set: Dataset, n_texts: int, bank_share: float) -> list[float]:
    """Per-text warm-start weights: the bank's texts (last in intents()) share `bank_share`, the rest 1 - it."""
    bank = getattr(train_set, "bank", None)
    if bank is None:
        raise ValueError("train.intent_bank_weight needs a training set with a written intent bank (train.intents)")
    nb = len(bank.intents()[0])
    nq = n_texts - nb
    if nb == 0 or nq <= 0:
        return [1.0] * n_texts
    return [(1.0 - bank_share) / nq] * nq + [bank_share / nb] * nb


def cosine_lambda(total: int, warmup: int) -> Callable[[int], float]:
    """Linear warm-up then cosine decay to 0 over `total` steps."""

    def f(step: int) -> float:
        if step < warmup:
            return (step + 1) / max(1, warmup)
        return 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warmup) / max(1, total - warmup))))

    return f


def clip_gradients(model: CompassNet, cfg: ExperimentConfig) -> dict[str, float]:
    """Clip backbone (point + text encoders) at clip_backbone and everything else at clip_auxiliary."""
    groups = model.parameter_groups()
    backbone = groups["backbone"] + groups["text"]
    aux = groups["ici"] + groups["bcr"]
    return {
        "gn_backbone": float(torch.nn.utils.clip_grad_norm_(backbone, cfg.train.clip_backbone)),
        "gn_aux": float(torch.nn.utils.clip_grad_norm_(aux, cfg.train.clip_auxiliary)),
    }


def plot_curve(log_path: Path, png_path: Path) -> None:
    """Training-curve PNG (loss terms vs step, validation loss) from metrics.jsonl."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    train = [r for r in rows if r.get("kind") == "train"]
    val = [r for r in rows if r.get("kind") == "val"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for key in ("loss", "focal", "dice", "grp", "tg", "tp", "inst"):
        pts = [(r["step"], r[key]) for r in train if key in r]
        if pts:
            ax[0].plot(*zip(*pts, strict=True), label=key, linewidth=1)
    ax[0].set_xlabel("step")
    ax[0].set_title("training losses")
    ax[0].legend()
    if val:
        for key in ("val_loss", "val_aiou"):
            pts = [(r["step"], r[key]) for r in val if key in r]
            if pts:
                ax[1].plot(*zip(*pts, strict=True), marker="o", label=key)
        ax[1].legend()
    ax[1].set_xlabel("step")
    ax[1].set_title("validation")
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)


@torch.no_grad()
def validate(model: CompassNet, loader: DataLoader) -> dict[str, float]:
    """Mean validation loss and a quick aIoU/abstention estimate (training resolution)."""
    from compass_perception.metrics import MetricAccumulator
    from compass_perception.training.evaluate import accumulate, summarise

    model.eval()
    losses, acc = [], MetricAccumulator()
    for batch in loader:
        out = model._run(batch)
        loss, _ = model.compute_loss(out, batch)
        losses.append(float(loss))
        accumulate(acc, model._outputs(out), batch)
    model.train()
    summary = summarise(acc)
    res = {"val_loss": float(np.mean(losses))}
    for key in ("aiou", "target_instance_accuracy", "abstention_accuracy"):
        if summary.get(key) is not None:
            res[f"val_{key}"] = summary[key]
    return res


def save_checkpoint(
    model: CompassNet, cfg: ExperimentConfig, opt: torch.optim.Optimizer, sched: Any, step: int, epoch: int, out: Path
) -> None:
    """checkpoint/: model dir + trainer_state.pt (optimizer, schedule, counters, RNG) for --resume."""
    ck = out / "checkpoint"
    model.save_pretrained(ck, cfg)
    state = {
        "optimizer": opt.state_dict(),
        "scheduler": sched.state_dict(),
        "step": step,
        "epoch": epoch,
        "torch_rng": torch.get_rng_state(),
    }
    tmp = ck / (STATE_FILE + ".tmp")
    torch.save(state, tmp)
    tmp.replace(ck / STATE_FILE)


def train(
    cfg: ExperimentConfig,
    train_set: Dataset,
    val_set: Dataset | None,
    out: Path,
    collate_fn: Callable,
    resume: bool = False,
    progress: bool = True,
    val_collate: Callable | None = None,
) -> Path:
    """Train and return the final model directory (out/final). Works under torchrun (DDP)."""
    rank, world, device = setup_distributed()
    t = cfg.train
    seed_everything(t.seed + rank)
    out.mkdir(parents=True, exist_ok=True)
    model = CompassNet(cfg.model).to(device)
    if t.freeze_intent_classifier:
        if model.match is None or not cfg.model.head.match_categories:
            raise ValueError("train.freeze_intent_classifier needs head.intent_match and head.match_categories")
        model.match.text_category.requires_grad_(False)  # out of the optimizer; the warm start still fits it
    opt = build_optimizer(model, cfg)
    sampler = DistributedSampler(train_set, world, rank, shuffle=True, seed=t.seed) if world > 1 else None
    gen = torch.Generator().manual_seed(t.seed)
    loader = DataLoader(
        train_set,
        batch_size=t.batch_size,
        shuffle=sampler is None,
        sampler=sampler,
        collate_fn=collate_fn,
        num_workers=t.num_workers,
        drop_last=len(train_set) >= t.batch_size * world,
        generator=gen if sampler is None else None,
    )
    steps_per_epoch = max(1, len(loader))
    total = t.epochs * steps_per_epoch if t.max_steps is None else min(t.max_steps, t.epochs * steps_per_epoch)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, cosine_lambda(total, min(t.warmup_steps, total // 10 + 1)))
    step, start_epoch = 0, 0
    ck = out / "checkpoint"
    if resume and (ck / STATE_FILE).is_file():
        state = torch.load(ck / STATE_FILE, map_location="cpu", weights_only=True)  # no pickled code
        # into the model just built from this run's config (its text encoder path, not the checkpoint's)
        model.load_weights(ck)
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        step, start_epoch = int(state["step"]), int(state["epoch"])
        torch.set_rng_state(state["torch_rng"])
        if rank == 0:
            print(f"resumed from {ck} at step {step} (epoch {start_epoch})", file=sys.stderr)
    if step == 0 and t.init_from:
        model.load_weights(resolve_resource(t.init_from))
        if rank == 0:
            print(f"initialised from {t.init_from}", file=sys.stderr)
    if step == 0 and t.intent_warm_start_steps > 0 and cfg.model.head.intent_match and cfg.model.head.match_categories:
        intents = getattr(train_set, "intents", None)
        if intents is None:
            raise ValueError(f"train.intent_warm_start_steps needs a training set with intents(); "
                             f"{type(train_set).__name__} has none (set it to 0)")
        texts, labels = intents()
        weights = None if t.intent_bank_weight is None else bank_weights(train_set, len(texts), t.intent_bank_weight)
        if rank == 0:
            print(f"intent classifier warm start: encoding {len(set(texts))} distinct texts of {len(texts)} "
                  "training intents" + ("" if weights is None else
                                        f", written bank weighing {t.intent_bank_weight:.2f} of the loss"),
                  file=sys.stderr)
        acc = model.warm_start_intent_classifier(texts, labels, steps=t.intent_warm_start_steps,
                                                 progress=progress and rank == 0, weights=weights)
        if rank == 0:
            print(f"intent classifier warm start: {t.intent_warm_start_steps} steps, training accuracy {acc:.3f}",
                  file=sys.stderr)
    ddp = DistributedDataParallel(model, find_unused_parameters=True) if world > 1 else None
    run = ddp if ddp is not None else model
    log_path = out / "metrics.jsonl"
    val_loader = None
    if val_set is not None and rank == 0:
        n_val = min(len(val_set), t.val_max_samples)
        spaced = np.linspace(0, len(val_set) - 1, n_val).round().astype(int).tolist()
        val_loader = DataLoader(Subset(val_set, spaced), batch_size=16, collate_fn=val_collate or collate_fn)
    model.train()
    bar = tqdm(total=total, initial=step, disable=not progress or rank != 0, desc="train", dynamic_ncols=True)
    t0 = time.time()
    epoch = start_epoch
    done = step >= total
    while not done:
        if sampler is not None:
            sampler.set_epoch(epoch)
        gen.manual_seed(t.seed + epoch)
        if hasattr(train_set, "set_epoch"):
            train_set.set_epoch(epoch)  # fresh point draws per epoch (CompassDataset)
        skip = step - epoch * steps_per_epoch  # batches of this epoch already done before a resume
        if not 0 <= skip < steps_per_epoch:  # resumed with another loader (batching changed): start afresh
            skip = 0
        for i, batch in enumerate(loader):
            if i < skip:
                continue
            loss, logs = run(batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            logs.update(clip_gradients(model, cfg))
            opt.step()
            sched.step()
            step += 1
            bar.update(1)
            bar.set_postfix(loss=f"{logs['loss']:.3f}")
            if rank == 0 and (step % t.log_every == 0 or step == total):
                row = {"kind": "train", "step": step, "epoch": epoch, "time_s": round(time.time() - t0, 2)}
                row.update({g["name"] + "_lr": g["lr"] for g in opt.param_groups})
                row.update(logs)
                with log_path.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
            if rank == 0 and step % t.checkpoint_every_steps == 0:
                save_checkpoint(model, cfg, opt, sched, step, epoch, out)
            if step >= total:
                done = True
                break
        epoch += 1
        if rank == 0:
            if val_loader is not None and (epoch % t.val_every_epochs == 0 or done):
                row = {"kind": "val", "step": step, "epoch": epoch, **validate(model, val_loader)}
                with log_path.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
                bar.write(json.dumps(row))
            save_checkpoint(model, cfg, opt, sched, step, epoch if not done else epoch, out)
    bar.close()
    final = out / "final"
    if rank == 0:
        model.save_pretrained(final, cfg)
        if log_path.is_file():
            plot_curve(log_path, out / "curve.png")
        (out / "train_summary.json").write_text(
            json.dumps({"steps": step, "epochs": epoch, "world_size": world, "wall_s": round(time.time() - t0, 1)})
        )
    if world > 1:
        dist.barrier()
        dist.destroy_process_group()
    return final


def build_parser() -> argparse.ArgumentParser:
    """CLI of compass-train."""
    p = argparse.ArgumentParser(prog="compass-train", description=__doc__.split("\n")[0])
    p.add_argument("--config", required=True, help="YAML with model: and train: sections")
    p.add_argument("--data", required=True, help="benchmark root (compass-dataset generate --out DIR)")
    p.add_argument("--out", required=True, help="run directory (created)")
    p.add_argument("--epochs", type=int, help="override train.epochs")
    p.add_argument("--max-steps", type=int, help="override train.max_steps")
    p.add_argument("--seed", type=int, help="override train.seed")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="any config override")
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint")
    p.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's choice)")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-train."""
    args = build_parser().parse_args(argv)
    overrides = list(args.set)
    for key, val in (("epochs", args.epochs), ("max_steps", args.max_steps), ("seed", args.seed)):
        if val is not None:
            overrides.append(f"train.{key}={val}")
    try:
        cfg = load_config(args.config, overrides)
    except ValueError as exc:
        print(f"compass-train: {exc}", file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    from compass_perception.benchmark.dataset import CompassDataset, collate

    root = Path(args.data)
    if not root.is_dir():
        print(f"compass-train: data dir {root} not found (make one with compass-dataset generate)", file=sys.stderr)
        return 2
    t = cfg.train
    if t.queries_per_composition > 0:
        from compass_perception.training.multiquery import CompositionQueries, collate_multi

        bank = None
        if t.intents:
            from compass_perception.training.intent_bank import IntentBank

            bank = IntentBank(resolve_resource(t.intents), t.intent_rate)
        train_set = CompositionQueries(
            root, "train", t.points_per_object, t.queries_per_composition, view=t.view, seed=t.seed, bank=bank,
            augment_scale=t.augment_scale, augment_jitter=t.augment_jitter,
        )
        train_collate = collate_multi
    else:
        train_set = CompassDataset(root, "train", points_per_object=t.points_per_object, view=t.view, seed=t.seed)
        train_collate = collate
    try:
        val_set = CompassDataset(root, "val", points_per_object=t.points_per_object, view=t.view, seed=t.seed)
    except (FileNotFoundError, ValueError):
        val_set = None
    final = train(
        cfg, train_set, val_set, Path(args.out), train_collate, resume=args.resume, progress=not args.no_progress,
        val_collate=collate,
    )
    if int(os.environ.get("RANK", "0")) == 0:
        print(json.dumps({"final": str(final)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
