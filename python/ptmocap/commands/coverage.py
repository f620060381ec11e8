"""``ptmocap coverage``: capture area and volume seen by >= 2 and >= 3 cameras, fixed cameras
(aimed for the best common volume) vs pan-tilt (reachable within the joint limits with a
subject-sized field of view), the ratio beside the paper's 2.364, and PNG coverage maps."""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("coverage", help="capture area of fixed vs pan-tilt cameras (+ PNG maps)")
    p.add_argument("--config", help="studio YAML (default: the packaged six-camera studio)")
    p.add_argument("--cell-mm", type=float, default=100.0, help="floor grid spacing (100)")
    p.add_argument(
        "--height-mm",
        type=float,
        default=1800.0,
        help="top of the analysed volume and of a captured column (1800)",
    )
    p.add_argument("--dz-mm", type=float, default=300.0, help="height slice spacing (300)")
    p.add_argument(
        "--subject-radius-mm",
        type=float,
        default=500.0,
        help="subject the pan-tilt view must hold when centred (500)",
    )
    p.add_argument(
        "--extent-mm",
        type=float,
        nargs=4,
        metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
        help="analysis rectangle (default: the studio floor)",
    )
    p.add_argument(
        "--true-cameras",
        action="store_true",
        help="use the simulator's true cameras instead of the nominal ones",
    )
    p.add_argument("--out", default="coverage", help="directory for the PNG maps (coverage/)")
    p.add_argument("--no-plots", action="store_true", help="print the table only")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..config import load_studio_config
    from ..coverage import CoverageOptions, compute_coverage, format_table, plot_coverage

    cfg = load_studio_config(args.config)
    o = CoverageOptions(
        cell_mm=args.cell_mm,
        height_mm=args.height_mm,
        dz_mm=args.dz_mm,
        subject_radius_mm=args.subject_radius_mm,
        extent_mm=tuple(args.extent_mm) if args.extent_mm else None,
    )
    try:
        o.check()
    except ValueError as e:
        print(f"ptmocap coverage: error: {e}", file=sys.stderr)
        return 2
    cams = [c.to_core() for c in cfg.true_cameras()] if args.true_cameras else None
    t0 = time.perf_counter()
    res = compute_coverage(cfg, o, cams)
    dt = time.perf_counter() - t0
    which = "true" if args.true_cameras else "nominal"
    print(
        f"ptmocap coverage: {cfg.studio.name}, {len(cfg.cameras)} {which} cameras, "
        f"{len(res.xs)} x {len(res.ys)} cells x {len(res.zs)} heights ({dt:.1f} s)"
    )
    print(format_table(res, o))
    if not args.no_plots:
        for p in plot_coverage(res, args.out):
            print(f"  map: {p}")
    return 0
