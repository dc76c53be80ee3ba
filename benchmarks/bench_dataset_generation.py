"""Time benchmark generation per size and report disk size and counts.

Usage: .venv/bin/python benchmarks/bench_dataset_generation.py [--sizes tiny small] [--workers 2]
       [--out /tmp/compass_bench] [--existing data]   (--existing only reads manifests already generated)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from compass_perception.benchmark.generate import SIZES, generate


def _disk(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", default=["tiny", "small"], choices=sorted(SIZES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="/tmp/compass_bench", help="scratch directory for the generated sizes")
    ap.add_argument("--existing", default=None,
                    help="do not generate: report DIR/<size>/manifest.json of benchmarks generated before")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for size in args.sizes:
        if args.existing:
            root = Path(args.existing) / size
            m = json.loads((root / "manifest.json").read_text())
            wall = m["generation_seconds"]
        else:
            root = Path(args.out) / size
            t0 = time.perf_counter()
            m = generate(size, args.seed, root, workers=args.workers, progress=False)
            wall = time.perf_counter() - t0
        c = m["counts"]
        rows.append({"size": size, "seconds": round(wall, 1), "workers": m["workers"],
                     "disk_mb": round(_disk(root) / 1e6, 1), "compositions": c["compositions"],
                     "queries": c["queries"], "negatives": c["negatives"],
                     "ms_per_composition": round(1000 * wall / c["compositions"], 1)})
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'size':6s} {'seconds':>8s} {'workers':>7s} {'disk MB':>8s} {'comps':>6s} {'queries':>8s} "
          f"{'neg':>6s} {'ms/comp':>8s}")
    for r in rows:
        print(f"{r['size']:6s} {r['seconds']:8.1f} {r['workers']:7d} {r['disk_mb']:8.1f} {r['compositions']:6d} "
              f"{r['queries']:8d} {r['negatives']:6d} {r['ms_per_composition']:8.1f}")


if __name__ == "__main__":
    main()
