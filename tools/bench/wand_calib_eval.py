#!/usr/bin/env python3
"""Wand calibration from rendered images against the simulator's truth (issue 27).

Films a wand wave and the L-frame with the studio's six cameras held at home (``ptmocap.sim``
renderer, the project's extractor), calibrates (``ptmocap.calib.wand``), and checks the issue's
done-when figures:

* image error per camera within 1.1x of the extraction noise floor (RMS per coordinate of the
  extracted centroids against the renderer's true projections, same images);
* wand length error (ends triangulated without the length constraint) <= 0.2 mm mean;
* 3D RMS of the walking take (heads at home, the true correspondences triangulated) with the
  calibrated cameras within 1.1x of the one with the true cameras;
* the bump check names a camera moved by 2 mm / 0.1 deg and no camera when none moved;
* the six-camera solve in <= 10 s.

Exits 1 when a figure is missed. Usage (repo root, extension built)::

    PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/wand_calib_eval.py
    ... --wave-s 60 --every 5 --walk-frames 800 --moved cam2 --plots out/
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def rot_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = (np.trace(Ra @ Rb.T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def walking_rms(cfg, cal_cams, frames: int, skip: int, pan_tilt: bool = False):
    """3D RMS (mm) of the walking take's markers triangulated from their true correspondences,
    with the true cameras and with the calibrated ones. Fixed cameras: heads at home, the
    calibrated cameras at (0, 0); ``pan_tilt``: the heads follow the subject and both rigs use
    the genlocked encoder angles."""
    from ptmocap import sim
    from ptmocap.extract import MarkerExtractor
    from ptmocap.reconstruct import CameraObservation, Reconstructor

    studio = sim.SimulatedStudio(cfg, tracking="follow" if pan_tilt else "home")
    true_rec = Reconstructor([c.to_core() for c in cfg.true_cameras()])
    cal_rec = Reconstructor(list(cal_cams) if pan_tilt else [c.to_camera() for c in cal_cams])
    ex = [MarkerExtractor() for _ in range(studio.num_cameras)]
    e_true, e_cal = [], []
    n = 0
    for fr in studio.frames(skip + frames):
        if fr.index < skip:
            continue
        obs_t, obs_c, tracks = [], [], {}
        for c, img in enumerate(fr.images):
            b = ex[c].extract(img)
            pt = fr.encoder_angles[c] if pan_tilt else fr.truth.pan_tilt[c]
            obs_t.append(CameraObservation(fr.camera_ids[c], b.xy, float(pt[0]), float(pt[1])))
            ca = (float(pt[0]), float(pt[1])) if pan_tilt else (0.0, 0.0)
            obs_c.append(CameraObservation(fr.camera_ids[c], b.xy, *ca))
            drawn = np.flatnonzero(fr.truth.drawn[c])
            if not len(drawn) or not len(b.xy):
                continue
            # A marker's blob: the nearest within 1 px, isolated (no other drawn marker near).
            tp = fr.truth.pixels[c]
            for m in drawn:
                d = np.linalg.norm(b.xy - tp[m], axis=1)
                j = int(d.argmin())
                if d[j] < 1.0 and np.sum(np.linalg.norm(tp[drawn] - tp[m], axis=1) < 4.0) == 1:
                    tracks.setdefault(int(m), []).append((c, j))
        ms = [m for m, t in tracks.items() if len(t) >= 2]
        if not ms:
            continue
        tl = [tracks[m] for m in ms]
        pt = true_rec.triangulate_known(fr.index, fr.timestamp_ns, obs_t, tl)
        pc = cal_rec.triangulate_known(fr.index, fr.timestamp_ns, obs_c, tl)
        truth = fr.truth.points[ms]
        ok = np.all(np.isfinite(pt.positions_mm), axis=1) & np.all(
            np.isfinite(pc.positions_mm), axis=1
        )
        e_true.append(np.linalg.norm(pt.positions_mm[ok] - truth[ok], axis=1))
        e_cal.append(np.linalg.norm(pc.positions_mm[ok] - truth[ok], axis=1))
        n += int(ok.sum())
    et, ec = np.concatenate(e_true), np.concatenate(e_cal)
    return float(np.sqrt(np.mean(et**2))), float(np.sqrt(np.mean(ec**2))), n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=None, help="studio YAML (default: packaged)")
    ap.add_argument("--wave-s", type=float, default=60.0, help="length of the wave, s")
    ap.add_argument("--every", type=int, default=5, help="use every n-th frame of the wave")
    ap.add_argument("--walk-frames", type=int, default=800)
    ap.add_argument("--walk-skip", type=int, default=0)
    ap.add_argument("--moved", default="cam2", help="camera knocked for the bump check")
    ap.add_argument("--bump-s", type=float, default=10.0, help="length of the bump-check wave, s")
    ap.add_argument("--plots", default=None, help="folder for coverage.png and convergence.png")
    ap.add_argument(
        "--pan-tilt",
        action="store_true",
        help="also: heads follow the wand, calibrate the DH heads (not a done-when)",
    )
    args = ap.parse_args(argv)

    import ptmocap
    from ptmocap.calib import wand as W
    from ptmocap.calib import wand_sim as WS

    cfg = ptmocap.load_studio_config(args.config)
    ids = [c.id for c in cfg.cameras]
    wand = W.parse_wand(W.DEFAULT_WAND_MM)
    t0 = time.time()
    wave = WS.film_wave(cfg, args.wave_s, args.every)
    t_film = time.time() - t0
    s = W.find_sightings(wave.frames, ids, wand)
    init = W.initial_cameras(ids, [c.intrinsics.to_core() for c in cfg.cameras])
    t0 = time.time()
    cal = W.calibrate_wand(init, wand, s)
    t_solve = time.time() - t0
    floor_frames, floor_true = WS.film_floor_frame(cfg)
    W.set_world_from_floor(cal, W.floor_centroids(floor_frames, ids), floor_true)
    print(f"filmed {wave.num_images} images in {t_film:.1f} s; calibration {t_solve:.2f} s")
    print(W.format_wand_report(cal, wave.noise_floor_px))

    true_cams = cfg.true_cameras()
    print(
        f"{'camera':<8}{'centre mm':>10}{'turn deg':>10}{'alpha px':>10}{'cx px':>8}{'cy px':>8}"
        f"{'k1':>9}"
    )
    for c, T, tc in zip(cal.cameras, wave.true_cam_from_world, true_cams):
        Ct = -T[:3, :3].T @ T[:3, 3]
        k, kt = c.intrinsics, tc.intrinsics
        turn = rot_deg(c.rotation, T[:3, :3])
        print(
            f"{c.id:<8}{np.linalg.norm(c.center - Ct):>10.2f}{turn:>10.4f}"
            f"{k.alpha - kt.alpha:>+10.2f}{k.cx - kt.cx:>+8.2f}{k.cy - kt.cy:>+8.2f}"
            f"{k.k1 - kt.k1:>+9.4f}"
        )

    rms_t, rms_c, npts = walking_rms(cfg, cal.cameras, args.walk_frames, args.walk_skip)
    print(
        f"\nwalking take, heads at home, {npts} marker positions: 3D RMS true cameras "
        f"{rms_t:.3f} mm, calibrated {rms_c:.3f} mm (ratio {rms_c / rms_t:.3f})"
    )

    # Bump check: a short wave after knocking one camera, and one with nothing moved.
    moved_cfg = WS.moved_config(cfg, args.moved)
    bump = {}
    for name, c in (("moved", moved_cfg), ("still", cfg)):
        w = WS.film_wave(c, args.bump_s, args.every, seed=7)
        b = W.check_bump(cal.cameras, wand, W.find_sightings(w.frames, ids, wand))
        bump[name] = b
        print(
            f"\nbump check, {name} ({args.moved} knocked 2 mm / 0.1 deg)"
            if name == "moved"
            else "\nbump check, nothing moved"
        )
        print(W.format_bump_report(b, 0.2), end="")

    if args.plots:
        from pathlib import Path

        from ptmocap.calib.wand_plots import plot_coverage, plot_wand_convergence

        d = Path(args.plots)
        d.mkdir(parents=True, exist_ok=True)
        plot_coverage(cal, d / "coverage.png")
        plot_wand_convergence(cal, d / "convergence.png")
        print(f"\nplots in {d}/")

    if args.pan_tilt:
        ptw = WS.film_wave(cfg, args.wave_s, args.every, seed=3, tracking="follow")
        ps = W.pool_sightings([s, W.find_sightings(ptw.frames, ids, wand)])
        t0 = time.time()
        pcal = W.calibrate_wand_pan_tilt(cfg.nominal_cameras(), wand, ps)
        t_pt = time.time() - t0
        angles = np.array([[ob.pan_rad, ob.tilt_rad] for ob in floor_frames[0].cameras])
        W.set_world_from_floor_heads(pcal, W.floor_centroids(floor_frames, ids), angles, floor_true)
        q = pcal.summary.quality
        print(
            f"\npan-tilt heads, a wave at home + one following the wand: {len(ps)} sightings, "
            f"solve {t_pt:.2f} s, "
            f"RMS {min(x.rms_px for x in q):.4f}-{max(x.rms_px for x in q):.4f} px, wand length "
            f"|error| mean {pcal.summary.length_error_mean_mm:.3f} mm, floor fit "
            f"{pcal.floor.rms_mm:.3f} mm"
        )
        pt_t, pt_c, pn = walking_rms(cfg, pcal.cameras, args.walk_frames, args.walk_skip, True)
        nt, nn, _ = walking_rms(cfg, cfg.nominal_cameras(), args.walk_frames, args.walk_skip, True)
        print(
            f"walking take, heads following, {pn} positions: 3D RMS true heads {pt_t:.3f} mm, "
            f"calibrated {pt_c:.3f} mm (ratio {pt_c / pt_t:.3f}), nominal {nn:.3f} mm"
        )

    checks = []
    for q in cal.summary.quality:
        nf = wave.noise_floor_px[q.id]
        checks.append(
            (
                f"{q.id} image error {q.rms_px:.4f} px <= 1.1 x floor {nf:.4f} px",
                q.rms_px <= 1.1 * nf,
            )
        )
    checks.append(
        (
            f"wand length |error| mean {cal.summary.length_error_mean_mm:.3f} mm <= 0.2 mm",
            cal.summary.length_error_mean_mm <= 0.2,
        )
    )
    checks.append((f"walking 3D RMS ratio {rms_c / rms_t:.3f} <= 1.1", rms_c <= 1.1 * rms_t))
    checks.append(
        (
            f"bump check names {args.moved}: {bump['moved'].moved}",
            bump["moved"].moved == [args.moved],
        )
    )
    checks.append(
        (
            f"bump check names nobody when nothing moved: {bump['still'].moved}",
            bump["still"].moved == [],
        )
    )
    checks.append((f"six-camera solve {t_solve:.2f} s <= 10 s", t_solve <= 10.0))
    print("\ndone-when (issue 27):")
    for text, ok in checks:
        print(f"  [{'ok' if ok else 'MISSED'}] {text}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
