#!/usr/bin/env python3
"""Accuracy of extraction + reconstruction against the simulator's truth (issue 4).

Films the default studio (packaged config, shipped walking take, default noise) with
``ptmocap.sim``, extracts blobs from every image, reconstructs each frame without labels, and
compares with the truth:

* centroid error of isolated, unsaturated markers against the renderer's true projection;
* recall of markers drawn in >= 2 and >= 3 cameras, ghost points in the output;
* RMS 3D error of the correctly reconstructed points against that of triangulating the same
  centroids with the true correspondences (the oracle), over the markers both found.

Usage (from the repo root, with the extension built)::

    PYTHONPATH=build/<you>/python:python .venv/bin/python tools/bench/reconstruct_accuracy.py
    ... --frames 600 --cameras true|nominal --angles encoder|latched|true --write-centroids f.jsonl

``--cameras true`` (default) reconstructs with the simulator's true cameras, i.e. a perfectly
calibrated rig, so that the figures measure extraction and correspondence, not calibration;
``nominal`` shows the uncalibrated rig. ``--angles encoder`` interpolates the 1 kHz encoder log
plus the genlocked latch at each exposure (one frame of look-ahead); ``latched`` uses only the
genlocked reading; ``true`` the simulator's unquantised angles.
"""

from __future__ import annotations

import argparse
import sys
import time

import os

import numpy as np

