"""`compass-dataset`: generate the benchmark, print its statistics, draw a query's ground truth."""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from compass_perception.benchmark.generate import SIZES, SPLITS, RealConfig, generate, split_stats
from compass_perception.benchmark.laso import SETTINGS, UP_AXES, import_laso, setting_warning


def stats(root: str | Path) -> dict:
    """Statistics of a generated benchmark (pairs, affordances, categories, counts per split)."""
    from compass_perception.benchmark.dataset import BenchmarkDir

    b = BenchmarkDir(root)
    comps = list(b.compositions.values())
    qs = b.queries
    pos = [q for q in qs if q["kind"] == "positive"]
    neg = len(qs) - len(pos)
    return {
        "root": str(b.root), "size": b.manifest["size"], "seed": b.manifest["seed"],
        "format_version": b.manifest["format_version"],
        "pairs": len({c["pair"] for c in comps}),
        "affordances": len({q["affordance"] for q in pos}),
        "categories": len({i["category"] for c in comps for i in c["instances"]}),
        "compositions": len(comps), "queries": len(qs), "negatives": neg,
        "negative_fraction": round(neg / len(qs), 4) if qs else 0.0,
        "instances_per_composition": dict(sorted(Counter(len(c["instances"]) for c in comps).items())),
        "queries_per_affordance": dict(sorted(Counter(q["affordance"] for q in pos).items())),
        "queries_by_source": dict(sorted(Counter(q["source"] for q in qs).items())),
        "queries_by_style": dict(sorted(Counter(q["style"] for q in qs).items())),
        "splits": split_stats(comps, qs),
        "generation_seconds": b.manifest.get("generation_seconds"),
        "disk_bytes": sum(p.stat().st_size for p in b.root.rglob("*") if p.is_file()),
    }


