#!/usr/bin/env python3
"""End-to-end pan-tilt calibration of the simulated studio.

Plans a sweep per camera, drives the heads through it (over Modbus through ptmocap.hw to the
simulated motor drivers, or ideal heads with --driver ideal; images by projection through
cfg.true_cameras(), 0.1 px noise, extra blobs), associates the blobs to the calibration frame by
projecting with the current estimate, calibrates every camera all-at-once + joint refinement,
runs the sequential baseline on the same observations, writes the calibrated studio YAML,
the observation CSV, the report and the plots, and prints the comparison:
reprojection RMS, optical-axis pointing error at 4 m, and the 3D error of markers triangulated
by tracking cameras with the nominal / sequential / all-at-once / joint model (simple linear
triangulation; issue 4's reconstruction is not used).

    python calib/run_simulated.py -o out/            # default studio
    python calib/run_simulated.py --config studio.yaml --orientations 80 -o out/
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from ptmocap import load_studio_config
from ptmocap.calib import (
    Observations,
    calibrated_cameras,
    default_frame,
    format_report,
    pointing_errors,
    tracking_3d_error,
    write_calibrated_config,
    write_frame,
    write_observations,
)
from ptmocap.calib.plots import plot_convergence, plot_residual_map
from ptmocap.calib.simulate import run_simulated_calibration, volume_points


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="studio YAML (default: packaged studio)")
    ap.add_argument("-o", "--out", required=True, help="output folder")
    ap.add_argument("--orientations", type=int, default=50)
    ap.add_argument("--noise-px", type=float, default=0.1)
    ap.add_argument("--extra-blobs", type=float, default=1.0, help="spurious blobs per view (mean)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--camera", action="append", help="only these cameras (repeatable)")
    ap.add_argument("--driver", choices=["modbus", "ideal"], default="modbus",
                    help="heads over Modbus to the simulated drivers (default), or ideal heads")
    args = ap.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_studio_config(args.config)
    frame = default_frame(tuple(cfg.studio.floor_size_mm))
    write_frame(out / "frame.csv", frame)
    t0 = time.perf_counter()
    run, seq, views, truth = run_simulated_calibration(
        cfg, frame, args.orientations, args.noise_px, args.extra_blobs, args.seed, args.camera,
        driver=args.driver)
    elapsed = time.perf_counter() - t0
    write_observations(out / "observations.csv",
                       Observations.concatenate([c.observations for c in run.cameras]))
    report = format_report(run, 0.0, cfg.studio.ceiling_height_mm)
    (out / "report.txt").write_text(report, encoding="utf-8")
    (out / "report_sequential.txt").write_text(format_report(seq, 0.0), encoding="utf-8")
    plot_convergence(run.cameras, out / "convergence.png")
    for c in run.cameras:
        plot_residual_map(c, out / f"residuals_{c.camera_id}.png")
    if not run.ok:
        print(report)
        print("calibration failed; no YAML written", file=sys.stderr)
        return 1
    yaml_path = out / "studio_calibrated.yaml"
    write_calibrated_config(cfg, run, yaml_path)

    # ---- Comparison --------------------------------------------------------------------------
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    joint = dict(calibrated_cameras(run))
    methods = {
        "nominal": {cid: nominal[cid] for cid in views},
        "sequential": {c.camera_id: c.camera for c in seq.cameras},
        "all-at-once": {c.camera_id: c.camera for c in run.cameras},
        "joint": joint,
    }
    # The written YAML, read back: what the reconstruction uses.
    reread = {c.id: c for c in load_studio_config(yaml_path).nominal_cameras()}
    methods["yaml (joint)"] = {cid: reread[cid] for cid in views}

    print(f"simulated studio ({args.driver} heads): {len(views)} cameras, "
          f"{args.orientations} orientations each, "
          f"{len(frame.marker_ids)} frame markers, noise {args.noise_px} px, "
          f"{args.extra_blobs} extra blobs/view; total {elapsed:.1f} s")
    print(f"{'camera':8s} {'method':12s} {'obs':>6s} {'iters':>6s} {'solve_ms':>9s} "
          f"{'rms_px':>8s} {'point4m_med':>12s} {'point4m_max':>12s}")
    for c, s in zip(run.cameras, seq.cameras):
        v = views[c.camera_id]
        pan = np.array([x.pan for x in v])
        tilt = np.array([x.tilt for x in v])
        for name, cal in (("sequential", s), ("all-at-once", c)):
            pe = pointing_errors(cal.camera, truth[c.camera_id], pan, tilt)
            print(f"{c.camera_id:8s} {name:12s} {cal.summary.num_observations:6d} "
                  f"{cal.summary.iterations:6d} {1e3 * cal.summary.solve_time_s:9.1f} "
                  f"{cal.summary.rms_px:8.4f} {np.median(pe):12.3f} {pe.max():12.3f}")
        pe = pointing_errors(nominal[c.camera_id], truth[c.camera_id], pan, tilt)
        print(f"{c.camera_id:8s} {'nominal':12s} {'':6s} {'':6s} {'':9s} "
              f"{c.summary.initial_rms_px:8.4f} {np.median(pe):12.3f} {pe.max():12.3f}")
    pts = volume_points(cfg)
    ids = list(views)
    print(f"\n3D error of {len(pts)} markers tracked and triangulated by all cameras (mm):")
    print(f"{'method':14s} {'median':>8s} {'rms':>8s} {'max':>8s} {'seen':>6s}")
    for name, cams in methods.items():
        e = tracking_3d_error([cams[i] for i in ids], [truth[i] for i in ids], pts,
                              args.noise_px, seed=3)
        ok = np.isfinite(e)
        print(f"{name:14s} {np.median(e[ok]):8.3f} {np.sqrt(np.mean(e[ok] ** 2)):8.3f} "
              f"{e[ok].max():8.3f} {int(ok.sum()):6d}")
    # Issue 4's reconstruction (correspondence + triangulation) with the nominal vs the written
    # calibration, when it is available in this build.
    try:
        from ptmocap.calib.evaluate import reconstruction_3d_error, volume_clusters

        clusters = volume_clusters(40, tuple(cfg.studio.floor_size_mm))
        print(f"\nptmocap.reconstruct on {len(clusters)} frames x {len(clusters[0])} markers, "
              "cameras aimed by their model (mm):")
        print(f"{'cameras':14s} {'median':>8s} {'rms':>8s} {'max':>8s} {'found':>6s} "
              f"{'missed':>6s}")
        for name in ("nominal", "yaml (joint)"):
            cams = methods[name]
            e, missed = reconstruction_3d_error([cams[i] for i in ids], [truth[i] for i in ids],
                                                clusters, args.noise_px, seed=4)
            if len(e):
                print(f"{name:14s} {np.median(e):8.3f} {np.sqrt(np.mean(e ** 2)):8.3f} "
                      f"{e.max():8.3f} {len(e):6d} {missed:6d}")
            else:
                print(f"{name:14s} nothing reconstructed ({missed} missed)")
    except (ImportError, AttributeError) as e:
        print(f"\n(ptmocap.reconstruct not available in this build: {e}; linear triangulation "
              "above only)")
    print(f"\nwrote {yaml_path}, {out / 'report.txt'}, plots in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
