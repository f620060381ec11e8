#!/usr/bin/env python3
"""The labeling evaluation of issue 22: every take with a segments file, three modes, one table.

Protocol, per take (the five of tests/data and the ten of ../shared/data/real, the latter skipped
with a note when absent; segments files tests/data/segments/<stem>.yaml and, for the ten,
tests/data/segments/real/<stem>.yaml):
  * the body model is fitted with ``ptmocap.model_fit.fit_model`` as ``ptmocap model fit`` does
    (its defaults, ``margin_mm=2``) with ``noise_mm=0.5``, on the first 40 % of the take's frames
    that show a marker of the segments file (a subject walking into the volume starts late);
  * the remaining 60 % of those frames (at most ``--frames``, as
    evenly spaced runs of RUN consecutive frames) are labeled with the labels stripped, the points
    shuffled, 10 % random dropout, 2 ghosts a frame and 0.5 mm noise (``label_accuracy.make_frames``),
    and the take's own unlabeled trajectories (``*NNN``) fed as further distractors;
  * modes: ``frame`` (each frame alone), ``stream`` (``Labeler.label(points, prior)`` frame after
    frame, the prior the previous result, as the studio runs; each call's ``time_us`` recorded,
    the least of STREAM_REPEATS identical passes),
    ``offline`` (``label_batch`` with ``use_prior`` and ``bidirectional``, as ``ptmocap label``).
    Each run starts without a prior (time jumps between runs).

Columns (per take and mode)
  correct%   identifiable markers labeled correctly; a marker is identifiable when its part has
             >= 3 markers in view (extras count through their parts: identifiable when one of them is)
  parts%     the same, markers of parts only (label_accuracy.py's "findable"; no extras)
  wrong%     wrong labels among all labeled points (a ghost or distractor given a label is wrong)
  unlab%     identifiable markers left unlabeled
  ghost%     ghosts and real unlabeled trajectories given a label
  F1         of labels: precision = right / labeled, recall = right / visible markers
  us/f       mean C++ time a frame; stream also p99.9 and max
  goals      stream and offline: correct >= 99.5, wrong <= 0.2; frame: correct >= 98;
             stream: p99.9 <= 200 us, max <= 1000 us (issue 22, "Done when")

  PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/label_eval.py [--json out.json]
  ... --compare before.json     change of correct and wrong per take and mode; exit 1 if any worse
  ... --sweep ambiguity_margin=0.5,1,2   correct/wrong per take per value (a constant chosen on all)
  ... --why     the cause of every wrong label and unlabeled identifiable marker (docs/label_failures.md)
"""

from __future__ import annotations

import argparse
import json
import itertools
import math
import os
import re
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
SEGMENTS = DATA / "segments"
REAL = ROOT.parent / "shared" / "data" / "real"
# Segments of the takes outside the repository: a folder of their own, since the tests fit every
# file of SEGMENTS on its take in tests/data.
REAL_SEGMENTS = SEGMENTS / "real"
sys.path.insert(0, str(Path(__file__).resolve().parent))

# The development takes: (file, folder). The last ten live outside the repository.
TAKES = [
    ("opensim-core_walking2.c3d", DATA),
    ("pyCGM_Movement_trial.c3d", DATA),
    ("auto-marker-label_KneeltoProne01.c3d", DATA),
    ("opensim-core_constraintTest.trc", DATA),
    ("opensim-core_dataWithNaNsWithSpaces.trc", DATA),
    ("hand_embodiment_recording.tsv", REAL),
    ("nimblephysics_JA1Gait35.c3d", REAL),
    ("nimblephysics_nick_freeform_001.c3d", REAL),
    ("nimblephysics_c3d_Trimmed_RHJC1.c3d", REAL),
    ("nimblephysics_2022_01_0401.c3d", REAL),
    ("trc-data-reader_test_file_03.trc", REAL),
    ("AddBiomechanics_levelground_ccw_fast_01_01.trc", REAL),
    ("MOtoNMS_Cross-Overs_2.c3d", REAL),
    ("MOtoNMS_Walking4.c3d", REAL),
    ("mocaptoolbox_dance2.trc", REAL),
]
MODES = ("frame", "stream", "offline")
FIT_FRACTION = 0.4
NOISE_MM = 0.5
MARGIN_MM = 2.0  # ptmocap model fit --margin-mm default
RUN = 100  # consecutive test frames per run
DEFAULT_FRAMES = 1000
# Stream timing: each run labeled this many times, a frame's time the least of them. A busy
# machine preempts the labeler for a scheduler tick (4 ms) now and then; that is not its worst frame.
STREAM_REPEATS = 3
UNLABELED = re.compile(r"^\*\d+$")  # trajectories the capture software left unnamed

GOAL_CORRECT = {"frame": 98.0, "stream": 99.5, "offline": 99.5}
GOAL_WRONG = {"stream": 0.2, "offline": 0.2}
GOAL_P999_US = 200.0
GOAL_MAX_US = 1000.0

# Truth codes of a point that is no marker of the model.
GHOST, DISTRACTOR, PAD = -1, -3, -2
# A take's unnamed point that is a second reconstruction of marker c, present beside it: DUP - c.
DUP = -10
# Two distinct markers cannot be closer than a marker's diameter (>= 9.5 mm for body markers; the
# unnamed points of the takes lie within 7 mm of a named one or beyond 20 mm, MOtoNMS_Cross-Overs_2):
# an unnamed point this near a named marker is that marker reconstructed twice.
DUPLICATE_MM = 7.0
# An unnamed point where an absent marker's part-mates put it (every mate distance within this many
# of the take's own robust spreads of that distance, + 1 mm, >= 2 mates in view, and no other
# absent marker fits) is that marker, left unnamed by the lab.
FRAGMENT_Z = 3.0
# A named trajectory and an unnamed one at most this many frames apart may be one marker's.
GAP_FRAMES = 3
RECONCILED: dict = {}  # take -> counts of its unnamed points in the test frames (prepare_full)


@dataclass
class Row:
    take: str
    mode: str
    frames: int
    correct: float
    parts: float
    wrong: float
    unlabeled: float
    ghosts: float
    f1: float
    us_mean: float
    us_p999: float = float("nan")
    us_max: float = float("nan")
    counts: dict = field(default_factory=dict)

    def passes(self) -> dict:
        out = {"correct": self.correct >= GOAL_CORRECT[self.mode]}
        if self.mode in GOAL_WRONG:
            out["wrong"] = self.wrong <= GOAL_WRONG[self.mode]
        if self.mode == "stream":
            out["p99.9"] = self.us_p999 <= GOAL_P999_US
            out["max"] = self.us_max <= GOAL_MAX_US
        return out


def read_any(path: Path):
    """The take as ``ptmocap`` reads it; a TRC row whose columns cannot be placed reads as missing."""
    from ptmocap.io import read_take
    from ptmocap.io.trc import read_trc

    if path.suffix.lower() == ".trc":
        return read_trc(path, skip_bad_rows=True)
    return read_take(path)