DEBUG = bool(os.environ.get('PTM_ACCURACY_DEBUG'))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=None, help="studio YAML (default: packaged)")
    ap.add_argument("--take", default=None, help="motion (default: the simulator's shipped take)")
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--skip", type=int, default=0, help="frames to skip at the start")
    ap.add_argument("--cameras", choices=["true", "nominal"], default="true")
    ap.add_argument("--angles", choices=["encoder", "latched", "true"], default="encoder")
    ap.add_argument("--match-px", type=float, default=1.5, help="blob-to-truth match radius, px")
    ap.add_argument("--found-mm", type=float, default=10.0,
                    help="a point within this distance of its marker counts as found, mm")
    ap.add_argument("--write-centroids", default=None, help="also write the centroid file")
    ap.add_argument("--extract", action="append", default=[], metavar="FIELD=VALUE",
                    help="ExtractOptions field, e.g. --extract centroid_margin_px=1 (repeatable)")
    ap.add_argument("--reconstruct", action="append", default=[], metavar="FIELD=VALUE",
                    help="ReconstructOptions field, e.g. --reconstruct gate_mm=4 (repeatable)")
    args = ap.parse_args(argv)

    import ptmocap
    from ptmocap import _core, sim
    from ptmocap.extract import BLOB_MERGED, BLOB_SATURATED, BLOB_TOUCHES_BORDER, MarkerExtractor
    from ptmocap.reconstruct import CameraObservation, CentroidFrame, Reconstructor, write_centroids

    cfg = ptmocap.load_studio_config(args.config)
    studio = sim.SimulatedStudio(cfg, args.take) if args.take else sim.SimulatedStudio(cfg)
    true_cams = [c.to_core() for c in cfg.true_cameras()]
    cams = true_cams if args.cameras == "true" else cfg.nominal_cameras()
    ids = [c.id for c in cams]
    C = len(cams)
    def fields(items):
        out = {}
        for it in items:
            k, _, v = it.partition("=")
            out[k] = type(getattr(probe, k))(float(v)) if not isinstance(getattr(probe, k), bool) else v == "1"
        return out

    probe = _core.ExtractOptions()
    extractors = [MarkerExtractor(**fields(args.extract)) for _ in range(C)]
    probe = _core.ReconstructOptions()
    rec = Reconstructor(cams, **fields(args.reconstruct))

    enc_t: list[list[int]] = [[] for _ in range(C)]
    enc_a: list[list[np.ndarray]] = [[] for _ in range(C)]

    def add_samples(cams_idx, ts, angles):
        for c, t, a in zip(cams_idx, ts, angles):
            if enc_t[c] and t <= enc_t[c][-1]:
                continue
            enc_t[c].append(int(t))
            enc_a[c].append(np.asarray(a, dtype=float))

    # Accumulators.
    cent_err = []  # (du, dv) of isolated markers
    cent_diam = []  # their image diameters, px
    missed_matched = [0, 0]  # missed markers with >= 2 / < 2 matched centroids
    seen2 = found2 = seen3 = found3 = 0
    out_points = ghosts = impure = 0
    err_ours, err_oracle, err_ours_all, err_oracle_all = [], [], [], []
    t_extract = t_rec = 0.0
    n_images = n_frames = 0
    flagged_frames = 0
    centroid_frames = []

    pending = None
    frames_iter = studio.frames(args.skip + args.frames + 1)

    def process(fr, blobs_per_cam):
        nonlocal seen2, found2, seen3, found3, out_points, ghosts, impure, t_rec, n_frames, flagged_frames
        truth = fr.truth
        obs = []
        for c in range(C):
            if args.angles == "true":
                pan, tilt = truth.pan_tilt[c]
            elif args.angles == "latched":
                pan, tilt = fr.encoder_angles[c]
            else:
                tr = _core.EncoderTrack(np.asarray(enc_t[c], dtype=np.int64),
                                        np.array([a[0] for a in enc_a[c]]),
                                        np.array([a[1] for a in enc_a[c]]))
                status, pan, tilt = tr.at(int(fr.timestamp_ns))
                if status != _core.AngleStatus.OK:
                    pan = tilt = None
            b = blobs_per_cam[c]
            obs.append(CameraObservation(ids[c], b.xy, pan, tilt, None, b.flags))
        if args.write_centroids:
            centroid_frames.append(CentroidFrame(int(fr.index), int(fr.timestamp_ns), obs))
        t0 = time.perf_counter()
        res = rec.reconstruct_frame(fr.index, fr.timestamp_ns, obs)
        t_rec += time.perf_counter() - t0
        n_frames += 1
        if res.flags:
            flagged_frames += 1
        # Match blobs to drawn markers (nearest within match_px, one blob per marker).
        M = truth.points.shape[0]
        blob_marker = []
        for c in range(C):
            xy = blobs_per_cam[c].xy
            lab = np.full(len(xy), -1)
            drawn = np.flatnonzero(truth.drawn[c])
            if len(xy) and len(drawn):
                d = np.linalg.norm(xy[:, None, :] - truth.pixels[c][drawn][None], axis=2)
                j = d.argmin(axis=1)
                ok = d[np.arange(len(xy)), j] <= args.match_px
                best: dict[int, tuple[float, int]] = {}
                for i in np.flatnonzero(ok):
                    m = int(drawn[j[i]])
                    if m not in best or d[i, j[i]] < best[m][0]:
                        best[m] = (float(d[i, j[i]]), int(i))
                for m, (_, i) in best.items():
                    lab[i] = m
            blob_marker.append(lab)
            # Centroid accuracy: isolated (no other drawn marker within 3 radii), unsaturated,
            # not at the border, not merged.
            fl = blobs_per_cam[c].flags
            for i in np.flatnonzero(lab >= 0):
                m = lab[i]
                if fl[i] & (BLOB_MERGED | BLOB_SATURATED | BLOB_TOUCHES_BORDER):
                    continue
                others = np.delete(truth.pixels[c][drawn], np.flatnonzero(drawn == m), axis=0)
                r = truth.radius_px[c][m]
                if len(others) and np.linalg.norm(others - truth.pixels[c][m], axis=1).min() < 3 * r + 4:
                    continue
                cent_err.append(xy[i] - truth.pixels[c][m])
                cent_diam.append(2 * r)
        # Output points -> markers.
        # A point belongs to the marker most of its centroids were matched to, if at least two
        # were and it lies within 10 mm of it; a point with some other centroid is "impure" (a
        # view where the marker hides behind / merges with another one: an optical merge, not a
        # correspondence error). Points that belong to no marker are ghosts.
        found_pos = {}
        for p in range(len(res)):
            rows = res.observations[res.observations[:, 0] == p]
            labs = np.array([int(blob_marker[cam][ci]) for _, cam, ci in rows])
            out_points += 1
            pos = res.positions_mm[p]
            good = labs[labs >= 0]
            m = int(np.bincount(good).argmax()) if len(good) else -1
            if m >= 0 and (good == m).sum() >= 2 and np.linalg.norm(pos - truth.points[m]) < args.found_mm:
                if m not in found_pos or True:
                    found_pos[m] = pos
                if (labs != m).any():
                    impure += 1
                    if DEBUG:
                        print("impure", fr.index, p, labs.tolist(),
                              res.observation_residual_px[res.observations[:, 0] == p].round(2), file=sys.stderr)
            else:
                ghosts += 1
                if DEBUG:
                    print("ghost", fr.index, p, labs.tolist(), file=sys.stderr)
        # Oracle: the same centroids with the true correspondences.
        tracks = [[] for _ in range(M)]
        for c in range(C):
            for i, m in enumerate(blob_marker[c]):
                if m >= 0:
                    tracks[m].append((c, i))
        orc = rec.triangulate_known(fr.index, fr.timestamp_ns, obs, tracks)
        views = truth.drawn.sum(axis=0)
        for m in range(M):
            if not np.isfinite(truth.points[m]).all():
                continue
            if views[m] >= 2:
                seen2 += 1
                found2 += m in found_pos
                if m not in found_pos:
                    missed_matched[0 if len(tracks[m]) >= 2 else 1] += 1
            if views[m] >= 3:
                seen3 += 1
                found3 += m in found_pos
            o = orc.positions_mm[m]
            if m in found_pos:
                err_ours_all.append(np.linalg.norm(found_pos[m] - truth.points[m]))
            if np.isfinite(o).all():
                err_oracle_all.append(np.linalg.norm(o - truth.points[m]))
                if m in found_pos:
                    err_ours.append(np.linalg.norm(found_pos[m] - truth.points[m]))
                    err_oracle.append(np.linalg.norm(o - truth.points[m]))

    for fr in frames_iter:
        if fr.index < args.skip:
            continue
        es = fr.encoder_samples
        add_samples(es.camera, es.timestamp_ns, es.angles)
        # The genlocked latch is a timestamped encoder sample too.
        add_samples(range(C), [fr.timestamp_ns] * C, fr.encoder_angles)
        if pending is not None:
            process(*pending)
            pending = None
        if n_frames >= args.frames:
            break
        blobs = []
        for c in range(C):
            t0 = time.perf_counter()
            blobs.append(extractors[c].extract(fr.images[c]))
            t_extract += time.perf_counter() - t0
            n_images += 1
        pending = (fr, blobs)
    if pending is not None and n_frames < args.frames:
        process(*pending)

    if args.write_centroids:
        write_centroids(args.write_centroids, centroid_frames, cfg.frame_rate_hz)

    ce = np.asarray(cent_err).reshape(-1, 2)
    diam = np.asarray(cent_diam)
    spec = (diam >= 3) & (diam <= 10)  # the goal is for markers 3-10 px across
    rms_c = float(np.sqrt((ce[spec] ** 2).sum(axis=1).mean())) if spec.any() else float("nan")
    bias = ce[spec].mean(axis=0) if spec.any() else np.array([np.nan, np.nan])
    small = diam < 3
    rms_small = float(np.sqrt((ce[small] ** 2).sum(axis=1).mean())) if small.any() else float("nan")
    bias_small = ce[small].mean(axis=0) if small.any() else np.array([np.nan, np.nan])

    def rms(v):
        return float(np.sqrt(np.mean(np.square(v)))) if len(v) else float("nan")

    r_ours, r_orc = rms(err_ours), rms(err_oracle)
    rows = [
        (f"centroid RMS, isolated, 3-10 px across (n={int(spec.sum())})", f"{rms_c:.4f} px", "<= 0.05 px",
         rms_c <= 0.05 if spec.any() else None),
        ("centroid bias (u, v), 3-10 px across", f"({bias[0]:+.4f}, {bias[1]:+.4f}) px", "<= 0.02 px",
         bool(np.all(np.abs(bias) <= 0.02)) if spec.any() else None),
        (f"centroid RMS, isolated, < 3 px across (n={int(small.sum())})", f"{rms_small:.4f} px", "", None),
        ("centroid bias (u, v), < 3 px across", f"({bias_small[0]:+.4f}, {bias_small[1]:+.4f}) px", "", None),
        ("image diameter of isolated markers (median)", f"{np.median(diam) if len(diam) else float('nan'):.2f} px", "", None),
        ("recall, markers drawn in >= 2 cameras", f"{found2 / max(1, seen2):.4%} of {seen2}", ">= 99%",
         found2 >= 0.99 * seen2),
        ("recall, markers drawn in >= 3 cameras", f"{found3 / max(1, seen3):.4%} of {seen3}", ">= 99.9%",
         found3 >= 0.999 * seen3),
        ("ghost points (belong to no marker)", f"{ghosts / max(1, out_points):.4%} of {out_points}",
         "<= 0.5%", ghosts <= 0.005 * out_points),
        ("points with a merged view of another marker", f"{impure / max(1, out_points):.4%}", "", None),
        ("missed markers with >= 2 / < 2 matched centroids", f"{missed_matched[0]} / {missed_matched[1]}", "", None),
        ("RMS 3D error, ours (markers both found)", f"{r_ours:.3f} mm", "", None),
        ("RMS 3D error, oracle (same markers)", f"{r_orc:.3f} mm", "", None),
        ("ratio ours / oracle", f"{r_ours / r_orc:.4f}", "<= 1.1", r_ours <= 1.1 * r_orc),
        ("RMS 3D error, all found / all oracle", f"{rms(err_ours_all):.3f} / {rms(err_oracle_all):.3f} mm", "", None),
        ("frames with flags", f"{flagged_frames} of {n_frames}", "", None),
        ("extraction, per image (Python call)", f"{1e6 * t_extract / max(1, n_images):.1f} us", "", None),
        ("reconstruction, per frame (Python call)", f"{1e6 * t_rec / max(1, n_frames):.1f} us", "", None),
    ]
    print(f"reconstruct_accuracy: {n_frames} frames x {C} cameras, cameras={args.cameras}, "
          f"angles={args.angles}, {len(ce)} isolated centroids")
    w = max(len(r[0]) for r in rows)
    for name, val, goal, ok in rows:
        mark = "" if ok is None else ("  ok" if ok else "  MISSED")
        print(f"  {name:<{w}}  {val:>24}  {goal:>10}{mark}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
