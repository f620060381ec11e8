#!/usr/bin/env python3
"""Part searches on 2 threads against 1, one frame at a time (``Labeler.label``), on the real takes.

For each take: fit as ``label_accuracy.py`` does, make test frames the same way (dropout, ghosts,
noise), and label them one by one with

  1thr      threads=1
  spin      threads=2, parallel_min_us=0: the pool for every frame, workers spinning between
            frames for pool_spin_us (100 us)
  sleep     threads=2, parallel_min_us=0, pool_spin_us=0: workers asleep between frames (woken
            by each frame)
  default   threads=2 with the default options (adaptive: the pool only for frames of
            >= parallel_min_us that come back to back)

The labelers take turns (``--rounds`` times each, interleaved, so a slow spell of a shared
machine falls on all of them), and the columns are 1thr's median C++ time per frame over the
others'. ``--gap-ms`` sleeps between frames: 3.8 is a 262 fps camera (the studio's cadence).
One run: the ratios move by 0.1-0.3 between runs on a noisy 2-core VM.

  PYTHONPATH=build/dev/python:python .venv/bin/python tools/bench/label_threads.py [--gap-ms 3.8]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import label_accuracy as la  # noqa: E402

CONFIGS = {
    "1thr": dict(threads=1),
    "spin": dict(threads=2, parallel_min_us=0),
    "sleep": dict(threads=2, parallel_min_us=0, pool_spin_us=0),
    "default": dict(threads=2),
}


def measure(take_name: str, frames: int, rounds: int, gap_s: float, seed: int = 0) -> dict:
    from ptmocap.label import Labeler
    from ptmocap.model_fit import fit_model

    take, seg, pts = la.load(take_name)
    fit_frames, test_frames = la.split_frames(pts, take.rate)
    picked = test_frames[np.linspace(0, len(test_frames) - 1, frames).astype(int)]
    model, _ = fit_model(seg, pts, seg.markers, frames=fit_frames, noise_mm=0.5)
    clouds, _, _ = la.make_frames(pts[picked], np.random.default_rng(seed))
    times: dict[str, list[float]] = {k: [] for k in CONFIGS}
    parallel: dict[str, int] = {k: 0 for k in CONFIGS}
    for _ in range(rounds):
        for key, kw in CONFIGS.items():
            lab = Labeler(model, **kw)
            for cloud in clouds:
                if gap_s > 0:
                    time.sleep(gap_s)
                r = lab.label(cloud)
                times[key].append(r.time_us)
                parallel[key] += int(r.parallel_parts)
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"median_us": med, "parallel_frames": parallel, "frames": frames * rounds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=200, help="test frames per take (default 200)")
    ap.add_argument("--rounds", type=int, default=2, help="turns per labeler (default 2)")
    ap.add_argument("--gap-ms", type=float, default=0.0, help="sleep between frames, ms (default 0: back to back)")
    ap.add_argument("--take", action="append", help="only this take (repeatable)")
    args = ap.parse_args(argv)
    if args.frames < 1 or args.rounds < 1 or args.gap_ms < 0:
        ap.error("--frames and --rounds must be >= 1, --gap-ms >= 0")
    takes = args.take or la.TAKES
    print(f"2 threads against 1, one frame at a time, frames {'back to back' if args.gap_ms == 0 else f'{args.gap_ms} ms apart'}")
    print(f"{'take':40s} {'1thr_us':>8s} {'spin_x':>7s} {'sleep_x':>8s} {'default_x':>10s} {'default_parallel':>17s}")
    for name in takes:
        m = measure(name, args.frames, args.rounds, args.gap_ms / 1e3)
        med = m["median_us"]
        base = med["1thr"]
        share = 100.0 * m["parallel_frames"]["default"] / m["frames"]
        print(f"{name:40s} {base:8.1f} {base / med['spin']:7.2f} {base / med['sleep']:8.2f} "
              f"{base / med['default']:10.2f} {share:16.0f}%", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
