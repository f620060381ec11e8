#!/usr/bin/env python3
"""Labeling accuracy on the real takes (issue 5, section 7).

For each take in tests/data with a segments file in tests/data/segments/: fit a body model on
alternate 1 s blocks of the frames that show any marker, then label frames of the other blocks with the
labels stripped, the points shuffled, 10 % random dropout, 2 ghost points per frame (uniform in
the frame's bounding box + 100 mm, >= 30 mm from every marker) and 0.5 mm Gaussian noise. The
fit is told of that noise (``noise_mm=0.5``, as a lab would give ``--noise-mm`` for a system
noisier than the one that recorded the take); ``--fit-option noise_mm=0`` leaves it out.

Columns
  findable  correct labels among visible markers of parts with >= 3 visible markers (goal >= 99.5 %)
  overall   correct labels among all visible markers of the segments file (parts and extras)
  wrong     wrong labels among labeled points (goal <= 0.2 %; a wrong label is worse than none)
  ghosts    ghost points given a label (% of ghosts)
  est_rms   RMS error of estimated markers that we dropped (mm)
  us/frame  mean C++ time per frame

--prior labels evenly spaced runs of 50 consecutive test frames as streams with the temporal
prior (the studio's mode; one stream per run, prior_chunk = 50) instead of isolated frames. --offline labels the same runs forward and
backward and merges the two (``bidirectional``, ``ptmocap label --bidirectional``: recorded
takes, not realtime).
--reverse plays each run backward in time (the same frames): a stream meets the ambiguities in
the other order (docs/labeling.md, continuity).
--misses: per frame, why findable markers go unlabeled, by cause and part (MISS_CAUSES;
docs/labeling.md, "Where per-frame labeling stops").

  PYTHONPATH=build/label/python:python .venv/bin/python tools/bench/label_accuracy.py [--frames 400]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

# Before numpy: idle OpenBLAS threads spin after the fit and would steal the labeler's core.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
TAKES = [
    "opensim-core_walking2.c3d",
    "pyCGM_Movement_trial.c3d",
    "auto-marker-label_KneeltoProne01.c3d",
    "opensim-core_constraintTest.trc",
    "opensim-core_dataWithNaNsWithSpaces.trc",
]


@dataclass
class Metrics:
    take: str
    frames: int
    findable: float
    overall: float
    wrong: float
    ghosts: float
    est_rms: float
    us_per_frame: float
    counts: dict


def load(take_name: str):
    from ptmocap.io import read_take
    from ptmocap.model_fit import load_segments

    take = read_take(DATA / take_name)
    seg = load_segments(DATA / "segments" / (Path(take_name).stem + ".yaml"))
    idx = [take.labels.index(m) for m in seg.markers]
    pts = take.points[:, idx].copy()
    zero = np.all(pts == 0.0, axis=2)
    pts[zero] = np.nan
    return take, seg, pts


NOISE_MM = 0.5  # per axis, added to the test frames
RUN = 50  # --prior / --offline: frames per run of consecutive test frames


def make_frames(pts: np.ndarray, rng: np.random.Generator, dropout: float = 0.1, ghosts: int = 2,
                noise_mm: float = NOISE_MM):
    """Returns (frames (F, N, 3) padded with NaN, truth (F, N) marker or -1 ghost / -2 pad,
    dropped (F, M) bool)."""
    f, m, _ = pts.shape
    n = m + ghosts
    frames = np.full((f, n, 3), np.nan)
    truth = np.full((f, n), -2, dtype=np.int64)
    dropped = np.zeros((f, m), dtype=bool)
    for k in range(f):
        vis = np.flatnonzero(np.all(np.isfinite(pts[k]), axis=1))
        drop = rng.random(len(vis)) < dropout
        dropped[k, vis[drop]] = True
        keep = vis[~drop]
        x = pts[k, keep] + rng.normal(0.0, noise_mm, (len(keep), 3))
        ids = list(keep)
        rows = [x]
        if len(vis):
            lo = pts[k, vis].min(axis=0) - 100.0
            hi = pts[k, vis].max(axis=0) + 100.0
            for _ in range(ghosts):
                for _try in range(1000):
                    g = rng.uniform(lo, hi)
                    if np.min(np.linalg.norm(pts[k, vis] - g, axis=1)) >= 30.0:
                        break
                rows.append(g[None])
                ids.append(-1)
        allx = np.concatenate(rows, axis=0)
        perm = rng.permutation(len(ids))
        frames[k, : len(ids)] = allx[perm]
        truth[k, : len(ids)] = np.asarray(ids)[perm]
    return frames, truth, dropped


def score(model, seg, pts, frames, truth, dropped, results) -> dict:
    names = model.marker_names
    seg_names = seg.markers
    # Model marker index -> segments (take column) index.
    to_col = np.array([seg_names.index(n) for n in names])
    part_cols = [[seg_names.index(m) for m in ms] for ms in seg.parts.values()]
    c = dict(findable=0, findable_ok=0, visible=0, correct=0, labeled=0, wrong=0, ghosts=0, ghosts_labeled=0,
             est_n=0, est_se=0.0)
    for k, r in enumerate(results):
        t = truth[k]
        a = r.assignment
        lab_col = np.where(a >= 0, to_col[np.clip(a, 0, None)], -1)
        real = t >= 0
        vis_cols = set(t[real].tolist())
        findable = set()
        for cols in part_cols:
            if sum(col in vis_cols for col in cols) >= 3:
                findable.update(cols)
        ok = real & (lab_col == t)
        c["visible"] += int(real.sum())
        c["correct"] += int(ok.sum())
        fmask = np.array([real[i] and int(t[i]) in findable for i in range(len(t))])
        c["findable"] += int(fmask.sum())
        c["findable_ok"] += int((fmask & ok).sum())
        labeled = a >= 0
        c["labeled"] += int(labeled.sum())
        c["wrong"] += int((labeled & ~ok).sum())
        ghost = t == -1
        c["ghosts"] += int(ghost.sum())
        c["ghosts_labeled"] += int((ghost & labeled).sum())
        for mi, pos in r.estimated.items():
            col = to_col[mi]
            if dropped[k, col]:
                c["est_n"] += 1
                c["est_se"] += float(((pos - pts[k, col]) ** 2).sum())
    return c


def split_frames(pts: np.ndarray, rate: float, block_s: float = 1.0):
    """Frames showing any marker, split into alternating blocks of block_s seconds: even
    blocks fit the model, odd blocks are labeled (the subject covers the same range of poses and
    of positions in the volume in both, without fitting on frames adjacent to tested ones)."""
    any_vis = np.flatnonzero(np.any(np.all(np.isfinite(pts), axis=2), axis=1))
    block = (any_vis / (block_s * rate)).astype(int)
    return any_vis[block % 2 == 0], any_vis[block % 2 == 1]


def prepare(take_name: str, max_frames: int, seed: int, prior: bool = False,
            fit_options: dict | None = None):
    """The protocol's set-up: the model fitted on the fit blocks and the test frames (at most
    max_frames: evenly spaced, or with prior evenly spaced runs of RUN consecutive ones) made
    unlabeled. Returns (seg, pts, model, test_frames, frames, truth, dropped)."""
    from ptmocap.model_fit import fit_model

    take, seg, pts = load(take_name)
    fit_frames, test_frames = split_frames(pts, take.rate)
    if len(test_frames) > max_frames:
        if prior:  # a stream: evenly spaced runs of consecutive test frames
            runs = max(1, max_frames // RUN)
            starts = np.linspace(0, len(test_frames) - RUN, runs).astype(int)
            test_frames = np.concatenate([test_frames[s0:s0 + RUN] for s0 in starts])[:max_frames]
        else:
            test_frames = test_frames[np.linspace(0, len(test_frames) - 1, max_frames).astype(int)]
    model, _ = fit_model(seg, pts, seg.markers, frames=fit_frames,
                         **{"noise_mm": NOISE_MM, **(fit_options or {})})
    rng = np.random.default_rng(seed)
    frames, truth, dropped = make_frames(pts[test_frames], rng)
    return seg, pts, model, test_frames, frames, truth, dropped


def evaluate(take_name: str, max_frames: int = 400, seed: int = 0, threads: int = 1, options: dict | None = None,
             fit_options: dict | None = None, prior: bool = False, offline: bool = False, reverse: bool = False):
    from ptmocap.label import Labeler

    prior = prior or offline
    seg, pts, model, test_frames, frames, truth, dropped = prepare(take_name, max_frames, seed, prior,
                                                                   fit_options)
    if reverse:  # the same frames, each run of RUN played backward in time
        back = np.concatenate([np.arange(min(s0 + RUN, len(test_frames)) - 1, s0 - 1, -1)
                               for s0 in range(0, len(test_frames), RUN)])
        test_frames, frames, truth, dropped = test_frames[back], np.ascontiguousarray(frames[back]), truth[back], dropped[back]
    # One stream per run: the prior restarts where the runs do (time jumps there), not elsewhere.
    opts = {"prior_chunk": RUN, **({"bidirectional": True} if offline else {}), **(options or {})}
    lab = Labeler(model, threads=threads, use_prior=prior, **opts)
    t0 = time.perf_counter()
    results = lab.label_batch(frames)
    wall = time.perf_counter() - t0
    c = score(model, seg, pts[test_frames], frames, truth, dropped, results)
    us = float(np.mean([r.time_us for r in results]))
    pct = lambda a, b: 100.0 * a / b if b else float("nan")  # noqa: E731
    return Metrics(
        take=take_name,
        frames=len(test_frames),
        findable=pct(c["findable_ok"], c["findable"]),
        overall=pct(c["correct"], c["visible"]),
        wrong=pct(c["wrong"], c["labeled"]),
        ghosts=pct(c["ghosts_labeled"], c["ghosts"]),
        est_rms=float(np.sqrt(c["est_se"] / c["est_n"])) if c["est_n"] else float("nan"),
        us_per_frame=us,
        counts=dict(c, wall_s=wall),
    )


MISS_CAUSES = {
    "wrong": "labeled, but wrongly",
    "no_fit": "no candidate of the part on its own points (they do not fit it within its "
              "tolerance)",
    "rival_better_lone": "lone: another reading of >= 2 of its points (another part, or the part "
                         "turned round) scores at least as well (more markers, or as many and a "
                         "smaller residual relative to the tolerance)",
    "rival_better": "as above, with a linked neighbour found",
    "rival_in_margin_lone": "lone: the truth scores best, a rival within the ambiguity margin",
    "rival_in_margin": "as above, with a linked neighbour found",
    "held_lone": "lone: no rival within the margin; held by the lone-cluster caps (a loose "
                 "triangle, too few markers)",
    "held": "no rival within the margin, a linked neighbour found; not labeled",
}


def misses(take_name: str, max_frames: int = 400, seed: int = 0, options: dict | None = None):
    """Why findable markers go unlabeled per frame (no temporal prior): every findable marker not
    labeled correctly is put down to one cause (MISS_CAUSES), judged from the candidates of the
    part with the most visible markers that holds it. "Lone" means no part linked to it was
    found in the frame. A rival reading that scores at least as well as the truth is one a
    labeler of one frame can reject only on evidence from outside the cluster.

    Returns (findable markers, {cause: missed markers}, {part: {cause: missed markers}})."""
    from ptmocap import _core
    from ptmocap.label import Labeler

    seg, _, model, _, frames, truth, _ = prepare(take_name, max_frames, seed)
    lab = Labeler(model, threads=1, **(options or {}))
    default_margin = _core.LabelerOptions().ambiguity_margin
    margin = float((options or {}).get("ambiguity_margin", default_margin))
    names, cols = model.marker_names, seg.markers
    part_names = model.part_names
    # Per part: the take column of each of its markers, in the model's order.
    part_cols = [[cols.index(m) for m in model.parts[pn].markers] for pn in part_names]
    neighbours = {pn: set() for pn in part_names}
    for lk in model.links:
        neighbours[lk.part_a].add(lk.part_b)
        neighbours[lk.part_b].add(lk.part_a)
    causes: dict = {c: 0 for c in MISS_CAUSES}
    by_part: dict = {}
    findable_total = 0
    for k in range(len(frames)):
        t = truth[k]
        row_of = {int(t[i]): i for i in range(len(t)) if t[i] >= 0}
        r = lab.label(frames[k])
        cands = lab._core.last_candidates()
        found = {pn for pn in part_names if r.parts[pn].found}

        def right(row, col, r=r):  # the point in `row` is labeled as the marker it is
            return r.assignment[row] >= 0 and names[r.assignment[row]] == cols[col]

        def exact(p, rows, t=t):  # every row of candidate `rows` of part p is its marker's point
            return all(row < 0 or t[row] == part_cols[p][j] for j, row in enumerate(rows))

        part_cause = {}
        findable = set()
        for p, pn in enumerate(part_names):
            vis = [col for col in part_cols[p] if col in row_of]
            if len(vis) < 3:
                continue
            findable.update(vis)
            if all(right(row_of[col], col) for col in vis):
                continue
            lone = "" if neighbours[pn] & found else "_lone"
            if any(r.assignment[row_of[col]] >= 0 and not right(row_of[col], col) for col in vis):
                cause = "wrong"
            else:
                own = [c for c in cands[p] if c[1] >= 3 and exact(p, c[0])]
                if not own:
                    cause = "no_fit"
                else:
                    # Candidates: (rows, num_found, rms_mm, score); the score is what the
                    # whole-body search adds up (support first, then rms / tolerance).
                    best = max(own, key=lambda c: c[3])
                    rows = {x for x in best[0] if x >= 0}
                    rival = max((c[3] for q, cs in enumerate(cands) for c in cs
                                 if c[1] >= 3 and len(rows & {x for x in c[0] if x >= 0}) >= 2
                                 and not (q == p and exact(p, c[0]))), default=-np.inf)
                    if rival >= best[3]:
                        cause = "rival_better" + lone
                    elif rival > best[3] - margin:
                        cause = "rival_in_margin" + lone
                    else:
                        cause = "held" + lone
            part_cause[p] = (len(vis), cause)
        findable_total += len(findable)
        for col in findable:
            row = row_of[col]
            if right(row, col):
                continue
            holders = [p for p in part_cause if col in part_cols[p]]
            p = max(holders, key=lambda p: part_cause[p][0])
            cause = part_cause[p][1]
            causes[cause] += 1
            by_part.setdefault(part_names[p], {}).setdefault(cause, 0)
            by_part[part_names[p]][cause] += 1
    return findable_total, causes, by_part


def print_misses(takes, max_frames: int, seed: int, options: dict) -> None:
    print("Per frame (no temporal prior): findable markers not labeled correctly, by cause "
          "(% of findable)")
    for c, what in MISS_CAUSES.items():
        print(f"  {c:24s} {what}")
    head = " ".join(f"{c:>{len(c)}s}" for c in MISS_CAUSES)
    print(f"{'take':40s} {'findable':>8s} {'correct%':>8s} {head}")
    for name in takes:
        n, causes, by_part = misses(name, max_frames, seed, options)
        ok = 100.0 * (n - sum(causes.values())) / n
        cells = " ".join(f"{100.0 * causes[c] / n:{len(c)}.2f}" for c in MISS_CAUSES)
        print(f"{name:40s} {n:8d} {ok:8.2f} {cells}")
        for pn, cs in sorted(by_part.items(), key=lambda kv: -sum(kv[1].values())):
            worst = sorted(cs.items(), key=lambda kv: -kv[1])
            print(f"    {pn:16s} " + ", ".join(f"{c} {v}" for c, v in worst))


def _kv(items) -> dict:
    out = {}
    for it in items:
        k, v = it.split("=", 1)
        out[k] = int(v) if v.lstrip("-").isdigit() else float(v)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=400, help="test frames per take (default 400)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--take", action="append", help="only this take (repeatable)")
    ap.add_argument("--prior", action="store_true",
                    help="label runs of 50 consecutive test frames as a stream, with the temporal prior")
    ap.add_argument("--offline", action="store_true",
                    help="as --prior, labeled forward and backward and merged (recorded takes)")
    ap.add_argument("--reverse", action="store_true",
                    help="with --prior / --offline: every run played backward in time (the same frames; a "
                         "plausible motion too, with other ambiguities: what a stream meets the other way round)")
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                    help="labeler option, e.g. ambiguity_margin=0.5 (repeatable)")
    ap.add_argument("--fit-option", action="append", default=[], metavar="KEY=VALUE",
                    help="fit_model option, e.g. margin_mm=3 (repeatable)")
    ap.add_argument("--misses", action="store_true",
                    help="per frame: why findable markers go unlabeled, by cause and part "
                         "(not with --prior)")
    args = ap.parse_args(argv)
    takes = args.take or TAKES
    if args.misses:
        if args.prior or args.offline or args.reverse:
            ap.error("--misses analyses per-frame labeling: drop --prior, --offline and --reverse")
        print_misses(takes, args.frames, args.seed, _kv(args.option))
        return 0
    print(f"{'take':42s} {'frames':>6s} {'findable%':>9s} {'overall%':>9s} {'wrong%':>7s} {'ghosts%':>8s} "
          f"{'est_rms':>8s} {'us/frame':>9s}")
    ok = True
    for name in takes:
        m = evaluate(name, args.frames, args.seed, args.threads, _kv(args.option), _kv(args.fit_option), args.prior,
                     args.offline, args.reverse)
        flag = "" if (m.findable >= 99.5 and m.wrong <= 0.2) else "  <- below goal"
        ok = ok and not flag
        print(f"{name:42s} {m.frames:6d} {m.findable:9.2f} {m.overall:9.2f} {m.wrong:7.3f} {m.ghosts:8.2f} "
              f"{m.est_rms:8.2f} {m.us_per_frame:9.1f}{flag}")
    print("goals: findable >= 99.5 %, wrong <= 0.2 %")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "python"))
    sys.exit(main())
