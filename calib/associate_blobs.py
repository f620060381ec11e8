#!/usr/bin/env python3
"""Associate recorded blobs to the calibration frame's markers by projecting the frame with the
current estimate (a studio YAML: the nominal one, or a previous calibration) and matching
one-to-one with a gate and an ambiguity test; writes the observation CSV for the solver.

    python calib/associate_blobs.py --config studio.yaml --blobs blobs.csv --frame frame.csv \
        -o obs.csv
    # second round with the calibrated cameras and a tight gate:
    python calib/associate_blobs.py --config calibrated.yaml --gate-px 3 --no-shift ... -o obs2.csv
"""

from __future__ import annotations

import argparse
import sys

from ptmocap import load_studio_config
from ptmocap.calib import Observations, associate, default_frame, read_frame, write_observations
from ptmocap.calib.sweep import read_blobs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="studio YAML with the current estimate of the cameras")
    ap.add_argument("--blobs", required=True, help="blob CSV from drive_sweep.py")
    ap.add_argument("--frame", help="frame CSV (default: simulated frame)")
    ap.add_argument("--gate-px", type=float, default=25.0)
    ap.add_argument("--no-shift", action="store_true",
                    help="do not remove each view's median offset (use with a calibrated estimate)")
    ap.add_argument("-o", "--output", required=True, help="observation CSV")
    args = ap.parse_args(argv)
    cfg = load_studio_config(args.config)
    frame = read_frame(args.frame) if args.frame else default_frame(tuple(cfg.studio.floor_size_mm))
    cams = {c.id: c for c in cfg.nominal_cameras()}
    views = read_blobs(args.blobs)
    parts = []
    for cid in dict.fromkeys(v.camera_id for v in views):
        if cid not in cams:
            print(f"associate_blobs: no camera '{cid}' in {cfg.source}", file=sys.stderr)
            return 1
        mine = [v for v in views if v.camera_id == cid]
        o = associate(cams[cid], mine, frame, gate_px=args.gate_px,
                      remove_median_shift=not args.no_shift)
        print(f"{cid}: {len(o)} of {sum(len(v.pixels) for v in mine)} blobs associated")
        parts.append(o)
    write_observations(args.output, Observations.concatenate(parts))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
