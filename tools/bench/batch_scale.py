#!/usr/bin/env python3
"""Wall time of ``ptmocap batch reprocess`` over an archive of studio takes against the number of
workers: a process pool of 1 and 2 (``-j``), and under ``mpirun -np R`` (R - 1 worker ranks, rank 0
schedules). One table: workers, wall seconds (the median of --repeats runs, each from scratch with
--force, the engines interleaved: every engine once, then again), speed-up over one worker, the CPU seconds of all the batch's processes (the work plus
the engine's overhead), the cores it got (CPU s / wall s), and the machine's load average before
the runs (others may be busy on it: the figures say how this machine did, not what the code can
do on idle cores).

The archive: --distinct takes recorded by the simulated studio (--seconds each, every frame),
each copied until there are --takes (copies are real takes; reprocessing a copy costs the same).

  PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/batch_scale.py
  ... --takes 20 --distinct 5 --seconds 4 --ranks 2,3,4,5 --repeats 3 [--work DIR] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _studio() -> str:
    exe = os.environ.get("PTM_STUDIO_BINARY") or shutil.which(
        "ptmocap-studio", path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    if not exe:
        sys.exit("batch_scale: ptmocap-studio not found (tools/setup.sh, or $PTM_STUDIO_BINARY)")
    return exe


def make_archive(root: Path, takes: int, distinct: int, seconds: float) -> list[Path]:
    """``takes`` take folders under root/archive, recorded once (root/archive/rec_*) if missing."""
    archive = root / "archive"
    recorded = []
    for i in range(distinct):
        d = archive / f"take{i:02d}"
        if not (d / "take.ptmt").is_file():
            shutil.rmtree(d, ignore_errors=True)
            r = subprocess.run([_studio(), "--quiet", "--seconds", str(seconds), "--every-frame",
                                "--no-stream", "--heads", "inprocess", "--take-dir", str(d)],
                               capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"batch_scale: recording {d} failed: {r.stderr.strip()}")
        recorded.append(d)
    for i in range(distinct, takes):
        d = archive / f"take{i:02d}"
        if not (d / "take.ptmt").is_file():
            shutil.copytree(recorded[i % distinct], d, dirs_exist_ok=True)
    return sorted(archive.glob("take*"))[:takes]


def run_batch(archive: Path, out: Path, launcher: list[str],
              jobs: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of all its processes) of one batch run from scratch."""
    cmd = [*launcher, sys.executable, "-m", "ptmocap", "batch", "reprocess", str(archive), "-o",
           str(out), "--force", "--quiet", *jobs]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        sys.exit(f"batch_scale: {' '.join(cmd)} failed:\n{r.stdout}{r.stderr}")
    return wall, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--takes", type=int, default=20)
    ap.add_argument("--distinct", type=int, default=5, help="takes recorded (the rest copies)")
    ap.add_argument("--seconds", type=float, default=4.0, help="length of each recorded take")
    ap.add_argument("--pool", default="1,2", help="process-pool sizes (-j)")
    ap.add_argument("--ranks", default="2,3,4,5", help="mpirun -np values (empty: none)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--work", help="keep the archive here (reused by the next run)")
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args()

    root = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="batch_scale_"))
    root.mkdir(parents=True, exist_ok=True)
    takes = make_archive(root, args.takes, args.distinct, args.seconds)
    archive = takes[0].parent
    from ptmocap.studio_take import read_studio_take

    frames = sum(len(read_studio_take(t).frames) for t in takes)
    load = os.getloadavg()
    configs = [(f"pool -j {j}", int(j), [], ["-j", j]) for j in args.pool.split(",") if j]
    mpirun = shutil.which("mpirun")
    if args.ranks and mpirun is None:
        print("batch_scale: mpirun not found: MPI rows left out", file=sys.stderr)
    elif args.ranks:
        configs += [(f"mpirun -np {r}", int(r) - 1,
                     [mpirun, "--oversubscribe", "--allow-run-as-root", "-np", r], [])
                    for r in args.ranks.split(",") if r]
    runs: list[list[tuple[float, float]]] = [[] for _ in configs]
    for _ in range(args.repeats):  # interleaved, so that a change of load hits every engine alike
        for i, (name, workers, launcher, jobs) in enumerate(configs):
            runs[i].append(run_batch(archive, root / "out", launcher, jobs))
    rows = []
    for (name, workers, _, _), got in zip(configs, runs):
        rows.append({"engine": name, "workers": workers,
                     "wall_s": statistics.median(w for w, _ in got),
                     "cpu_s": statistics.median(c for _, c in got), "walls_s": [w for w, _ in got]})
    base = next((r["wall_s"] for r in rows if r["workers"] == 1 and r["engine"].startswith("pool")),
                rows[0]["wall_s"])
    print(f"ptmocap batch reprocess: {len(takes)} takes ({args.distinct} recorded, "
          f"{args.seconds:g} s each, {frames} frames in all); {os.cpu_count()} cores, load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} before the runs; medians of {args.repeats} interleaved runs")
    print(f"{'engine':<16} {'workers':>7} {'wall s':>8} {'speed-up':>8} {'takes/s':>8} "
          f"{'CPU s':>7} {'cores':>6}")
    for r in rows:
        r["speedup"] = base / r["wall_s"]
        print(f"{r['engine']:<16} {r['workers']:>7} {r['wall_s']:>8.2f} {r['speedup']:>8.2f} "
              f"{len(takes) / r['wall_s']:>8.2f} {r['cpu_s']:>7.2f} "
              f"{r['cpu_s'] / r['wall_s']:>6.2f}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.json:
        Path(args.json).write_text(json.dumps({"takes": len(takes), "frames": frames,
                                               "load_before": load, "rows": rows}, indent=1))
    if not args.work:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