def show(root: str | Path, query_id: str, out: str | Path, view: str = "full") -> Path:
    """Write a PNG of the query's composition coloured by its ground truth, the query text in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from compass_perception.benchmark.dataset import BenchmarkDir

    b = BenchmarkDir(root)
    q = next((q for q in b.queries if q["id"] == query_id), None)
    if q is None:
        raise ValueError(f"no query {query_id!r} in {root}")
    comp = b.compositions[q["composition"]]
    arr = b.arrays(q["composition"])
    pre = "" if view == "full" else "pv_"
    pts = arr[pre + "points"].astype(np.float32)
    inst = arr[pre + "instance"].astype(int)
    gt = arr[pre + "gt"][q["region"]].astype(np.float32) if q["region"] >= 0 else np.zeros(len(pts), np.float32)
    order = np.argsort(gt)  # draw labelled points last so they stay visible
    fig = plt.figure(figsize=(12, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(pts[order, 0], pts[order, 1], pts[order, 2], c=gt[order], cmap="viridis", vmin=0, vmax=1, s=2)
    ext = (pts.max(0) - pts.min(0)).max() / 2
    mid = (pts.max(0) + pts.min(0)) / 2
    ax.set(xlim=(mid[0] - ext, mid[0] + ext), ylim=(mid[1] - ext, mid[1] + ext), zlim=(0, 2 * ext))
    ax.view_init(elev=35, azim=-60)
    ax.set_title("3D view")
    ax2 = fig.add_subplot(1, 2, 2)
    sc = ax2.scatter(pts[order, 0], pts[order, 1], c=gt[order], cmap="viridis", vmin=0, vmax=1, s=2)
    for k, i in enumerate(comp["instances"]):
        sel = inst == k
        if sel.any():
            c = pts[sel].mean(0)
            mark = " (target)" if k == q["target_instance"] else ""
            ax2.annotate(f"{k}: {i['category']}{mark}", c[:2], fontsize=8, color="red" if mark else "black")
    ax2.set_aspect("equal")
    ax2.set_title("top view (slot: category)")
    fig.colorbar(sc, ax=ax2, label="ground truth")
    target = (f"target: slot {q['target_instance']} {q['target_category']} {q['target_parts']} [{q['affordance']}]"
              if q["kind"] == "positive" else f"negative ({q['affordance']}): all-zero ground truth")
    fig.suptitle(f"{q['id']} ({q['split']}): \"{q['text']}\"\n{target}   pair {q['pair']}   view {view}",
                 fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="compass-dataset", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="generate a benchmark size into a directory")
    g.add_argument("--size", choices=sorted(SIZES), required=True)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", required=True, help="output directory (replaced if it holds a benchmark)")
    g.add_argument("--workers", type=int, default=None, help="processes (default: min(2, cores))")
    g.add_argument("--compositions", type=int, default=None, help="override the size's composition count")
    g.add_argument("--real-meshes", metavar="DIR",
                   help="folder of real meshes named by the annotation file (e.g. household/ and tools_parts/)")
    g.add_argument("--real-annotations", metavar="FILE",
                   help="annotation file: object -> mesh path, category, split, part rule (default: the "
                        "project's benchmark/real_objects.json)")
    g.add_argument("--real-split", choices=("train", "heldout"), default="train",
                   help="which annotated objects to use (heldout: evaluation only)")
    g.add_argument("--real-fraction", type=float, default=0.5,
                   help="probability that an instance of a category with real objects is a real one")
    g.add_argument("--real-only", action="store_true",
                   help="every instance real: pairs and distractors the real objects can fill; splits test_seen "
                        "and test_unseen only (the held-out real benchmark)")
    g.add_argument("--no-sensor-noise", action="store_true",
                   help="with --real-meshes: clean partial views (default: depth-camera noise, edge dropout, "
                        "quantisation)")
    g.add_argument("--shape-jitter", type=float, default=0.0, metavar="S",
                   help="deform every train-split instance smoothly (per-axis scale 1±S, taper ±S, shear ±S/4): "
                        "more shape variety per category for training; val and test shapes are kept "
                        "(default 0: none)")
    g.add_argument("--flat-bend", type=float, default=0.0, metavar="S",
                   help="thicken (height x U(1, 1+10S)) and bow (ends rise up to S x length) every flat procedural "
                        "train-split instance, as real cutlery and pliers lie on a table; val and test shapes are "
                        "kept (default 0: none)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("--json", action="store_true", help="print the manifest as JSON")
    s = sub.add_parser("stats", help="statistics of a generated benchmark")
    s.add_argument("dir")
    s.add_argument("--json", action="store_true", help="JSON output")
    w = sub.add_parser("show", help="PNG of one query's composition coloured by its ground truth")
    w.add_argument("dir")
    w.add_argument("--query", required=True, help="query id, e.g. q0000003")
    w.add_argument("--out", required=True, help="PNG path")
    w.add_argument("--view", choices=("full", "partial"), default="full")
    la = sub.add_parser("import-laso", help="convert a LASO release (Li et al., CVPR 2024) into this format, "
                        "for compass-train / compass-eval (docs/benchmark.md, LASO data)")
    la.add_argument("--laso", required=True, metavar="DIR",
                    help="one setting's release folder: anno_{train,val,test}.pkl, objects_{train,val,test}.pkl, "
                         "Affordance-Question.csv (splits whose pickles are absent are skipped)")
    la.add_argument("--setting", choices=SETTINGS, required=True,
                    help="which setting DIR holds: its test split becomes test_seen or test_unseen")
    la.add_argument("--out", required=True, help="output directory (replaced if it holds a benchmark)")
    la.add_argument("--up-axis", choices=UP_AXES, default="y",
                    help="the release clouds' up axis, turned to z (default y: the ShapeNet/PartNet convention)")
    la.add_argument("--no-progress", action="store_true", help="no progress bar")
    la.add_argument("--json", action="store_true", help="print the manifest as JSON")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the compass-dataset console script."""
    args = _parser().parse_args(argv)
    try:
        if args.cmd == "generate":
            real = None
            if args.real_meshes:
                real = RealConfig(str(Path(args.real_meshes).resolve()), args.real_split, args.real_fraction,
                                  args.real_only, sensor_noise=not args.no_sensor_noise,
                                  **({"annotations": str(Path(args.real_annotations).resolve())}
                                     if args.real_annotations else {}))
            elif args.real_only or args.real_annotations:
                raise ValueError("--real-only and --real-annotations need --real-meshes DIR")
            m = generate(args.size, args.seed, args.out, workers=args.workers, progress=not args.no_progress,
                         compositions=args.compositions, real=real, shape_jitter=args.shape_jitter,
                         flat_bend=args.flat_bend)
            if args.json:
                print(json.dumps(m, indent=1))
            else:
                c = m["counts"]
                print(f"wrote {args.out}: {c['compositions']} compositions, {c['queries']} queries "
                      f"({c['negatives']} negative), {c['pairs']} pairs, {c['affordances']} affordances, "
                      f"{c['categories']} categories in {m['generation_seconds']} s")
        elif args.cmd == "stats":
            st = stats(args.dir)
            if args.json:
                print(json.dumps(st, indent=1))
            else:
                print(f"{st['root']} (size {st['size']}, seed {st['seed']}): {st['compositions']} compositions, "
                      f"{st['queries']} queries, {st['negatives']} negatives ({100 * st['negative_fraction']:.1f}%), "
                      f"{st['pairs']} pairs, {st['affordances']} affordances, {st['categories']} categories, "
                      f"{st['disk_bytes'] / 1e6:.1f} MB")
                for sp in SPLITS:
                    d = st["splits"][sp]
                    print(f"  {sp:12s} {d['compositions']:6d} compositions {d['queries']:7d} queries "
                          f"{d['negatives']:6d} negatives  {d['pairs']} pairs")
        elif args.cmd == "import-laso":
            m = import_laso(args.laso, args.setting, args.out, args.up_axis, progress=not args.no_progress)
            warning = setting_warning(m)
            if warning:
                print(warning, file=sys.stderr)
            if args.json:
                print(json.dumps(m, indent=1))
            else:
                c = m["counts"]
                print(f"wrote {args.out}: {c['compositions']} shapes, {c['queries']} queries "
                      f"({', '.join(f'{k}: {v}' for k, v in m['settings']['splits'].items())}); outside the "
                      f"vocabulary (category label -1 / affordance index -1): categories "
                      f"{c['categories_outside_vocabulary'] or 'none'}, affordances "
                      f"{c['affordances_outside_vocabulary'] or 'none'}")
        else:
            print(show(args.dir, args.query, args.out, args.view))
    except (ValueError, FileNotFoundError) as e:
        print(f"compass-dataset: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
