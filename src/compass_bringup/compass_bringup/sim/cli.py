"""compass-sim-grasp: execute the stack's chosen grasps in pybullet and measure whether they lift the intended object.

Scenes are the procedural benchmark's tabletop compositions (default) or objects drawn from a folder of
URDFs / meshes (--objects). Each trial renders RGB-D from the stack's camera model, runs the
compass-grasp-frame pipeline on one intent, and executes three grasps in physics: the stack's, the best
on the chosen object ignoring affordance, and the best anywhere. Results go to OUT/results.json, a
picture of every failed trial of the stack to OUT/failures/, and `--replay TRIAL` reruns one trial.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
from compass_perception.benchmark.real_objects import DEFAULT_ANNOTATIONS
from compass_perception.benchmark.vocabulary import CATEGORIES
from compass_perception.model.predictor import weights_sha256
from tqdm import tqdm

from compass_bringup.paths import config_file
from compass_bringup.pipeline import Pipeline, PipelineConfig
from compass_bringup.pipeline_cli import picture
from compass_bringup.sim.scenes import folder_scene, procedural_scene, scan_objects
from compass_bringup.sim.trial import run_trial, summarize

DEFAULT_PARAMS = config_file("stack.yaml")


def build_parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    p = argparse.ArgumentParser(prog="compass-sim-grasp", description=__doc__.split("\n\n")[0])
    p.add_argument("--trials", type=int, default=10, help="number of trials (scene, intent) to run (default 10)")
    p.add_argument("--seed", type=int, default=0, help="first scene seed; scenes use seed, seed+1, ... (default 0)")
    p.add_argument("--objects", type=Path, help="folder of objects (sub-folders with model.urdf or a mesh, or "
                   "loose .urdf/.obj/.ply/.stl files) instead of procedural scenes")
    p.add_argument("--annotations", type=Path, default=DEFAULT_ANNOTATIONS,
                   help="annotation file naming each --objects object's category and parts (default: the "
                   "benchmark's real_objects.json; objects it does not name are distractors)")
    p.add_argument("--n-objects", type=int, default=3, help="objects per --objects scene (default 3)")
    p.add_argument("--categories", nargs="+", metavar="CATEGORY",
                   help="with --objects: every scene's intended objects are of these categories (e.g. plate), "
                   "the other objects stand beside them as clutter")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS if DEFAULT_PARAMS.is_file() else None,
                   help="stack parameter file (default config/stack.yaml)")
    p.add_argument("--checkpoint", help="CompassNet checkpoint directory or shipped name (default: the params')")
    p.add_argument("--out", type=Path, default=Path("compass_sim_grasp_out"), help="output folder")
    p.add_argument("--replay", metavar="TRIAL", help="rerun one trial by its id (e.g. procedural-s3-i0) and "
                   "write its picture, whatever the outcome (pass the run's --objects, --n-objects and --categories)")
    p.add_argument("--no-pictures", action="store_true", help="do not write pictures of failed trials")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def trial_id(kind: str, seed: int, intent: int) -> str:
    """The id --replay takes."""
    return f"{kind}-s{seed}-i{intent}"


def parse_trial_id(text: str) -> tuple[str, int, int]:
    """(kind, seed, intent index) of a trial id; ValueError for anything else."""
    try:
        kind, s, i = text.rsplit("-", 2)
        if kind not in ("procedural", "folder") or s[0] != "s" or i[0] != "i":
            raise ValueError
        return kind, int(s[1:]), int(i[1:])
    except (ValueError, IndexError):
        raise ValueError(f"trial id {text!r} is not KIND-sSEED-iINTENT (e.g. procedural-s3-i0)") from None


def checkpoint_hash(name: str) -> str:
    """First 16 hex digits of the sha256 of a checkpoint's weights (path or shipped name)."""
    try:
        return weights_sha256(name or None)[:16]
    except OSError:  # no weights there
        return "unknown"


def provenance(config: PipelineConfig) -> dict:
    """Commit, checkpoint and machine load, for results files."""
    def git(*cmd: str) -> str:
        try:
            return subprocess.run(["git", *cmd], capture_output=True, text=True, cwd=Path(__file__).parent,
                                  check=False).stdout.strip()
        except OSError:
            return ""

    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = [ln.split(maxsplit=1)[1] for ln in git("status", "--porcelain", "--untracked-files=no").splitlines()]
    ckpt = config.affordance.checkpoint
    return {"commit": commit, "uncommitted_changes_in": dirty, "checkpoint": ckpt or "shipped default",
            "checkpoint_hash": checkpoint_hash(ckpt),
            "load_average_at_start": [round(v, 2) for v in os.getloadavg()], "cpu_count": os.cpu_count()}


