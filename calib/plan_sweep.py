#!/usr/bin/env python3
"""Plan a pan/tilt sweep per camera that observes the calibration frame well (coverage of the
image and of the joint range), with the nominal cameras of a studio YAML.

    python calib/plan_sweep.py --config studio.yaml --frame frame.csv -o sweep.csv [--camera cam0]
    python calib/plan_sweep.py --write-default-frame frame.csv   # the simulated studio's frame
"""

from __future__ import annotations

import argparse
import sys

from ptmocap import load_studio_config
from ptmocap.calib import default_frame, plan_sweep, read_frame, write_frame
from ptmocap.calib.sweep import write_plans


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="studio YAML (default: packaged studio)")
    ap.add_argument("--frame", help="frame CSV marker_id,X_mm,Y_mm,Z_mm (default: simulated frame)")
    ap.add_argument("--camera", action="append", help="camera id (repeatable; default all)")
    ap.add_argument("--orientations", type=int, default=50)
    ap.add_argument("--min-visible", type=int, default=8, help="markers in view per orientation")
    ap.add_argument("-o", "--output", help="sweep CSV camera,pan_rad,tilt_rad,expected_visible")
    ap.add_argument("--write-default-frame", metavar="CSV", help="write the simulated frame")
    args = ap.parse_args(argv)
    cfg = load_studio_config(args.config)
    if args.write_default_frame:
        write_frame(args.write_default_frame, default_frame(tuple(cfg.studio.floor_size_mm)))
        print(f"wrote {args.write_default_frame}")
        if not args.output:
            return 0
    if not args.output:
        ap.error("-o/--output is required")
    frame = read_frame(args.frame) if args.frame else default_frame(tuple(cfg.studio.floor_size_mm))
    cams = {c.id: c for c in cfg.nominal_cameras()}
    ids = args.camera or list(cams)
    plans = []
    for cid in ids:
        if cid not in cams:
            print(f"plan_sweep: no camera '{cid}' in {cfg.source}", file=sys.stderr)
            return 1
        p = plan_sweep(cams[cid], frame, args.orientations, args.min_visible)
        print(f"{cid}: {len(p)} orientations, pan {p.pan.min():+.3f}..{p.pan.max():+.3f} rad, "
              f"tilt {p.tilt.min():+.3f}..{p.tilt.max():+.3f} rad, "
              f"{int(p.expected_visible.sum())} expected observations")
        plans.append(p)
    write_plans(args.output, plans)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
