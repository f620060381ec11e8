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
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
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
    """Fits the model and makes the unlabeled test runs. Returns (model, seg names, part
    columns, extra parts, runs) with runs a list of (frames (F, N, 3), truth (F, N))."""
    from label_accuracy import make_frames
    from ptmocap.model_fit import fit_model

    take, seg, pts, distract = load(name, folder)
    cols = [take.labels.index(m) for m in seg.markers]
    seg_pts = pts[:, cols]
    seen = np.flatnonzero(np.isfinite(seg_pts[..., 0]).any(axis=1))
    n_fit = int(round(FIT_FRACTION * len(seen)))
    model, _ = fit_model(seg, pts, take.labels, frames=seen[:n_fit], margin_mm=MARGIN_MM,
                         noise_mm=NOISE_MM)
    test = seen[n_fit:]
    rng = np.random.default_rng(seed)
    runs = []
    for frames_idx in select_runs(test, max_frames):
        frames, truth, _ = make_frames(seg_pts[frames_idx], rng)
        if distract:
            d = pts[frames_idx][:, distract]
            d = d + rng.normal(0.0, NOISE_MM, d.shape)
            frames, truth = _append(frames, truth, d, rng)
        runs.append((frames, truth))
    return model, seg, runs


def _append(frames, truth, extra, rng):
    """Adds the (F, K, 3) ``extra`` points (NaN = absent) as distractors, shuffled in."""
    f = frames.shape[0]
    out_f = np.concatenate([frames, np.full((f, extra.shape[1], 3), np.nan)], axis=1)
    out_t = np.concatenate([truth, np.full((f, extra.shape[1]), PAD)], axis=1)
    for k in range(f):
        rows = [x for x in frames[k] if np.isfinite(x[0])]
        ids = [int(t) for t, x in zip(truth[k], frames[k]) if np.isfinite(x[0])]
        for x in extra[k]:
            if np.isfinite(x).all():
                rows.append(x)
                ids.append(DISTRACTOR)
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
    labeled = assignment >= 0
    ok = real & labeled & (lab_col == truth)
    is_id = np.array([bool(r) and int(t) in ident for r, t in zip(real, truth)], dtype=bool)
    other = (truth == GHOST) | (truth == DISTRACTOR)
    c["identifiable"] = int(is_id.sum())
    c["id_correct"] = int((is_id & ok).sum())
    c["id_unlabeled"] = int((is_id & ~labeled).sum())
    is_part = np.array([bool(r) and int(t) in in_parts for r, t in zip(real, truth)], dtype=bool)
    c["id_part"] = int(is_part.sum())
    c["id_part_correct"] = int((is_part & ok).sum())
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


def label_mode(model, runs, mode: str, options: dict):
    """Labels every run in ``mode``; returns (list per run of assignments (F, N), times us)."""
    from ptmocap.label import Labeler

    if mode == "frame":
        lab = Labeler(model, threads=1, **options)
    elif mode == "stream":
        lab = Labeler(model, threads=1, use_prior=True, **options)
    else:
        lab = Labeler(model, threads=1, use_prior=True,
                      **{"bidirectional": True, "prior_chunk": 256, **options})
    out, times = [], []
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
    return out, times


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
    if args.json:
        args.json.write_text(json.dumps({"frames": args.frames, "seed": args.seed, "options": options,
                                         "notes": notes, "wall_s": wall,
                                         "rows": [asdict(r) for r in rows]}, indent=1))
    code = 0
    if args.compare:
        text, worse = compare(rows, args.compare)
        print("\n" + text)
        code = 1 if worse else code
    if args.check and any(not ok for r in rows for ok in r.passes().values()):
        code = 1
    return code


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
