#!/usr/bin/env python3
"""Pan-tilt calibration (issue 6): speed, all-at-once vs sequential, robustness. Prints tables.

1. Speed: one camera, 50 orientations x 20 markers, from the nominal configuration (goal
   <= 0.5 s); wall and CPU time, LM iterations, ratio to the paper's 955 s (120,000 gradient
   iterations, Pentium III 800 MHz).
2. Accuracy on the simulated default studio (planned sweep, 0.1 px noise, extra blobs,
   iterative association): per camera reprojection RMS, pointing error at 4 m, optical-centre
   error; sequential baseline on the same observations; 3D error of markers tracked and
   triangulated (simple linear triangulation) with nominal / sequential / all-at-once / joint.
3. Robustness: 0 / 5 / 10 % mis-associated observations injected after association.

  PYTHONPATH=build/calib/python:python .venv/bin/python tools/bench/calib_compare.py [--cameras 6]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from ptmocap import _core, load_studio_config
from ptmocap.calib import (
    calibrate_camera,
    calibrated_cameras,
    default_frame,
    inject_mis_associations,
    pointing_errors,
    tracking_3d_error,
)
from ptmocap.calib.simulate import run_simulated_calibration, volume_points


def speed_table(repeats: int) -> None:
    print("1. Speed: one camera, 50 orientations x 20 markers, from nominal (goal <= 0.5 s)")
    nominal = _core.Camera("cam0", _core.Intrinsics(),
                           _core.PanTiltHead.ceiling_mounted(np.array([0.0, 0.0, 2800.0]), 0.0))
    print(f"{'seed':>4s} {'obs':>5s} {'iters':>5s} {'wall_s':>7s} {'cpu_s':>7s} {'rms_px':>7s} "
          f"{'955s/wall':>10s}")
    for seed in range(1, repeats + 1):
        rng = np.random.default_rng(seed)
        truth_head = _core.PanTiltHead.ceiling_mounted(np.array([0.0, 0.0, 2800.0]), 0.0)
        p = truth_head.to_params()
        p[[0, 1, 2, 6, 7, 10, 11, 14, 15, 16]] += rng.normal(0, np.radians(0.1), 10)
        p[[3, 4, 5, 8, 9, 12, 13, 17, 18, 19]] += rng.normal(0, 3.0, 10)
        truth_head.set_params(p)
        intr = _core.Intrinsics()
        intr.alpha *= 1 + 0.01 * rng.normal()
        intr.cx += 4 * rng.normal()
        intr.cy += 4 * rng.normal()
        intr.k1, intr.k2, intr.p1, intr.p2 = -0.08, 0.02, 3e-4, -2e-4
        truth = _core.Camera("cam0", intr, truth_head)
        pts = rng.uniform([2600, -500, 200], [3600, 500, 1200], (20, 3))
        frame = _core.CalibrationFrame(np.arange(20), pts)
        obs = _core.simulate_pan_tilt_sweep(nominal, truth, frame, 50, 0.15, 0.1, 0.0, seed)
        w0, c0 = time.perf_counter(), time.process_time()
        s = _core.calibrate_pan_tilt(nominal, frame, obs["pan"], obs["tilt"], obs["marker_ids"],
                                     obs["pixels"])
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        print(f"{seed:4d} {s.num_observations:5d} {s.iterations:5d} {wall:7.3f} {cpu:7.3f} "
              f"{s.rms_px:7.4f} {955.0 / wall:9.0f}x")
    print("   (wall includes covariance; the machine may be shared: compare cpu_s)\n")


def accuracy_tables(cfg, frame, ids, seed: int) -> None:
    t0 = time.perf_counter()
    run, seq, views, truth = run_simulated_calibration(cfg, frame, 50, 0.1, 1.0, seed, ids)
    print(f"2. All-at-once vs sequential, simulated studio, {len(ids)} cameras x 50 planned "
          f"orientations, {len(frame.marker_ids)} frame markers, 0.1 px noise, 1 extra blob/view "
          f"({time.perf_counter() - t0:.0f} s)")
    print(f"{'camera':6s} {'method':12s} {'obs':>5s} {'iters':>5s} {'rms_px':>7s} "
          f"{'rms/floor':>9s} {'point4m_med':>11s} {'point4m_max':>11s} {'centre_mm':>9s}")
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    for a, q in zip(run.cameras, seq.cameras):
        v = views[a.camera_id]
        pan = np.array([x.pan for x in v])
        tilt = np.array([x.tilt for x in v])
        for name, cal in (("all-at-once", a), ("sequential", q)):
            s = cal.summary
            floor = 0.1 * np.sqrt(1 - 21 / (2 * s.num_observations))
            pe = pointing_errors(cal.camera, truth[a.camera_id], pan, tilt)
            ce = np.median([_core.centre_error_mm(cal.camera, truth[a.camera_id], p, t)
                            for p, t in zip(pan, tilt)])
            print(f"{a.camera_id:6s} {name:12s} {s.num_observations:5d} {s.iterations:5d} "
                  f"{s.rms_px:7.4f} {s.rms_px / floor:9.3f} {np.median(pe):11.3f} "
                  f"{pe.max():11.3f} {ce:9.3f}")
        pe = pointing_errors(nominal[a.camera_id], truth[a.camera_id], pan, tilt)
        print(f"{a.camera_id:6s} {'nominal':12s} {'':5s} {'':5s} {a.summary.initial_rms_px:7.4f} "
              f"{'':9s} {np.median(pe):11.3f} {pe.max():11.3f}")
    pts = volume_points(cfg)
    methods = {"nominal": [nominal[i] for i in ids],
               "sequential": [c.camera for c in seq.cameras],
               "all-at-once": [c.camera for c in run.cameras],
               "joint": [c for _, c in calibrated_cameras(run)]}
    print(f"\n   3D error (mm) of {len(pts)} markers tracked and triangulated by "
          f"{len(ids)} cameras")
    print(f"   {'method':12s} {'median':>8s} {'rms':>8s} {'max':>8s}  ratio_to_nominal")
    ref = None
    for name, cams in methods.items():
        e = tracking_3d_error(cams, [truth[i] for i in ids], pts, 0.1, seed=3)
        e = e[np.isfinite(e)]
        ref = ref or float(np.median(e))
        print(f"   {name:12s} {np.median(e):8.3f} {np.sqrt(np.mean(e ** 2)):8.3f} {e.max():8.3f}"
              f"  {np.median(e) / ref:8.3f}")

    print("\n3. Robustness: mis-associated observations injected (camera "
          f"{run.cameras[0].camera_id})")
    base = run.cameras[0]
    cid = base.camera_id
    v = views[cid]
    pan = np.array([x.pan for x in v])
    tilt = np.array([x.tilt for x in v])
    clean_pe = pointing_errors(base.camera, truth[cid], pan, tilt).max()
    print(f"   {'fraction':>8s} {'flagged':>7s} {'rms_px':>7s} {'rms/clean':>9s} "
          f"{'point4m_max':>11s} "
          f"{'vs_clean':>8s} {'max|dp|/sigma':>13s}")
    for frac in (0.0, 0.05, 0.10):
        dirty, bad = inject_mis_associations(base.observations, frame, frac, seed=11)
        d = calibrate_camera(nominal[cid], dirty, frame)
        ref_cal = calibrate_camera(nominal[cid], base.observations.select(~bad), frame)
        dev = max(abs(pd.value - pr.value) / pr.sigma for pd, pr in
                  zip(d.summary.parameters, ref_cal.summary.parameters) if not pr.fixed)
        pe = pointing_errors(d.camera, truth[cid], pan, tilt).max()
        print(f"   {100 * frac:7.0f}% {d.summary.num_observations - d.summary.num_inliers:7d} "
              f"{d.summary.rms_px:7.4f} {d.summary.rms_px / base.summary.rms_px:9.3f} "
              f"{pe:11.3f} {pe / clean_pe:8.3f} {dev:13.3f}")
    print("   (max|dp|/sigma: largest parameter shift against the solve without the corrupted "
          "rows, in its sigma)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cameras", type=int, default=6, help="cameras of the default studio")
    ap.add_argument("--speed-repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    speed_table(args.speed_repeats)
    cfg = load_studio_config()
    frame = default_frame(tuple(cfg.studio.floor_size_mm))
    accuracy_tables(cfg, frame, [c.id for c in cfg.cameras][: args.cameras], args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
