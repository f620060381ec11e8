#!/usr/bin/env python3
"""Several subjects in one volume (issue 28): scenes labeled as one body, identities over time.

Table A, the paper's Table 1 objects over time: 1..6 congruent rigid polyhedra (the cell's shape:
``make_table1_case(m, n)``, tolerance 2 mm) as identical subjects ``obj1``..``objN``, each on a
straight path through the volume's centre at its own angle (paths cross in plan; heights 300 mm
apart: with six objects their closest markers come 27-32 mm apart), swinging at 0.5-0.8 Hz (up
to 2.2 m/s) and turning; as many random markers as the cell has (n - 6 m, new every frame, >= 30 mm from
everything), 0.2 mm noise, 100 Hz, points shuffled. Labeled as one stream with the temporal
prior. A subject's identity is the object it labels first; ``correct`` counts labels of the
right marker of that object, among the objects' points; ``swaps`` the frames where a subject's
labels go to another object (goal 0); ``us/frame`` the median C++ time, ``ratio`` that against one
object.

Table B, two real takes played together: each take's model fitted on its fit blocks
(label_accuracy.py's protocol: alternate 1 s blocks, 10 % dropout, 2 ghosts per take, 0.5 mm
noise on the test frames), the second take put upright in the first's frame, turned about the
vertical by --turn degrees and moved so that its mean position lies --offset mm beside the
middle of the first's path (walking2 walks 4.5 m across the volume): the first walks past the
second, or through the second's path. Both takes' test frames (runs of 50 consecutive ones) play frame for frame
as one stream. ``findable`` is label_accuracy's (markers of parts with >= 3 visible markers), per
subject; ``wrong`` among labeled points; ``swaps`` frames where a subject's labels go to the other
subject's points. ``min_gap`` is the smallest distance between the two subjects' markers.

  PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/scene_eval.py [--frames 400]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

RATE_HZ = 100.0


def congruent_stream(num_objects: int, markers: int, cell_points: int, frames: int, seed: int,
                     noise_mm: float = 0.2):
    """Returns (scene, frames (F, N, 3), truth_subject (F, N), truth_marker (F, N)) for
    num_objects moving copies of the Table 1 cell (markers, cell_points)'s polyhedron."""
    from ptmocap import _core
    from ptmocap.label import BodyModel
    from ptmocap.scene import Scene

    core_model, _, _ = _core.make_table1_case(markers, cell_points, 1000 * markers + cell_points)
    full = BodyModel.from_core(core_model)
    part = next(iter(full.parts.values()))
    shape = np.asarray(part.local_mm)
    from ptmocap.label import Part

    one = BodyModel({"body": Part([f"m{k}" for k in range(markers)], shape, part.tolerance_mm)})
    scene = Scene.from_models([one], names=["obj"], counts=[num_objects])
    rng = np.random.default_rng(seed)
    n_random = cell_points - 6 * markers
    angle = np.pi * np.arange(num_objects) / max(1, num_objects) + rng.uniform(0, np.pi)
    height = (np.arange(num_objects) - (num_objects - 1) / 2.0) * 300.0
    freq = rng.uniform(0.5, 0.8, num_objects)
    phase = rng.uniform(0, 2 * np.pi, num_objects)
    axes = rng.normal(size=(num_objects, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    spin = rng.uniform(2.0, 6.0, num_objects)  # rad/s
    r0 = [_rotation(rng.normal(size=3)) for _ in range(num_objects)]
    n = num_objects * markers + n_random
    out = np.full((frames, n, 3), np.nan)
    ts = np.full((frames, n), -1, dtype=np.int64)
    tm = np.full((frames, n), -1, dtype=np.int64)
    for f in range(frames):
        t = f / RATE_HZ
        pts, subj, mk = [], [], []
        for k in range(num_objects):
            s = 700.0 * np.sin(2 * np.pi * freq[k] * t + phase[k])
            c = np.array([s * np.cos(angle[k]), s * np.sin(angle[k]), height[k]])
            rot = _rotation(axes[k] * spin[k] * t) @ r0[k]
            pts.append(shape @ rot.T + c)
            subj += [k] * markers
            mk += list(range(markers))
        world = np.concatenate(pts)
        world = world + rng.normal(0.0, noise_mm, world.shape)
        extra = []
        while len(extra) < n_random:
            x = rng.uniform(-1000, 1000, 3)
            if np.min(np.linalg.norm(np.concatenate([world] + [np.array(extra).reshape(-1, 3)]) - x, axis=1)) > 30:
                extra.append(x)
        allx = np.concatenate([world, np.array(extra).reshape(-1, 3)])
        subj += [-1] * n_random
        mk += [-1] * n_random
        perm = rng.permutation(n)
        out[f] = allx[perm]
        ts[f] = np.asarray(subj)[perm]
        tm[f] = np.asarray(mk)[perm]
    return scene, out, ts, tm


def _rotation(rotvec: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(rotvec))
    if theta < 1e-12:
        return np.eye(3)
    k = rotvec / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * kx @ kx


def label_stream(scene, frames: np.ndarray, prior: bool = True, threads: int = 1, **options):
    from ptmocap.label import Labeler

    lab = Labeler(scene.model, threads=threads, use_prior=prior, prior_chunk=max(1, len(frames)), **options)
    t0 = time.perf_counter()
    rs = lab.label_batch(frames)
    wall = time.perf_counter() - t0
    # The median: a busy machine's single slow frames would rule a mean of a few microseconds.
    return np.array([r.assignment for r in rs]), float(np.median([r.time_us for r in rs])), wall


def table_a(frames: int, seed: int, cells, max_objects: int = 6):
    from ptmocap.scene import identity_counts

    rows = []
    for m, n in cells:
        base_us = None
        for k in range(1, max_objects + 1):
            scene, pts, ts, tm = congruent_stream(k, m, n, frames, seed)
            a, us, _ = label_stream(scene, pts)
            c = identity_counts(scene, a, ts, tm, interchangeable=True)
            objects = int((ts >= 0).sum())
            base_us = us if k == 1 else base_us
            rows.append(dict(cell=f"{m}x6/{n}", objects=k, frames=frames, correct=100.0 * c["correct"] / objects,
                             wrong=100.0 * c["wrong"] / max(1, c["labeled"]), swaps=c["swaps"], us=us,
                             ratio=us / base_us))
    return rows


def two_takes(take_a: str, take_b: str, frames: int, seed: int, offset_mm: float, turn_deg: float,
              prior: bool = True):
    """The two takes as one scene stream: (metrics dict, per-subject dict)."""
    import label_accuracy as la
    from ptmocap.scene import Scene, identity_counts

    preps = []
    for k, name in enumerate((take_a, take_b)):
        seg, pts, model, test_frames, fr, truth, dropped = la.prepare(name, frames, seed + k, prior=True)
        preps.append((seg, model, fr, truth))
    f = min(len(p[2]) for p in preps)
    up_a = np.asarray(preps[0][1].up, dtype=float)
    # B into A's frame: its up onto A's up, then turned about it and moved across A's path.
    fr_a = preps[0][2][:f]
    fr_b = preps[1][2][:f]
    up_b = np.asarray(preps[1][1].up, dtype=float)
    r_up = _align(up_b, up_a)
    r_turn = _rotation(up_a * np.radians(turn_deg))
    mean_a = np.nanmean(fr_a.reshape(-1, 3), axis=0)
    mean_b = np.nanmean(fr_b.reshape(-1, 3), axis=0)
    track_a = np.nanmean(fr_a, axis=1)
    direction = track_a[-1] - track_a[0]
    direction -= up_a * (direction @ up_a)
    direction = direction / (np.linalg.norm(direction) + 1e-12)
    lateral = np.cross(up_a, direction)
    fb = (fr_b - mean_b) @ (r_turn @ r_up).T + mean_a + offset_mm * lateral
    model_b = preps[1][1]
    model_b.up = up_a
    names = [Path(take_a).stem.split("_")[-1], Path(take_b).stem.split("_")[-1]]
    if names[0] == names[1]:
        names = [names[0] + "a", names[1] + "b"]
    scene = Scene(names, [preps[0][1], model_b])
    # Columns of each take's segments markers -> the subject's own marker index.
    truth_s, truth_m = [], []
    for k, (seg, model, _fr, truth) in enumerate(preps):
        to_local = np.full(len(seg.markers) + 1, -1)
        for i, name in enumerate(seg.markers):
            to_local[i] = model.marker_names.index(name)
        t = truth[:f]
        truth_m.append(np.where(t >= 0, to_local[np.clip(t, 0, None)], t))
        truth_s.append(np.where(t >= 0, k, t))
    pts = np.concatenate([fr_a, fb], axis=1)
    ts = np.concatenate(truth_s, axis=1)
    tm = np.concatenate(truth_m, axis=1)
    from ptmocap.label import Labeler

    lab = Labeler(scene.model, threads=1, use_prior=prior, prior_chunk=la.RUN)
    rs = lab.label_batch(pts)
    a = np.array([r.assignment for r in rs])
    us = float(np.mean([r.time_us for r in rs]))
    # Two copies of one take are identical subjects: which is which is the labeler's choice in
    # each stream's first labeled frame, then kept.
    twins = take_a == take_b
    c = identity_counts(scene, a, ts, tm, interchangeable=twins, stream_starts=range(0, f, la.RUN))
    # Findable per subject, as label_accuracy: markers of parts with >= 3 visible markers.
    per = {}
    sub = scene.subject_of(a)
    loc = scene.local_marker(a)
    if twins:  # each stream's subjects renamed to the true subject they label most
        for s0 in range(0, f, la.RUN):
            block = sub[s0:s0 + la.RUN]
            votes = [np.bincount(ts[s0:s0 + la.RUN][(block == k) & (ts[s0:s0 + la.RUN] >= 0)], minlength=2)
                     for k in range(2)]
            if votes[0][1] + votes[1][0] > votes[0][0] + votes[1][1]:
                sub[s0:s0 + la.RUN] = np.where(block >= 0, 1 - block, block)
    for k, (seg, model, _fr, _truth) in enumerate(preps):
        part_local = [[model.marker_names.index(m) for m in ms] for ms in seg.parts.values()]
        findable = ok = 0
        for fi in range(f):
            mine = ts[fi] == k
            vis = set(tm[fi][mine].tolist())
            fset = set()
            for cols in part_local:
                if sum(c_ in vis for c_ in cols) >= 3:
                    fset.update(cols)
            fm = mine & np.isin(tm[fi], list(fset))
            findable += int(fm.sum())
            ok += int((fm & (sub[fi] == k) & (loc[fi] == tm[fi])).sum())
        per[scene.subject_names[k]] = (findable, ok)
    gap = np.inf
    for fi in range(f):
        xa, xb = fr_a[fi][np.isfinite(fr_a[fi, :, 0])], fb[fi][np.isfinite(fb[fi, :, 0])]
        if len(xa) and len(xb):
            gap = min(gap, float(np.min(np.linalg.norm(xa[:, None] - xb[None], axis=2))))
    return dict(frames=f, labeled=c["labeled"], wrong=c["wrong"], swaps=c["swaps"], us=us, min_gap=gap,
                findable=sum(v[0] for v in per.values()), findable_ok=sum(v[1] for v in per.values())), per


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation taking unit vector a onto unit vector b."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    s, c = float(np.linalg.norm(v)), float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        p = np.eye(3)[np.argmin(np.abs(a))]
        axis = np.cross(a, p)
        return _rotation(axis / np.linalg.norm(axis) * np.pi)
    return _rotation(v / s * np.arctan2(s, c))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=400, help="frames per stream")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--offset", default="0,500,1000",
                    help="table B: mm beside the middle of the first take's path (comma-separated)")
    ap.add_argument("--turn", type=float, default=90.0, help="table B: degrees about the vertical")
    ap.add_argument("--pairs", default="opensim-core_walking2.c3d+auto-marker-label_KneeltoProne01.c3d,"
                    "opensim-core_walking2.c3d+opensim-core_constraintTest.trc,"
                    "opensim-core_walking2.c3d+pyCGM_Movement_trial.c3d,"
                    "opensim-core_walking2.c3d+opensim-core_walking2.c3d",
                    help="table B: comma-separated TAKE_A+TAKE_B from tests/data")
    ap.add_argument("--skip-a", action="store_true")
    args = ap.parse_args(argv)
    if not args.skip_a:
        print("A. Table 1 objects over time (stream, temporal prior)")
        print(f"{'cell':9s} {'objects':>7s} {'frames':>6s} {'correct%':>9s} {'wrong%':>7s} {'swaps':>5s} "
              f"{'us/frame':>9s} {'ratio':>6s}")
        for r in table_a(args.frames, args.seed, [(4, 36), (6, 42)]):
            print(f"{r['cell']:9s} {r['objects']:7d} {r['frames']:6d} {r['correct']:9.2f} {r['wrong']:7.3f} "
                  f"{r['swaps']:5d} {r['us']:9.1f} {r['ratio']:6.2f}")
    print("\nB. Two real takes in one volume (stream, temporal prior)")
    print(f"{'subjects':26s} {'offset':>6s} {'frames':>6s} {'findable%':>9s} {'per subject':>24s} {'wrong%':>7s} {'swaps':>5s} "
          f"{'min_gap':>7s} {'us/frame':>8s}")
    for pair in args.pairs.split(","):
        a_name, b_name = pair.split("+")
        for offset in (float(o) for o in args.offset.split(",")):
            m, per = two_takes(a_name, b_name, args.frames, args.seed, offset, args.turn)
            each = " ".join(f"{100.0 * ok / max(1, n):.2f}" for n, ok in per.values())
            findable = 100.0 * m["findable_ok"] / max(1, m["findable"])
            print(f"{' + '.join(per):26s} {offset:6.0f} {m['frames']:6d} {findable:9.2f} "
                  f"{each:>24s} {100.0 * m['wrong'] / max(1, m['labeled']):7.3f} {m['swaps']:5d} "
                  f"{m['min_gap']:7.0f} {m['us']:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
