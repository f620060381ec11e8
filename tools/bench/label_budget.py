#!/usr/bin/env python3
"""The labeler's work budget per frame (LabelerOptions::max_nodes) against labels, as a stream.

For each take with a segments file: fit the body model on the first 40 % of the frames
that show a marker (``fit_model``, ``noise_mm=0.5``, as ``ptmocap model fit``), then label the rest frame after frame
with the previous result as the prior (``Labeler.label(points, prior)``), with 10 % dropout, 2 ghosts
and 0.5 mm noise (label_accuracy.make_frames, seeded). Per budget: labels correct and wrong, the
frames whose search ran out of budget, the work (nodes) per frame at p50 / p99.9 / max and the C++
time per frame (us) at p50 / p99.9 / max. The default budget is the one that, on all takes together,
labels no take worse (correct and wrong) than an unbounded search and bounds the work.

  PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/label_budget.py \\
      [--budget 0 --budget 1000000] [--take walking2] [--frames 2000]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import label_eval  # noqa: E402
from label_accuracy import make_frames  # noqa: E402


def prepare(name: str, folder: Path, seed: int, max_frames: int):
    from ptmocap.model_fit import fit_model

    t, seg, all_pts, _ = label_eval.load(name, folder)
    pts = all_pts[:, [t.labels.index(m) for m in seg.markers]]
    # The first 40 % of the frames that show a marker (a subject walking in starts late).
    shown = np.flatnonzero(np.any(np.all(np.isfinite(pts), axis=2), axis=1))
    cut = int(0.4 * len(shown))
    model, _ = fit_model(seg, pts, seg.markers, frames=shown[:cut], noise_mm=0.5)
    test = shown[cut:][:max_frames] if max_frames else shown[cut:]
    frames, truth, _ = make_frames(pts[test], np.random.default_rng(seed))
    to_col = np.array([seg.markers.index(n) for n in model.marker_names])
    return model, frames, truth, to_col


def stream(model, frames, truth, to_col, budget: int) -> dict:
    from ptmocap.label import Labeler

    lab = Labeler(model, max_nodes=budget)
    last = None
    us, nodes, correct, wrong, cut = [], [], 0, 0, 0
    for k, f in enumerate(frames):
        r = lab.label(f, prior=last)
        last = r
        us.append(r.time_us)
        nodes.append(r._raw.nodes)
        cut += not r.search_complete
        a = np.asarray(r.assignment)
        lab_col = np.where(a >= 0, to_col[np.clip(a, 0, None)], -1)
        ok = (a >= 0) & (lab_col == truth[k])
        correct += int(ok.sum())
        wrong += int(((a >= 0) & ~ok).sum())
    q = lambda x, p: float(np.percentile(x, p))  # noqa: E731
    return dict(correct=correct, wrong=wrong, cut=cut, n50=q(nodes, 50), n999=q(nodes, 99.9), nmax=max(nodes),
                t50=q(us, 50), t999=q(us, 99.9), tmax=max(us))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, action="append",
                    help="max_nodes (repeatable; 0: the default; default: 0, 1000, 3000, 1e6)")
    ap.add_argument("--take", action="append",
                    help="takes whose file name contains this (repeatable; default: every take with segments)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=0, help="at most this many test frames per take (0: all)")
    args = ap.parse_args(argv)
    budgets = args.budget or [0, 1000, 3000, 1000000]
    takes, notes = label_eval.available(args.take)
    for note in notes:
        print(note, file=sys.stderr)
    print(f"{'take':44s} {'budget':>7s} {'correct':>8s} {'wrong':>6s} {'cut':>5s} {'nodes50':>7s} "
          f"{'n99.9':>6s} {'nmax':>6s} {'us50':>7s} {'us99.9':>7s} {'usmax':>7s}")
    from ptmocap.errors import ConfigError

    for name, folder in takes:
        stem = Path(name).stem
        try:
            model, frames, truth, to_col = prepare(name, folder, args.seed, args.frames)
        except (ConfigError, OSError, ValueError) as e:
            print(f"{stem[:44]:44s} skipped: {e}")
            continue
        for b in budgets:
            m = stream(model, frames, truth, to_col, b)
            print(f"{stem[:44]:44s} {b:7d} {m['correct']:8d} {m['wrong']:6d} {m['cut']:5d} {m['n50']:7.0f} "
                  f"{m['n999']:6.0f} {m['nmax']:6d} {m['t50']:7.1f} {m['t999']:7.1f} {m['tmax']:7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "python"))
    sys.exit(main())