def failure_picture(trial: dict, config: PipelineConfig, intr) -> np.ndarray:
    """The stack's view (affordance heat map, chosen gripper) beside physics at the moment the hand closed."""
    left = picture(trial["_frame"].rgb, intr, trial["_result"], trial["intent"], config)
    right = trial["_closing"]
    if right is None:  # nothing was executed: the scene, faded, with the reason
        right = (trial["_frame"].rgb // 2 + 127).astype(np.uint8)
        cv2.putText(right, "no grasp executed", (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    h = left.shape[0]
    right = cv2.resize(right, (right.shape[1] * h // right.shape[0], h))
    m = trial["methods"]["compass"]
    names = trial["scene"]["objects"]
    chose = names[m["chosen_object"]] if m["chosen_object"] >= 0 else "nothing"
    verdict = (f"{trial['id']}: intended {trial['intended_name']}, chose {chose}; "
               f"lifted={m['lifted_intended']} knocked={m['knocked_off']} status={trial['status']}")
    canvas = np.concatenate([left, right], axis=1).copy()
    cv2.putText(canvas, verdict[:110], (8, canvas.shape[0] - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    return canvas


def _scene(kind: str, seed: int, work: Path, entries, n_objects: int, categories: frozenset[str] | None = None):
    folder = work / f"{kind}_{seed}"
    if kind == "procedural":
        return procedural_scene(seed, folder)
    return folder_scene(seed, entries, folder, n_objects, categories=categories)


def run(args: argparse.Namespace) -> dict:
    """Run the trials (or the one --replay names); returns the results document."""
    config = PipelineConfig.from_params_file(args.params)
    if args.checkpoint:
        config = replace(config, affordance=replace(config.affordance, checkpoint=args.checkpoint))
    entries = scan_objects(args.objects, args.annotations) if args.objects else None
    kind = "folder" if entries else "procedural"
    categories = frozenset(args.categories) if args.categories else None
    if categories and kind != "folder":
        raise ValueError("--categories needs --objects (procedural scenes draw their own categories)")
    unknown = sorted(categories - set(CATEGORIES)) if categories else []
    if unknown:
        raise ValueError(f"unknown categories {unknown}; the vocabulary has {sorted(CATEGORIES)}")
    replay = parse_trial_id(args.replay) if args.replay else None
    if replay and replay[0] != kind:
        raise ValueError(f"trial {args.replay} is a {replay[0]} trial: " +
                         ("pass --objects" if replay[0] == "folder" else "drop --objects"))
    prov = provenance(config)  # at the start: the code that runs, not what was committed meanwhile
    pipeline = Pipeline(config)
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.no_pictures:
        (args.out / "failures").mkdir(exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="compass_sim_"))
    trials, seconds = [], []
    seed = replay[1] if replay else args.seed
    want = 1 if replay else args.trials
    bar = tqdm(total=want, desc="sim-grasp", unit="trial", disable=args.quiet)
    try:
        while len(trials) < want:
            t0 = time.perf_counter()
            scene = _scene(kind, seed, work, entries, args.n_objects, categories)
            indices = [replay[2]] if replay else range(len(scene.intents))
            if replay and replay[2] >= len(scene.intents):
                raise ValueError(f"scene {seed} has {len(scene.intents)} intents; {args.replay} does not exist")
            for k in indices:
                if len(trials) >= want:
                    break
                t = run_trial(scene, k, pipeline, seed, pictures=not args.no_pictures)
                t["id"] = trial_id(kind, seed, k)
                t["scene"] = scene.description
                if not args.no_pictures and (replay or not t["methods"]["compass"]["success"]):
                    name = args.out / "failures" / f"{t['id']}.png" if not replay else args.out / f"{t['id']}.png"
                    name.parent.mkdir(parents=True, exist_ok=True)
                    img = failure_picture(t, config, scene.intrinsics)
                    cv2.imwrite(str(name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                    t["picture"] = str(name)
                for key in [k2 for k2 in t if k2.startswith("_")]:
                    del t[key]
                seconds.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                t["seconds"] = round(seconds[-1], 2)
                trials.append(t)
                bar.update(1)
                ok = sum(x["methods"]["compass"]["success"] for x in trials)
                bar.set_postfix(intent_success=f"{ok}/{len(trials)}")
            scene.world.close()
            seed += 1
    finally:
        bar.close()
        shutil.rmtree(work, ignore_errors=True)
    doc = {"command": "compass-sim-grasp " + " ".join(sys.argv[1:]), **prov,
           "scenes": kind, "objects_folder": str(args.objects) if args.objects else None,
           "categories": sorted(categories) if categories else None,
           "seconds_per_trial": {"mean": round(float(np.mean(seconds)), 2), "max": round(float(np.max(seconds)), 2)},
           **summarize(trials), "trials_detail": trials}
    return doc


def print_summary(doc: dict) -> None:
    """The headline figures, one line per method."""
    print(f"{doc['trials']} trials ({doc['scenes']}), {doc['seconds_per_trial']['mean']} s per trial")
    for m, r in doc["overall"].items():
        print(f"  {m:16s} right object {r['right_object']['k']}/{r['right_object']['n']}  "
              f"grasp success | right object {r['grasp_success_given_right_object']['k']}/"
              f"{r['grasp_success_given_right_object']['n']}  intent success {r['intent_success']['k']}/"
              f"{r['intent_success']['n']}  wrong-object lifts {r['wrong_object_lifts']['k']}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-sim-grasp."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.trials < 1 or args.n_objects < 1:
        print("compass-sim-grasp: error: --trials and --n-objects must be >= 1", file=sys.stderr)
        return 2
    try:
        doc = run(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"compass-sim-grasp: error: {exc}", file=sys.stderr)
        return 2
    out = args.out / "results.json"
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print_summary(doc)
    print(f"results: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
