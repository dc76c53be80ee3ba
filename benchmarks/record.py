r"""Run a benchmark command and store its JSON result with where it came from.

    .venv/bin/python benchmarks/record.py --out benchmarks/results/grasp_speed.json -- \
        .venv/bin/python benchmarks/bench_grasp.py --json
    .venv/bin/python benchmarks/record.py --out benchmarks/results/completion_views.json \
        --written /tmp/cv.json -- .venv/bin/python benchmarks/bench_completion_views.py --out /tmp/cv.json

The command prints one JSON value (or, with --written, writes it to that file). The stored file is
{"result": that value, "provenance": {"commit", "modified_files" (tracked files that differ from the
commit), "command", "load_average_1min" before and after, "cpus", "wall_s"}}; benchmarks/render_docs.py
reads "result".
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git(*args: str) -> str:
    """Output of a git command in the repository ('' when git is unavailable)."""
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.rstrip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="JSON file to write")
    p.add_argument("--written", type=Path, help="read the result from this file the command writes, not stdout")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- then the command, which prints one JSON value")
    args = p.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd:
        p.error("give the command after --")
    load0, t0 = os.getloadavg()[0], time.time()
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        print(run.stderr[-4000:], file=sys.stderr)
        print(f"record: {shlex.join(cmd)} exited with {run.returncode}; nothing written", file=sys.stderr)
        return run.returncode
    try:
        result = json.loads(args.written.read_text() if args.written else run.stdout)
    except (OSError, json.JSONDecodeError):
        print(f"record: {shlex.join(cmd)} gave no JSON result; nothing written", file=sys.stderr)
        return 2
    dirty = [line[3:] for line in git("status", "--porcelain", "--untracked-files=no").splitlines()]
    provenance = {"commit": git("rev-parse", "HEAD"), "modified_files": dirty,
                  "command": shlex.join(cmd), "load_average_1min": round(load0, 2),
                  "load_average_1min_after": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
                  "wall_s": round(time.time() - t0, 1)}
    Path(args.out).write_text(json.dumps({"result": result, "provenance": provenance}, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