def load(name: str, folder: Path):
    """(take, segments, points of every take column with 0 0 0 as NaN, distractor columns)."""
    from ptmocap.model_fit import load_segments

    take = read_any(folder / name)
    seg_path = segments_path(name, folder)
    seg = load_segments(seg_path)
    pts = take.points.copy()
    pts[np.all(pts == 0.0, axis=2)] = np.nan
    missing = [m for m in seg.markers if m not in take.labels]
    if missing:
        from ptmocap.errors import FileFormatError

        raise FileFormatError(seg_path, f"markers not in {name}: {', '.join(missing)}")
    distract = [i for i, n in enumerate(take.labels) if UNLABELED.match(n) and n not in seg.markers]
    return take, seg, pts, distract


def reconcile(seg_pts: np.ndarray, extra: np.ndarray, seg) -> np.ndarray:
    """The truth of the take's unnamed points ``extra`` (F, K, 3) against the segments markers'
    points ``seg_pts`` (F, M, 3) (NaN = absent): DISTRACTOR, DUP - c (a second reconstruction of
    marker c, DUPLICATE_MM) or c (marker c in frames the lab left it unnamed, FRAGMENT_Z)."""
    f, k = extra.shape[:2]
    m = seg_pts.shape[1]
    codes = np.full((f, k), DISTRACTOR, dtype=int)
    if k == 0:
        return codes
    present = np.isfinite(seg_pts[..., 0])
    d = np.linalg.norm(extra[:, :, None] - seg_pts[:, None], axis=3)  # (F, K, M), NaN if absent
    near = np.where(np.isnan(d), np.inf, d)
    j = np.argmin(near, axis=2)
    dup = np.take_along_axis(near, j[..., None], axis=2)[..., 0] <= DUPLICATE_MM
    codes[dup] = DUP - j[dup]
    # Every pair of part-mates: the median and robust spread of its distance over the frames
    # showing both.
    idx = {m: i for i, m in enumerate(seg.markers)}
    stats = {}
    for ms in seg.parts.values():
        for a in ms:
            for b in ms:
                both = present[:, idx[a]] & present[:, idx[b]]
                if a != b and both.sum() >= 10:
                    r = np.linalg.norm(seg_pts[both, idx[a]] - seg_pts[both, idx[b]], axis=1)
                    med = float(np.median(r))
                    stats[idx[a], idx[b]] = (med, 1.4826 * float(np.median(np.abs(r - med))) + 1.0)
    parts = [[idx[m] for m in ms] for ms in seg.parts.values()]
    for t in range(f):
        free = [i for i in np.flatnonzero(np.isfinite(extra[t, :, 0])) if not dup[t, i]]
        if not free:
            continue
        claims: dict = {}
        for cols in parts:
            _fragments(t, cols, free, extra, seg_pts, present, stats, claims)
        for i, cs in claims.items():
            if len(cs) == 1:
                codes[t, i] = cs[0]
    # A trajectory is one marker: a run of consecutive frames of one unnamed column is marker c
    # throughout (where c is absent) when c is all it could be told to be, or when it continues c's
    # named trajectory (starts within GAP_FRAMES after it ends, or ends as it starts, and within
    # what c moves in that time) and no other run does.
    runs = []
    for i in range(k):
        shown = np.isfinite(extra[:, i, 0])
        edges = np.flatnonzero(np.diff(np.concatenate([[0], shown.astype(np.int8), [0]])))
        runs += [(i, a, b) for a, b in zip(edges[::2], edges[1::2])]
    bridges: dict = {}
    for c in range(m):
        x = seg_pts[:, c]
        step = np.linalg.norm(np.diff(x, axis=0), axis=1)
        step = step[np.isfinite(step)]
        if len(step) < 10:
            continue
        reach = float(np.percentile(step, 99.9))
        edges = np.flatnonzero(np.diff(np.concatenate([[0], present[:, c].astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            ends = [(b - 1, +1), (a, -1)]  # its last frame (runs after), its first (runs before)
            for t0, sense in ends:
                near = []
                for r, (i, ra, rb) in enumerate(runs):
                    t1 = ra if sense > 0 else rb - 1
                    gap = (t1 - t0) * sense
                    if 1 <= gap <= GAP_FRAMES and np.linalg.norm(extra[t1, i] - x[t0]) <= reach * gap + DUPLICATE_MM:
                        near.append(r)
                if len(near) == 1:
                    bridges.setdefault(near[0], set()).add(c)
    for r, (i, a, b) in enumerate(runs):
        told = set(codes[a:b, i][codes[a:b, i] >= 0].tolist()) | bridges.get(r, set())
        if len(told) == 1:
            c = told.pop()
            run = np.arange(a, b)
            codes[run[(codes[run, i] == DISTRACTOR) & ~present[run, c]], i] = c
    return codes


def segments_path(name: str, folder: Path) -> Path:
    return (SEGMENTS if folder == DATA else REAL_SEGMENTS) / (Path(name).stem + ".yaml")


def select_runs(frames: np.ndarray, max_frames: int, run: int = RUN) -> list[np.ndarray]:
    """Evenly spaced runs of ``run`` consecutive entries of ``frames`` (all of them if few)."""
    if len(frames) <= max_frames:
        return [frames]
    n = max(1, max_frames // run)
    starts = np.linspace(0, len(frames) - run, n).astype(int)
    return [frames[s:s + run] for s in starts]


def prepare(name: str, folder: Path, max_frames: int, seed: int):
    """Fits the model and makes the unlabeled test runs. Returns (model, segments, runs) with
    runs a list of (frames (F, N, 3), truth (F, N))."""
    model, seg, runs, _, _ = prepare_full(name, folder, max_frames, seed)
    return model, seg, runs


def prepare_full(name: str, folder: Path, max_frames: int, seed: int):
    """As :func:`prepare`, and the take's frame index of every run frame (a list of (F,)) and the
    fit frames' points of the segments markers ((F_fit, M, 3), NaN = missing)."""
    from label_accuracy import make_frames
    from ptmocap.model_fit import fit_model

    take, seg, pts, distract = load(name, folder)
    cols = [take.labels.index(m) for m in seg.markers]
    seg_pts = pts[:, cols]
    codes = reconcile(seg_pts, pts[:, distract], seg)
    seen = np.flatnonzero(np.isfinite(seg_pts[..., 0]).any(axis=1))
    n_fit = int(round(FIT_FRACTION * len(seen)))
    model, _ = fit_model(seg, pts, take.labels, frames=seen[:n_fit], margin_mm=MARGIN_MM,
                         noise_mm=NOISE_MM)
    test = seen[n_fit:]
    tc = codes[test][np.isfinite(pts[test][:, distract][..., 0])]
    RECONCILED[name] = dict(unnamed=int(tc.size), duplicates=int((tc <= DUP).sum()), fragments=int((tc >= 0).sum()))
    rng = np.random.default_rng(seed)
    runs, runs_idx = [], []
    for frames_idx in select_runs(test, max_frames):
        runs_idx.append(frames_idx)
        frames, truth, _ = make_frames(seg_pts[frames_idx], rng)
        if distract:
            d = pts[frames_idx][:, distract]
            d = d + rng.normal(0.0, NOISE_MM, d.shape)
            frames, truth = _append(frames, truth, d, rng, codes[frames_idx])
        runs.append((frames, truth))
    return model, seg, runs, runs_idx, seg_pts[seen[:n_fit]]


def _fits(x, y, a, b, stats) -> bool | None:
    """Whether points x, y lie as far apart as markers a, b do in the take (None: no statistics)."""
    if (a, b) not in stats:
        return None
    med, s = stats[a, b]
    return abs(float(np.linalg.norm(x - y)) - med) <= FRAGMENT_Z * s


def _fragments(t, cols, free, extra, seg_pts, present, stats, claims) -> None:
    """The unnamed points of frame t that are the absent markers of one part (columns ``cols``):
    the one largest assignment in which every assigned point keeps >= 2 distances to the part's
    other points (named or assigned) as the take does, and breaks none; appended to ``claims``
    (point -> markers claiming it). Several largest assignments: none."""
    shown = [c for c in cols if present[t, c]]
    absent = [c for c in cols if not present[t, c]]
    if not shown or not absent:
        return
    options = []
    for c in absent:
        opts = [i for i in free if all(_fits(extra[t, i], seg_pts[t, q], c, q, stats) is not False for q in shown)
                and sum(bool(_fits(extra[t, i], seg_pts[t, q], c, q, stats)) for q in shown) >= 1]
        options.append(opts)
    best, best_n = [], 0
    for combo in itertools.product(*[[None] + o for o in options]):
        used = [i for i in combo if i is not None]
        if not used or len(set(used)) < len(used) or len(used) < best_n:
            continue
        pos = {q: seg_pts[t, q] for q in shown}
        pos.update({c: extra[t, i] for c, i in zip(absent, combo) if i is not None})
        ok = True
        for c, i in zip(absent, combo):
            if i is None:
                continue
            checks = [_fits(pos[c], pos[q], c, q, stats) for q in pos if q != c]
            if False in checks or sum(bool(v) for v in checks) < 2:
                ok = False
                break
        if not ok:
            continue
        if len(used) > best_n:
            best, best_n = [combo], len(used)
        else:
            best.append(combo)
    if len(best) == 1:
        for c, i in zip(absent, best[0]):
            if i is not None:
                claims.setdefault(i, []).append(c)


def _append(frames, truth, extra, rng, codes=None):
    """Adds the (F, K, 3) ``extra`` points (NaN = absent), shuffled in, with their truth ``codes``
    (F, K) (DISTRACTOR if None; see :func:`reconcile`). A duplicate of a marker the random
    dropout removed is that marker's one observation here."""
    f = frames.shape[0]
    out_f = np.concatenate([frames, np.full((f, extra.shape[1], 3), np.nan)], axis=1)
    out_t = np.concatenate([truth, np.full((f, extra.shape[1]), PAD)], axis=1)
    for k in range(f):
        rows = [x for x in frames[k] if np.isfinite(x[0])]
        ids = [int(t) for t, x in zip(truth[k], frames[k]) if np.isfinite(x[0])]
        shown = set(ids)
        for x, code in zip(extra[k], codes[k] if codes is not None else [DISTRACTOR] * len(extra[k])):
            if np.isfinite(x).all():
                rows.append(x)
                code = int(code)
                if code <= DUP and DUP - code not in shown:
                    code = DUP - code
                ids.append(code)
        perm = rng.permutation(len(ids))
        out_f[k, :len(ids)] = np.asarray(rows).reshape(-1, 3)[perm]
        out_t[k, :len(ids)] = np.asarray(ids)[perm]
    return out_f, out_t


def part_columns(model, seg_markers: list[str]):
    """(model marker -> segments column, part columns, {extra column: part indices})."""
    to_col = np.array([seg_markers.index(n) for n in model.marker_names])
    names = model.part_names
    parts = [[seg_markers.index(m) for m in model.parts[p].markers] for p in names]
    extra_parts = {}
    for m, bands in model.extras.items():
        extra_parts[seg_markers.index(m)] = sorted({names.index(b[0]) for b in bands})
    return to_col, parts, extra_parts


def score(truth: np.ndarray, assignment: np.ndarray, to_col: np.ndarray, parts, extra_parts) -> dict:
    """Counts for one frame: ``truth`` (N,) column of the segments file, or GHOST / DISTRACTOR /
    PAD; ``assignment`` (N,) model marker index or -1."""
    c = dict(identifiable=0, id_correct=0, id_unlabeled=0, id_part=0, id_part_correct=0, visible=0,
             right=0, labeled=0, wrong=0, ghosts=0, ghosts_labeled=0)
    real = truth >= 0
    seen = set(truth[real].tolist())
    found = [sum(col in seen for col in cols) >= 3 for cols in parts]
    ident = set()
    for p, cols in enumerate(parts):
        if found[p]:
            ident.update(cols)
    in_parts = set(ident)
    for col, ps in extra_parts.items():
        if any(found[p] for p in ps):
            ident.add(col)
    lab_col = np.where(assignment >= 0, to_col[np.clip(assignment, 0, None)], -1)
    # A duplicate labeled as its own marker is neither right nor wrong, and stands for that
    # marker when its own point is left unlabeled.
    dup_ok = (truth <= DUP) & (assignment >= 0) & (lab_col == DUP - truth)
    by_dup = set((DUP - truth[dup_ok]).tolist())
    labeled = (assignment >= 0) & ~dup_ok
    ok = real & labeled & (lab_col == truth)
    is_id = np.array([bool(r) and int(t) in ident for r, t in zip(real, truth)], dtype=bool)
    stood_for = is_id & ~labeled & np.isin(truth, list(by_dup))
    other = (truth == GHOST) | (truth == DISTRACTOR)
    c["identifiable"] = int(is_id.sum())
    c["id_correct"] = int((is_id & ok).sum() + stood_for.sum())
    c["id_unlabeled"] = int((is_id & ~labeled & ~stood_for).sum())
    is_part = np.array([bool(r) and int(t) in in_parts for r, t in zip(real, truth)], dtype=bool)
    c["id_part"] = int(is_part.sum())
    c["id_part_correct"] = int((is_part & (ok | stood_for)).sum())
    c["visible"] = int(real.sum())
    c["right"] = int(ok.sum())
    c["labeled"] = int(labeled.sum())
    c["wrong"] = int((labeled & ~ok).sum())
    c["ghosts"] = int(other.sum())
    c["ghosts_labeled"] = int((other & labeled).sum())
    return c


def summarize(take: str, mode: str, counts: dict, times_us: list[float]) -> Row:
    pct = lambda a, b: 100.0 * a / b if b else float("nan")  # noqa: E731
    prec = counts["right"] / counts["labeled"] if counts["labeled"] else 0.0
    rec = counts["right"] / counts["visible"] if counts["visible"] else 0.0
    t = np.asarray(times_us, dtype=float)
    row = Row(take=take, mode=mode, frames=len(t),
              correct=pct(counts["id_correct"], counts["identifiable"]),
              parts=pct(counts["id_part_correct"], counts["id_part"]),
              wrong=pct(counts["wrong"], counts["labeled"]),
              unlabeled=pct(counts["id_unlabeled"], counts["identifiable"]),
              ghosts=pct(counts["ghosts_labeled"], counts["ghosts"]),
              f1=100.0 * (2 * prec * rec / (prec + rec) if prec + rec else 0.0),
              us_mean=float(t.mean()) if len(t) else float("nan"), counts=dict(counts))
    if mode == "stream" and len(t):
        row.us_p999 = float(np.percentile(t, 99.9))
        row.us_max = float(t.max())
        row.counts["us_max_frame"] = int(t.argmax())  # 0: the labeler's first call
    return row


def label_mode(model, runs, mode: str, options: dict, keep: bool = False):
    """Labels every run in ``mode``; returns (list per run of assignments (F, N), times us), and
    with ``keep`` a third item: per run the list of each frame's (parts, candidates) of its
    :class:`LabelResult` (:func:`why_frame` reads them)."""
    from ptmocap.label import Labeler

    if mode == "frame":
        lab = Labeler(model, threads=1, **options)
    elif mode == "stream":
        lab = Labeler(model, threads=1, use_prior=True, **options)
    else:
        lab = Labeler(model, threads=1, use_prior=True,
                      **{"bidirectional": True, "prior_chunk": 256, **options})
    out, times, kept = [], [], []
    for frames, _ in runs:
        if mode == "stream":
            res, t_us = _stream(lab, frames)
            for _ in range(STREAM_REPEATS - 1):  # the same stream again: the labeler is deterministic
                again, t2 = _stream(lab, frames)
                if any(not np.array_equal(a.assignment, b.assignment) for a, b in zip(res, again)):
                    raise RuntimeError("a stream labeled twice gave different labels")
                t_us = np.minimum(t_us, t2)
            times += list(t_us)
        else:
            res = lab.label_batch(frames)
            times += [r.time_us for r in res]
        out.append(np.stack([r.assignment for r in res]))
        if keep:
            kept.append([(r.parts, r.candidates) for r in res])
    return (out, times, kept) if keep else (out, times)


def _stream(lab, frames):
    prior, res = None, []
    for x in frames:
        prior = lab.label(x, prior)
        res.append(prior)
    return res, np.array([r.time_us for r in res])


def evaluate_take(name: str, folder: Path, max_frames: int, seed: int, options: dict,
                  modes=MODES) -> list[Row]:
    model, seg, runs = prepare(name, folder, max_frames, seed)
    to_col, parts, extra_parts = part_columns(model, seg.markers)
    rows = []
    for mode in modes:
        assigned, times = label_mode(model, runs, mode, options)
        total: dict = {}
        for (_, truth), a in zip(runs, assigned):
            for k in range(len(truth)):
                for key, v in score(truth[k], a[k], to_col, parts, extra_parts).items():
                    total[key] = total.get(key, 0) + v
        rows.append(summarize(name, mode, total, times))
    return rows


# ----------------------------------------------------------------------- --why: causes of misses
# The shape of a part in a frame is covered by the fit frames when each distance between two of its
# markers lies within the range those frames showed, widened by this much (mm): the test noise
# (0.5 mm per axis) moves a distance by ~0.7 mm sd.
COVER_SLACK_MM = 2.0
FLAGS = ("isolated", "tracked", "widened", "continued", "partly_seen_neighbour")

# Causes of a wrong label, by what the point really was (the labeled marker's kind appended).
W_GHOST = "wrong: a ghost we added"
W_DISTRACTOR = "wrong: a real distractor of the take"
W_OUTSIDE = "wrong: a marker outside the model"
W_SWAP = "wrong: swap within a part (1-2 of its markers)"
W_TURNED = "wrong: part turned round (>= 3 of its markers)"
W_OTHER = "wrong: a marker of another part"
# Causes of an identifiable marker left unlabeled.
U_AMBIGUOUS = "unlabeled: part found, vertex ambiguous"
U_UNMATCHED = "unlabeled: part found, marker not matched, beyond its tolerance of the pose"
U_UNMATCHED_IN = "unlabeled: part found, marker not matched, within its tolerance of the pose"
U_BEYOND = "unlabeled: part not found, no candidate, shape beyond tolerance"
U_NO_CANDIDATE = "unlabeled: part not found, no candidate, shape within tolerance"
U_REJ_ISOLATED = "unlabeled: part not found, candidates rejected, no neighbour found"
U_REJ_LINK = "unlabeled: part not found, candidates rejected, a neighbour found, a link band broken"
U_REJ_NEIGHBOUR = (
    "unlabeled: part not found, candidates rejected, a neighbour found, its bands hold"
)
U_REJ_NO_LINKS = "unlabeled: part not found, candidates rejected, part has no links"
U_EXTRA_NO_PART = "unlabeled: extra, none of its parts found"
U_EXTRA_BAND = "unlabeled: extra, part found, a band beyond its range"
U_EXTRA_HOLDS = "unlabeled: extra, part found, its bands hold, no other point fits them"
U_EXTRA_RIVAL = "unlabeled: extra, part found, its bands hold, another point fits them too"
U_EXTRA_UNSEEN = "unlabeled: extra, part found, no band marker in view"


@dataclass
class WhyContext:
    """What :func:`why_frame` needs of a model, per part in segments columns."""

    part_names: list
    parts: list  # segments columns of each part's markers
    local: list  # (m, 3) each part's model coordinates, mm
    tol: list  # (m,) each marker's position tolerance, mm
    band: list  # (m, m) each pair's distance tolerance: min(tolerance_mm, tol_a + tol_b), mm
    fit_lo: list  # (m, m) each pair's distance range in the fit frames (NaN: never both seen)
    fit_hi: list
    neighbours: list  # linked parts of each part
    link_bands: list  # per part [(neighbour, own column, neighbour's column, lo mm, hi mm)]
    col_parts: dict  # part marker column -> parts holding it
    extra_parts: dict  # extra column -> its parts
    extra_bands: dict  # extra column -> [(part, part marker column, lo mm, hi mm)]
    to_col: np.ndarray  # model marker index -> segments column
    seg_markers: list


def why_context(model, seg_markers: list[str], fit_pts: np.ndarray) -> WhyContext:
    """``fit_pts`` (F, M, 3): the fit frames' points of the segments columns (NaN: missing)."""
    to_col, parts, extra_parts = part_columns(model, seg_markers)
    names = model.part_names
    local, tol, band, lo, hi = [], [], [], [], []
    for name, cols in zip(names, parts):
        p = model.parts[name]
        t = (
            np.asarray(p.marker_tolerance_mm, dtype=float)
            if p.marker_tolerance_mm is not None
            else np.full(len(cols), p.tolerance_mm)
        )
        b = np.minimum(p.tolerance_mm, t[:, None] + t[None, :])
        if p.marker_tolerance_mm is None:
            b = np.full_like(b, p.tolerance_mm)
        x = fit_pts[:, cols]
        d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=3)
        with warnings.catch_warnings():  # a pair never seen together: NaN, no warning
            warnings.simplefilter("ignore", RuntimeWarning)
            lo.append(np.nanmin(d, axis=0) if len(d) else np.full(b.shape, np.nan))
            hi.append(np.nanmax(d, axis=0) if len(d) else np.full(b.shape, np.nan))
        local.append(np.asarray(p.local_mm, dtype=float))
        tol.append(t)
        band.append(b)
    neighbours = [[] for _ in names]
    link_bands = [[] for _ in names]
    for lk in model.links:
        a, b = names.index(lk.part_a), names.index(lk.part_b)
        neighbours[a].append(b)
        neighbours[b].append(a)
        for ma, mb, blo, bhi in lk.bands:
            ca, cb = seg_markers.index(ma), seg_markers.index(mb)
            link_bands[a].append((b, ca, cb, float(blo), float(bhi)))
            link_bands[b].append((a, cb, ca, float(blo), float(bhi)))
    col_parts: dict = {}
    for i, cols in enumerate(parts):
        for c in cols:
            col_parts.setdefault(c, []).append(i)
    extra_bands = {
        seg_markers.index(m): [
            (names.index(pn), seg_markers.index(pm), float(a), float(b)) for pn, pm, a, b in bands
        ]
        for m, bands in model.extras.items()
    }
    return WhyContext(
        names,
        parts,
        local,
        tol,
        band,
        lo,
        hi,
        neighbours,
        link_bands,
        col_parts,
        extra_parts,
        extra_bands,
        to_col,
        list(seg_markers),
    )


def _kabsch(a: np.ndarray, b: np.ndarray):
    """R, t minimizing |R a + t - b| over the rows."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    dd = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, dd]) @ u.T
    return r, cb - r @ ca


def shape_excess(ctx: WhyContext, p: int, pos: np.ndarray) -> dict | None:
    """How far the part's seen markers ``pos`` (m, 3; NaN: not seen) are from its model, fitted to
    them (None if < 3 seen): ``pos_mm`` the largest residual beyond the marker's tolerance,
    ``dist_mm`` the largest pair distance error beyond its band, ``excess_mm`` the larger (> 0:
    beyond what the search accepts), ``fit_beyond_mm`` how far a pair distance lies outside the
    range of the fit frames (> COVER_SLACK_MM: not covered), ``rms_mm``."""
    seen = np.isfinite(pos[:, 0])
    if seen.sum() < 3:
        return None
    loc, x = ctx.local[p][seen], pos[seen]
    r, t = _kabsch(loc, x)
    res = np.linalg.norm(x - (loc @ r.T + t), axis=1)
    iu = np.triu_indices(int(seen.sum()), 1)
    d = np.linalg.norm(x[:, None] - x[None, :], axis=2)[iu]
    d0 = np.linalg.norm(loc[:, None] - loc[None, :], axis=2)[iu]
    band = ctx.band[p][np.ix_(seen, seen)][iu]
    lo, hi = ctx.fit_lo[p][np.ix_(seen, seen)][iu], ctx.fit_hi[p][np.ix_(seen, seen)][iu]
    out = np.where(np.isfinite(lo), np.maximum(lo - d, d - hi), 0.0)
    pos_mm = float((res - ctx.tol[p][seen]).max())
    dist_mm = float((np.abs(d - d0) - band).max())
    return dict(
        pos_mm=pos_mm,
        dist_mm=dist_mm,
        excess_mm=max(pos_mm, dist_mm),
        fit_beyond_mm=float(max(0.0, out.max())),
        rms_mm=float(np.sqrt(np.mean(res**2))),
        num_seen=int(seen.sum()),
    )


def _flags(pose) -> str:
    on = [f for f in FLAGS if getattr(pose, f, False)]
    return "+".join(on) if on else "none"


def why_frame(
    ctx: WhyContext,
    truth: np.ndarray,
    pts: np.ndarray,
    assignment: np.ndarray,
    parts: dict,
    candidates: dict,
) -> list[dict]:
    """One event per wrong label and per identifiable marker left unlabeled, each a dict with
    ``cause`` (one of the W_ / U_ strings), ``part`` (the labeled / the missed marker's part) and
    details. ``parts`` / ``candidates``: the frame's ``LabelResult.parts`` and ``.candidates``."""
    names = ctx.part_names
    where = {int(t): i for i, t in enumerate(truth) if t >= 0}
    in_view = [sum(c in where for c in cols) for cols in ctx.parts]
    ident_part = [n >= 3 for n in in_view]
    found = [bool(parts[n].found) for n in names]
    lab_col = np.where(assignment >= 0, ctx.to_col[np.clip(assignment, 0, None)], -1)

    def parts_of(col: int) -> list[int]:
        return ctx.col_parts.get(col, ctx.extra_parts.get(col, []))

    def pick(ps: list[int]) -> int:
        return next((q for q in ps if found[q]), ps[0])

    events = []
    dup_ok = {i for i in range(len(truth)) if truth[i] <= DUP and assignment[i] >= 0 and lab_col[i] == DUP - truth[i]}
    by_dup = {int(DUP - truth[i]) for i in dup_ok}
    wrong = [i for i in range(len(truth)) if assignment[i] >= 0 and lab_col[i] != truth[i] and i not in dup_ok]
    same: dict = {}
    for i in wrong:
        t = int(truth[i])
        if t >= 0 and set(parts_of(t)) & set(parts_of(int(lab_col[i]))):
            q = pick(sorted(set(parts_of(t)) & set(parts_of(int(lab_col[i])))))
            same[q] = same.get(q, 0) + 1
    for i in wrong:
        lc, t = int(lab_col[i]), int(truth[i])
        kind = "part marker" if lc in ctx.col_parts else "extra"
        lp = pick(parts_of(lc))
        common = sorted(set(parts_of(t)) & set(parts_of(lc))) if t >= 0 else []
        truth_part = ""
        if t == GHOST:
            cause = W_GHOST
        elif t < 0:
            cause = W_DISTRACTOR
        elif not parts_of(t):
            cause, truth_part = W_OUTSIDE, ctx.seg_markers[t]
        elif common:
            lp = pick(common)
            cause = W_TURNED if same.get(lp, 0) >= 3 else W_SWAP
            truth_part = names[lp]
        else:
            cause = W_OTHER
            truth_part = "/".join(names[q] for q in parts_of(t))
        events.append(
            dict(
                kind="wrong",
                cause=f"{cause}, labeled as {kind}",
                part=names[lp],
                label=ctx.seg_markers[lc],
                truth=truth_part,
                flags=_flags(parts[names[lp]]),
            )
        )
    for t, i in where.items():
        if assignment[i] >= 0 or t in by_dup:
            continue
        if t in ctx.col_parts:
            ps = [q for q in ctx.col_parts[t] if ident_part[q]]
            if not ps:
                continue
            p = pick(ps)
            pose = parts[names[p]]
            ev = dict(
                kind="unlabeled", part=names[p], marker=ctx.seg_markers[t], in_view=in_view[p]
            )
            if found[p]:
                if pose.num_ambiguous > 0:
                    ev["cause"] = U_AMBIGUOUS
                    ev["num_ambiguous"] = int(pose.num_ambiguous)
                else:
                    k = ctx.parts[p].index(t)
                    x = np.asarray(pose.rotation) @ ctx.local[p][k] + np.asarray(pose.translation)
                    ev["residual_mm"] = float(np.linalg.norm(pts[i] - x))
                    ev["tolerance_mm"] = float(ctx.tol[p][k])
                    ev["cause"] = (
                        U_UNMATCHED if ev["residual_mm"] > ev["tolerance_mm"] else U_UNMATCHED_IN
                    )
                ev["flags"] = _flags(pose)
            else:
                pos = np.array(
                    [pts[where[c]] if c in where else [np.nan] * 3 for c in ctx.parts[p]]
                )
                sh = shape_excess(ctx, p, pos)
                ev.update(sh)
                nb = ctx.neighbours[p]
                if candidates[names[p]] == 0:
                    ev["cause"] = U_BEYOND if sh["excess_mm"] > 0 else U_NO_CANDIDATE
                elif not nb:
                    ev["cause"] = U_REJ_NO_LINKS
                elif any(found[q] for q in nb):
                    d = [
                        np.linalg.norm(pts[where[c]] - pts[where[cq]])
                        for q, c, cq, _, _ in ctx.link_bands[p]
                        if found[q] and c in where and cq in where
                    ]
                    bad = [
                        max(lo - x, x - hi)
                        for x, (q, c, cq, lo, hi) in zip(
                            d,
                            [
                                b
                                for b in ctx.link_bands[p]
                                if found[b[0]] and b[1] in where and b[2] in where
                            ],
                        )
                    ]
                    ev["link_beyond_mm"] = float(max(bad)) if bad else float("nan")
                    ev["cause"] = U_REJ_LINK if bad and max(bad) > 0 else U_REJ_NEIGHBOUR
                else:
                    ev["cause"] = U_REJ_ISOLATED
            events.append(ev)
        elif t in ctx.extra_parts:
            ps = ctx.extra_parts[t]
            if not any(ident_part[q] for q in ps):
                continue
            ev = dict(
                kind="unlabeled", part="/".join(names[q] for q in ps), marker=ctx.seg_markers[t]
            )
            if not any(found[q] for q in ps):
                ev["cause"] = U_EXTRA_NO_PART
            else:
                bands = [
                    (pts[where[pc]], lo, hi)
                    for q, pc, lo, hi in ctx.extra_bands[t]
                    if found[q] and pc in where
                ]
                bad = max(
                    [
                        max(lo - d, d - hi)
                        for d, lo, hi in [
                            (float(np.linalg.norm(pts[i] - x)), lo, hi) for x, lo, hi in bands
                        ]
                    ],
                    default=0.0,
                )
                ev["band_beyond_mm"] = bad
                if not bands:
                    ev["cause"] = U_EXTRA_UNSEEN
                elif bad > 0:
                    ev["cause"] = U_EXTRA_BAND
                else:
                    # Another observed point (marker, ghost or distractor) inside every band too.
                    ok = np.ones(len(pts), dtype=bool)
                    for x, lo, hi in bands:
                        d = np.linalg.norm(pts - x, axis=1)
                        ok &= (d >= lo) & (d <= hi)
                    ok[i] = False
                    ev["rivals"] = int(ok.sum())
                    ev["cause"] = U_EXTRA_RIVAL if ok.any() else U_EXTRA_HOLDS
            events.append(ev)
    return events


@dataclass
class WhyTally:
    """The events of one take and mode, counted."""

    identifiable: int = 0
    causes: dict = field(default_factory=dict)  # cause -> count
    examples: dict = field(default_factory=dict)  # cause -> an event (the one of largest excess)
    wrong_flags: dict = field(default_factory=dict)  # "cause|flags" -> count
    wrong_pairs: dict = field(default_factory=dict)  # "labeled part -> truth" -> count
    not_found: dict = field(
        default_factory=dict
    )  # part -> [excess, pos, dist, fit_beyond, covered, link] lists

    def add(self, ev: dict, frame: int) -> None:
        c = ev["cause"]
        self.causes[c] = self.causes.get(c, 0) + 1
        ev = {**ev, "frame": frame}
        old = self.examples.get(c)
        if old is None or ev.get("excess_mm", 0.0) > old.get("excess_mm", 0.0):
            self.examples[c] = ev
        if ev["kind"] == "wrong":
            k = f"{c}|{ev['flags']}"
            self.wrong_flags[k] = self.wrong_flags.get(k, 0) + 1
            k = f"{ev['part']} <- {ev['truth'] or c.split(':')[1].split(',')[0].strip()}"
            self.wrong_pairs[k] = self.wrong_pairs.get(k, 0) + 1
        if "excess_mm" in ev:
            s = self.not_found.setdefault(ev["part"], [[], [], [], [], [], []])
            for lst, v in zip(
                s,
                (
                    ev["excess_mm"],
                    ev["pos_mm"],
                    ev["dist_mm"],
                    ev["fit_beyond_mm"],
                    ev["fit_beyond_mm"] <= COVER_SLACK_MM,
                    ev.get("link_beyond_mm", float("nan")),
                ),
            ):
                lst.append(v)


def why_take(
    name: str, folder: Path, max_frames: int, seed: int, options: dict, modes=MODES
) -> dict:
    """{mode: WhyTally} of one take."""
    model, seg, runs, runs_idx, fit_pts = prepare_full(name, folder, max_frames, seed)
    ctx = why_context(model, seg.markers, fit_pts)
    out = {}
    for mode in modes:
        assigned, _, kept = label_mode(model, runs, mode, options, keep=True)
        tally = WhyTally()
        for (frames, truth), a, res, idx in zip(runs, assigned, kept, runs_idx):
            for k in range(len(truth)):
                tally.identifiable += score(truth[k], a[k], ctx.to_col, ctx.parts, ctx.extra_parts)[
                    "identifiable"
                ]
                for ev in why_frame(ctx, truth[k], frames[k], a[k], res[k][0], res[k][1]):
                    tally.add(ev, int(idx[k]))
        out[mode] = tally
    return out


def _median_pos(v: np.ndarray) -> float:
    """Median of the positive entries of ``v`` (NaN if none)."""
    return float(np.median(v[v > 0])) if (v > 0).any() else float("nan")


def why_report(tallies: dict, modes) -> str:
    """The tables of --why: ``tallies`` {take: {mode: WhyTally}}."""
    pct = lambda a, b: 100.0 * a / b if b else float("nan")  # noqa: E731
    lines = ["## Causes of misses over all takes (% of identifiable markers of the mode)", ""]
    ident = {m: sum(t[m].identifiable for t in tallies.values() if m in t) for m in modes}
    total: dict = {}
    for t in tallies.values():
        for m, tal in t.items():
            for c, n in tal.causes.items():
                total.setdefault(c, {}).setdefault(m, 0)
                total[c][m] += n
    lines.append("| cause | " + " | ".join(f"{m} n | {m} %" for m in modes) + " | takes |")
    lines.append("|" + "---|" * (2 + 2 * len(modes)))
    order = sorted(total, key=lambda c: -sum(total[c].values()))
    for c in order:
        ntakes = sum(1 for t in tallies.values() if any(tal.causes.get(c) for tal in t.values()))
        lines.append(
            f"| {c} | "
            + " | ".join(
                f"{total[c].get(m, 0)} | {pct(total[c].get(m, 0), ident[m]):.2f}" for m in modes
            )
            + f" | {ntakes} |"
        )
    lines.append(
        "| identifiable markers | " + " | ".join(f"{ident[m]} | 100" for m in modes) + " | |"
    )
    lines += [
        "",
        "## Top 3 causes per take and mode (count, % of the take's identifiable markers)",
        "",
        "events % = all events (unlabeled identifiable markers and wrong labels) per identifiable "
        "marker",
        "",
        "| take | mode | events % | 1st | 2nd | 3rd |",
        "|---|---|---|---|---|---|",
    ]
    for take, t in tallies.items():
        for m, tal in t.items():
            top = sorted(tal.causes.items(), key=lambda kv: -kv[1])[:3]
            cells = [f"{c} {n} ({pct(n, tal.identifiable):.2f} %)" for c, n in top] + ["-"] * (
                3 - len(top)
            )
            lines.append(
                f"| {take} | {m} | {pct(sum(tal.causes.values()), tal.identifiable):.2f} | "
                + " | ".join(cells)
                + " |"
            )
    lines += [
        "",
        "## Wrong labels by the state of the labeled part (all takes)",
        "",
        "| mode | cause | " + " | ".join(FLAGS) + " | none |",
        "|" + "---|" * (3 + len(FLAGS)),
    ]
    for m in modes:
        per: dict = {}
        for t in tallies.values():
            if m not in t:
                continue
            for k, n in t[m].wrong_flags.items():
                c, fl = k.split("|")
                row = per.setdefault(c, dict.fromkeys(FLAGS + ("none",), 0))
                for f in fl.split("+") if fl != "none" else ["none"]:
                    row[f] += n
        for c in sorted(per, key=lambda c: -total[c].get(m, 0)):
            lines.append(
                f"| {m} | {c} | " + " | ".join(str(per[c][f]) for f in FLAGS + ("none",)) + " |"
            )
    lines += [
        "",
        "(a label can count under several states; none = found by the plain search)",
        "",
        "## Most frequent wrong labels: labeled part <- what the point was (stream)",
        "",
        "| take | labeled part <- truth | n |",
        "|---|---|---|",
    ]
    pairs = [
        (take, k, n)
        for take, t in tallies.items()
        if "stream" in t
        for k, n in t["stream"].wrong_pairs.items()
    ]
    for take, k, n in sorted(pairs, key=lambda x: -x[2])[:20]:
        lines.append(f"| {take} | {k} | {n} |")
    for m in [m for m in ("stream",) if m in modes] or list(modes)[:1]:
        lines += [
            "",
            f"## Parts not found with >= 3 markers in view ({m}): their markers' fit to the model",
            "",
            "excess = largest residual beyond the marker's tolerance or pair distance error beyond "
            "its band (mm) of the model fitted to the true points; not covered = a pair distance "
            f"outside the fit frames' range by > {COVER_SLACK_MM:g} mm; link band broken = the"
            " true points "
            "break a distance band to a found neighbour (candidates rejected)",
            "",
            "| take | part | missed markers | beyond tol % | excess median mm | p90 | max | "
            "not covered % | beyond fit median mm | link band broken % | "
            "beyond link band median mm |",
            "|" + "---|" * 11,
        ]
        rows = []
        for take, t in tallies.items():
            if m not in t:
                continue
            for part, (ex, _, _, fb, cov, lb) in t[m].not_found.items():
                ex, fb, lb = np.asarray(ex), np.asarray(fb), np.asarray(lb)
                lb = lb[np.isfinite(lb)]
                rows.append(
                    (
                        len(ex),
                        f"| {take} | {part} | {len(ex)} | {pct((ex > 0).sum(), len(ex)):.0f} | "
                        f"{np.median(ex):.1f} | {np.percentile(ex, 90):.1f} | {ex.max():.1f} | "
                        f"{pct(len(cov) - sum(cov), len(cov)):.0f} | {np.median(fb):.1f} | "
                        f"{pct((lb > 0).sum(), len(ex)):.0f} | "
                        f"{_f(_median_pos(lb), '.1f')} |",
                    )
                )
        lines += [r for _, r in sorted(rows, key=lambda x: -x[0])[:30]]
    lines += [
        "",
        "## An example of each cause (stream, the event of largest excess, take frame index)",
        "",
    ]
    for c in order:
        ex = next(
            (
                (take, t["stream"].examples[c])
                for take, t in sorted(
                    tallies.items(),
                    key=lambda kv: -kv[1].get("stream", WhyTally()).causes.get(c, 0),
                )
                if "stream" in t and c in t["stream"].examples
            ),
            None,
        )
        if ex is None:
            continue
        take, ev = ex
        detail = ", ".join(
            f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}"
            for k, v in ev.items()
            if k not in ("cause", "kind")
        )
        lines.append(f"- {c}: {take}: {detail}")
    return "\n".join(lines)


def available(names: list[str] | None):
    """(name, folder) of the takes to run, and notes on those skipped."""
    out, notes = [], []
    for name, folder in TAKES:
        if names and not any(n in name for n in names):
            continue
        if not (folder / name).is_file():
            notes.append(f"{name}: skipped, not found in {folder}")
        elif not segments_path(name, folder).is_file():
            notes.append(f"{name}: skipped, no segments file")
        else:
            out.append((name, folder))
    return out, notes


def _f(v: float, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def table(rows: list[Row]) -> str:
    head = (f"| take | mode | frames | correct % | parts % | wrong % | unlab % | ghost % | F1 % | "
            f"us/f | p99.9 us | max us | goals |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        fails = [k for k, ok in r.passes().items() if not ok]
        lines.append(f"| {r.take} | {r.mode} | {r.frames} | {_f(r.correct, '.2f')} | "
                     f"{_f(r.parts, '.2f')} | {_f(r.wrong, '.3f')} | {_f(r.unlabeled, '.2f')} | {_f(r.ghosts, '.2f')} | "
                     f"{_f(r.f1, '.2f')} | {_f(r.us_mean, '.1f')} | {_f(r.us_p999, '.0f')} | "
                     f"{_f(r.us_max, '.0f')} | {'pass' if not fails else 'FAIL ' + ','.join(fails)} |")
    return "\n".join(lines)


def compare(rows: list[Row], before_path: Path) -> tuple[str, bool]:
    """Per take and mode the change of correct and wrong against a saved run; a take is worse
    when correct fell or wrong rose (by more than 0.005 points)."""
    saved = json.loads(before_path.read_text())
    before = {(r["take"], r["mode"]): r for r in saved["rows"]}
    lines = ["| take | mode | correct % | d correct | wrong % | d wrong | |", "|" + "---|" * 7]
    differ = sorted({r.take for r in rows if (r.take, r.mode) in before
                     and before[(r.take, r.mode)]["frames"] != r.frames})
    if differ:
        lines.insert(0, f"note: other test frames than {before_path} (--frames / --seed "
                     f"{saved.get('frames')} / {saved.get('seed')}) on {', '.join(differ)}: "
                     "compare like with like\n")
    worse = False
    for r in rows:
        b = before.get((r.take, r.mode))
        if b is None:
            lines.append(f"| {r.take} | {r.mode} | {_f(r.correct, '.2f')} | new | {_f(r.wrong, '.3f')} | new | |")
            continue
        dc, dw = r.correct - b["correct"], r.wrong - b["wrong"]
        bad = dc < -0.005 or dw > 0.005
        worse = worse or bad
        lines.append(f"| {r.take} | {r.mode} | {_f(r.correct, '.2f')} | {dc:+.2f} | {_f(r.wrong, '.3f')} | "
                     f"{dw:+.3f} | {'WORSE' if bad else ''} |")
    return "\n".join(lines), worse


def _options(items) -> dict:
    from ptmocap.label import parse_labeler_option

    out = {}
    for it in items:
        try:
            k, v = parse_labeler_option(it)
        except ValueError as e:
            raise SystemExit(f"label_eval.py: --option: {e}")
        out[k] = v
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--takes", nargs="+", metavar="NAME", help="only takes whose file name contains NAME")
    ap.add_argument("--frames", type=int, default=DEFAULT_FRAMES,
                    help=f"test frames per take at most, as evenly spaced runs of {RUN} (default {DEFAULT_FRAMES})")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                    help="a labeler option (LabelerOptions), repeatable")
    ap.add_argument("--json", type=Path, help="write the rows (and counts) to this file")
    ap.add_argument("--compare", type=Path, metavar="BEFORE.json",
                    help="print the change against a saved run; exit 1 if any take got worse")
    ap.add_argument("--check", action="store_true", help="exit 1 if a goal is missed")
    ap.add_argument("--sweep", metavar="KEY=V1,V2,...",
                    help="label every take with each value of one labeler option; correct/wrong per take")
    ap.add_argument("--why", action="store_true",
                    help="instead of the table: the cause of every wrong label and of every "
                         "identifiable marker left unlabeled, over all takes and per take "
                         "(with --json: the counts)")
    args = ap.parse_args(argv)
    if args.frames < 1:
        ap.error("--frames must be >= 1")
    options = _options(args.option)
    takes, notes = available(args.takes)
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    if not takes:
        print("label_eval.py: no take to evaluate", file=sys.stderr)
        return 1
    if args.sweep:
        return sweep(takes, args, options)
    if args.why:
        return why_main(takes, args, options, notes)
    rows: list[Row] = []
    t_all = time.perf_counter()
    for name, folder in takes:
        t0 = time.perf_counter()
        try:
            got = evaluate_take(name, folder, args.frames, args.seed, options, args.modes)
        except Exception as e:  # a take that cannot run is a note in the table, not a traceback
            print(f"note: {name}: not evaluated: {type(e).__name__}: {e}", file=sys.stderr)
            notes.append(f"{name}: not evaluated: {e}")
            continue
        rows += got
        print(f"{name}: {time.perf_counter() - t0:.1f} s  " +
              "  ".join(f"{r.mode} {r.correct:.2f}/{r.wrong:.3f}" for r in got), file=sys.stderr)
    wall = time.perf_counter() - t_all
    print(table(rows))
    print(f"\n{len({r.take for r in rows})} takes, {wall:.0f} s; goals: stream/offline correct >= 99.5 %, "
          f"wrong <= 0.2 %; frame correct >= 98 %; stream p99.9 <= {GOAL_P999_US:.0f} us, "
          f"max <= {GOAL_MAX_US:.0f} us")
    for n in notes:
        print(f"note: {n}")
    for name, c in RECONCILED.items():
        if c["unnamed"]:
            print(f"note: {name}: of {c['unnamed']} unnamed points in the test frames, {c['duplicates']} are a "
                  f"named marker reconstructed twice and {c['fragments']} the marker itself where the lab "
                  "left it unnamed (reconcile())")
    if args.json:
        args.json.write_text(json.dumps({"frames": args.frames, "seed": args.seed, "options": options,
                                         "notes": notes, "wall_s": wall, "reconciled": RECONCILED,
                                         "rows": [asdict(r) for r in rows]}, indent=1))
    code = 0
    if args.compare:
        text, worse = compare(rows, args.compare)
        print("\n" + text)
        code = 1 if worse else code
    if args.check and any(not ok for r in rows for ok in r.passes().values()):
        code = 1
    return code


def why_main(takes, args, options: dict, notes: list) -> int:
    tallies = {}
    t_all = time.perf_counter()
    for name, folder in takes:
        t0 = time.perf_counter()
        try:
            tallies[name] = why_take(name, folder, args.frames, args.seed, options, args.modes)
        except Exception as e:  # a take that cannot run is a note, not a traceback
            print(f"note: {name}: not evaluated: {type(e).__name__}: {e}", file=sys.stderr)
            notes.append(f"{name}: not evaluated: {e}")
            continue
        print(
            f"{name}: {time.perf_counter() - t0:.1f} s  "
            + "  ".join(
                f"{m} {sum(t.causes.values())}/{t.identifiable}" for m, t in tallies[name].items()
            ),
            file=sys.stderr,
        )
    print(why_report(tallies, args.modes))
    print(f"\n{len(tallies)} takes, {time.perf_counter() - t_all:.0f} s")
    for n in notes:
        print(f"note: {n}")
    for name, c in RECONCILED.items():
        if c["unnamed"]:
            print(f"note: {name}: of {c['unnamed']} unnamed points in the test frames, {c['duplicates']} are a "
                  f"named marker reconstructed twice and {c['fragments']} the marker itself where the lab "
                  "left it unnamed (reconcile())")
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "frames": args.frames,
                    "seed": args.seed,
                    "options": options,
                    "notes": notes,
                    "why": {
                        take: {m: asdict(t) for m, t in v.items()} for take, v in tallies.items()
                    },
                },
                indent=1,
                default=float,
            )
        )
    return 0


def sweep(takes, args, options: dict) -> int:
    from ptmocap.label import parse_labeler_option

    key, _, values = args.sweep.partition("=")
    vals = [parse_labeler_option(f"{key}={v}")[1] for v in values.split(",") if v.strip()]
    if not vals:
        raise SystemExit("label_eval.py: --sweep: expected KEY=V1,V2,...")
    print(f"sweep {key}: correct % / wrong % per take, mode and value")
    print(f"| take | mode | " + " | ".join(f"{key}={v}" for v in vals) + " |")
    print("|" + "---|" * (2 + len(vals)))
    for name, folder in takes:
        model, seg, runs = prepare(name, folder, args.frames, args.seed)
        to_col, parts, extra_parts = part_columns(model, seg.markers)
        for mode in args.modes:
            cells = []
            for v in vals:
                assigned, times = label_mode(model, runs, mode, {**options, key: v})
                total: dict = {}
                for (_, truth), a in zip(runs, assigned):
                    for k in range(len(truth)):
                        for kk, c in score(truth[k], a[k], to_col, parts, extra_parts).items():
                            total[kk] = total.get(kk, 0) + c
                r = summarize(name, mode, total, times)
                cells.append(f"{r.correct:.2f} / {r.wrong:.3f}")
            print(f"| {name} | {mode} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.path.append(str(ROOT / "python"))  # PYTHONPATH (a build, a snapshot) comes first
    sys.exit(main())
