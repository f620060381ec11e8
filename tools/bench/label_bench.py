#!/usr/bin/env python3
"""Labeling speed from Python against the paper (Kurihara et al. 2002, Tables 1 and 3) and
against method="reference" (the paper's algorithm as written) on this machine.

Times are the C++-side wall time per frame (``result.time_us``), median over repeats, one thread.
The Google Benchmark program ``<build>/bench/label_benchmark`` measures the same workloads (and
the two-thread speed-ups) and prints the same tables.

  PYTHONPATH=build/label/python:python .venv/bin/python tools/bench/label_bench.py [--repeat 200]

Exits 1 when a goal is missed: every Table 1 cell >= 100x faster than the paper, Table 3 <= 10 us,
the 48-marker body <= 30 us a frame cold and <= 10 us with the temporal prior.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]

CELLS = [(4, 24), (4, 30), (4, 36), (4, 42), (5, 30), (5, 36), (5, 42), (6, 36), (6, 42), (7, 42)]
PAPER_MS = [1.54, 2.29, 3.08, 4.00, 7.81, 7.85, 10.2, 16.6, 21.2, 45.7]


def time_frames(lab, frames: np.ndarray, repeat: int, prior: bool = False) -> float:
    times = []
    for _ in range(repeat):
        last = None
        for f in frames:
            r = lab.label(f, prior=last if prior else None)
            last = r
            times.append(r.time_us)
    return float(np.median(times))


def main(argv=None) -> int:
    from ptmocap import _core
    from ptmocap.label import BodyModel, Labeler

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=200, help="repeats per Table 1 cell (reference: repeat / 20)")
    args = ap.parse_args(argv)
    missed = []
    print("Table 1: six congruent polyhedra, no links (us per frame; paper: Pentium III 1 GHz, serial)")
    print(f"{'cell':8s} {'paper_us':>9s} {'fast_us':>9s} {'ref_us':>9s} {'x_paper':>8s} {'x_ref':>7s}")
    for (m, n), ms in zip(CELLS, PAPER_MS):
        core_model, xyz, _ = _core.make_table1_case(m, n, 1000 * m + n)
        model = BodyModel.from_core(core_model)
        fast = time_frames(Labeler(model), xyz[None], args.repeat)
        ref = time_frames(Labeler(model, method="reference", max_nodes=1 << 40), xyz[None], max(3, args.repeat // 20))
        print(f"{m}x6/{n:<4d} {ms * 1e3:9.0f} {fast:9.2f} {ref:9.1f} {ms * 1e3 / fast:8.0f} {ref / fast:7.1f}")
        if ms * 1e3 / fast < 100:
            missed.append(f"Table 1 {m}x6/{n}: x{ms * 1e3 / fast:.0f} the paper (goal >= x100)")
    body = _core.ArticulatedBody.table3(3)
    model = BodyModel.from_core(body.model)
    frames = [body.sample(s, 0.1, 2, 0.5)[0] for s in range(200)]
    n = max(len(f) for f in frames)
    pad = np.stack([np.vstack([f, np.full((n - len(f), 3), np.nan)]) for f in frames])
    t3 = time_frames(Labeler(model), pad, 5)
    t3r = time_frames(Labeler(model, method="reference"), pad, 1)
    print(f"\nTable 3 (20 markers, 5 asymmetric parts, 10% dropout, 2 ghosts): paper 310 us, fast {t3:.2f} us "
          f"(x{310 / t3:.0f}), reference {t3r:.1f} us (x{t3r / t3:.1f}); goal <= 10 us")
    if t3 > 10:
        missed.append(f"Table 3: {t3:.2f} us (goal <= 10)")
    body = _core.ArticulatedBody.full_body_48(4)
    model = BodyModel.from_core(body.model)
    rand = [body.sample(s, 0.1, 2, 0.5)[0] for s in range(200)]
    motion = [body.motion(f / 240.0, f, 0.1, 2, 0.5)[0] for f in range(240)]
    lab = Labeler(model)
    fb = time_frames(lab, rand, 5)
    fm = time_frames(lab, motion, 5)
    fp = time_frames(lab, motion, 5, prior=True)
    print(f"Full body, 48 markers / 15 parts, 10% dropout, 2 ghosts: random poses {fb:.2f} us (goal <= 30), "
          f"240 Hz motion {fm:.2f} us, with temporal prior {fp:.2f} us (goal <= 10)")
    if fb > 30:
        missed.append(f"full body cold: {fb:.2f} us (goal <= 30)")
    if fp > 10:
        missed.append(f"full body with the prior: {fp:.2f} us (goal <= 10)")
    for m in missed:
        print(f"goal missed: {m}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "python"))
    sys.exit(main())
