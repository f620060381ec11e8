"""``ptmocap calibrate pantilt``: calibrate pan-tilt cameras from an observation CSV.

    ptmocap calibrate pantilt --observations obs.csv --init studio.yaml --camera cam0 \
        -o calibrated.yaml
    ptmocap calibrate pantilt --observations obs.csv --init studio.yaml --all -o calibrated.yaml

The observation format is documented in :mod:`ptmocap.calib.observations` and
docs/calibration.md. The output YAML is written only when every solve succeeded (temporary file
+ rename), so a failed run never replaces an existing calibration.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["register", "run_pantilt"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="calibrate cameras")
    csub = p.add_subparsers(dest="calibrate_command", metavar="KIND")
    q = csub.add_parser("pantilt", help="all-at-once pan-tilt calibration (Ceres)")
    q.add_argument("--observations", required=True,
                   help="observation CSV (see docs/calibration.md)")
    q.add_argument("--init", help="studio YAML with the initial (nominal) cameras "
                   "(default: the packaged studio)")
    who = q.add_mutually_exclusive_group(required=True)
    who.add_argument("--camera", action="append", metavar="ID",
                     help="camera id to calibrate (repeatable)")
    who.add_argument("--all", action="store_true",
                     help="every camera in the observations, then the joint refinement")
    q.add_argument("-o", "--output", required=True, help="calibrated studio YAML to write")
    q.add_argument("--frame", help="frame CSV marker_id,X_mm,Y_mm,Z_mm (default: positions in "
                   "the observation rows)")
    q.add_argument("--loss", choices=["cauchy", "huber", "none"], default="cauchy")
    q.add_argument("--loss-scale-px", type=float, default=1.0)
    q.add_argument("--outlier-threshold-px", type=float, default=2.0)
    q.add_argument("--no-joint", action="store_true", help="with --all: skip the joint refinement")
    q.add_argument("--marker-sigma-mm", type=float, default=1.0,
                   help="joint refinement: prior sigma of the frame coordinates (<= 0: fixed)")
    q.add_argument("--sequential", action="store_true",
                   help="use the sequential baseline (pan axis, tilt axis, camera) instead")
    q.add_argument("--force", action="store_true",
                   help="write even if a sanity check fails (never after a failed solve)")
    q.add_argument("--report", help="write the text report here too (default: print only)")
    q.add_argument("--plots", help="folder for convergence.png and residuals_<camera>.png")
    q.set_defaults(func=run_pantilt)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_pantilt(args: argparse.Namespace) -> int:
    from ..calib import (
        CalibrationError,
        calibrate_studio,
        format_report,
        make_options,
        read_frame,
        read_observations,
        write_calibrated_config,
    )
    from ..config import load_studio_config
    from ..io.atomic import check_output_folder

    check_output_folder(args.output)
    if args.report:
        check_output_folder(args.report)
    cfg = load_studio_config(args.init)
    obs = read_observations(args.observations)
    frame = obs.frame(read_frame(args.frame) if args.frame else None)
    ids = None if args.all else args.camera
    try:
        opts = make_options(args.loss, args.loss_scale_px, args.outlier_threshold_px)
    except ValueError as e:
        raise CalibrationError(str(e)) from None
    run = calibrate_studio(cfg, obs, frame, ids, opts, joint=args.all and not args.no_joint,
                           marker_prior_sigma_mm=args.marker_sigma_mm,
                           sequential=args.sequential)
    report = format_report(run, floor_z_mm=0.0, ceiling_z_mm=cfg.studio.ceiling_height_mm)
    print(report, end="")
    if args.report:
        Path(args.report).write_text(report, encoding="utf-8")
    if args.plots:
        from ..calib.plots import plot_convergence, plot_residual_map

        d = Path(args.plots)
        d.mkdir(parents=True, exist_ok=True)
        ok = [c for c in run.cameras if len(c.summary.cost_per_iteration)]
        if ok:
            plot_convergence(ok, d / "convergence.png")
        for c in ok:
            plot_residual_map(c, d / f"residuals_{c.camera_id}.png")
    if not run.ok:
        print(f"ptmocap calibrate pantilt: nothing written to {args.output} (calibration failed)",
              file=sys.stderr)
        raise CalibrationError("; ".join(run.failures()))
    write_calibrated_config(cfg, run, args.output, force=args.force)
    print(f"wrote {args.output}")
    return 0
