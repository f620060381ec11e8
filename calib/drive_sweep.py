#!/usr/bin/env python3
"""Drive the heads through a planned sweep and record the blobs at every orientation.

Two drivers (no camera source exists yet, so the images are always simulated: the calibration
frame projected through cfg.true_cameras() with _core.Camera, 0.1 px centroid noise, optional
extra blobs; ptmocap.sim's renderer is not used):
  --driver modbus  (default) the heads are commanded over Modbus TCP through ptmocap.hw's head
                   links to the simulated motor drivers (PID servo, quantising encoder); the
                   encoder-reported angles are recorded, the truth is projected at the motors'
                   true angles.
  --driver ideal   the heads are exactly at the planned angles (no hardware layer).

    python calib/drive_sweep.py --config studio.yaml --sweep sweep.csv --frame frame.csv \
        -o blobs.csv
"""

from __future__ import annotations

import argparse
import sys

from ptmocap import load_studio_config
from ptmocap.calib import default_frame, read_frame, simulate_blobs
from ptmocap.calib.sweep import read_plans, write_blobs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="studio YAML (default: packaged studio)")
    ap.add_argument("--sweep", required=True, help="sweep CSV from plan_sweep.py")
    ap.add_argument("--frame", help="frame CSV (default: simulated frame)")
    ap.add_argument("--noise-px", type=float, default=0.1)
    ap.add_argument("--extra-blobs", type=float, default=1.0, help="spurious blobs per view (mean)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--driver", choices=["modbus", "ideal"], default="modbus")
    ap.add_argument("-o", "--output", required=True, help="blob CSV")
    args = ap.parse_args(argv)
    cfg = load_studio_config(args.config)
    frame = read_frame(args.frame) if args.frame else default_frame(tuple(cfg.studio.floor_size_mm))
    truth = {c.id: c.to_core() for c in cfg.true_cameras()}
    views = []
    plans = read_plans(args.sweep)
    for p in plans:
        if p.camera_id not in truth:
            print(f"drive_sweep: no camera '{p.camera_id}' in {cfg.source}", file=sys.stderr)
            return 1
    if args.driver == "modbus":
        from ptmocap.calib.drive import drive_sweeps_modbus

        by_cam = drive_sweeps_modbus(cfg, plans, frame, args.noise_px, args.extra_blobs,
                                     args.seed)
    else:
        by_cam = {p.camera_id: simulate_blobs(truth[p.camera_id], p, frame, args.noise_px,
                                              args.extra_blobs, cfg.frame_rate_hz,
                                              seed=args.seed + 17 * k)
                  for k, p in enumerate(plans)}
    for cid, v in by_cam.items():
        print(f"{cid}: {len(v)} views, {sum(len(x.pixels) for x in v)} blobs "
              f"({args.driver} driver)")
        views.extend(v)
    write_blobs(args.output, views)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
