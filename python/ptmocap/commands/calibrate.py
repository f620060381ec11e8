"""``ptmocap calibrate pantilt|wand|bump-check``: calibrate cameras.

``pantilt`` calibrates pan-tilt cameras from an observation CSV:

    ptmocap calibrate pantilt --observations obs.csv --init studio.yaml --camera cam0 \
        -o calibrated.yaml
    ptmocap calibrate pantilt --observations obs.csv --init studio.yaml --all -o calibrated.yaml

``wand`` calibrates fixed cameras (or heads held at one orientation) from a wand wave and an
L-frame on the floor, both centroid files (:mod:`ptmocap.reconstruct`'s format), or renders both
with the simulated studio first (``--simulate``)::

    ptmocap calibrate wand --wave wave.jsonl --floor floor.jsonl -o wand_cal.json --plots out/
    ptmocap calibrate wand --simulate -o wand_cal.json
    ptmocap calibrate wand --pan-tilt --wave home.jsonl --wave follow.jsonl --floor floor.jsonl \
        -o calibrated.yaml       # DH heads too: a wave at home and one following the wand

``bump-check`` compares a short new wave with a saved wand calibration and names the cameras
that moved (exit status 3 when one did)::

    ptmocap calibrate bump-check --calibration wand_cal.json --wave new_wave.jsonl
    ptmocap calibrate bump-check --calibration wand_cal.json --simulate --move cam2

The observation format is documented in :mod:`ptmocap.calib.observations` and
docs/calibration.md. The output YAML is written only when every solve succeeded (temporary file
+ rename), so a failed run never replaces an existing calibration.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

__all__ = ["register", "run_bump_check", "run_pantilt", "run_wand"]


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

    w = csub.add_parser("wand", help="wand + L-frame calibration of fixed cameras (Ceres)")
    src = w.add_mutually_exclusive_group(required=True)
    src.add_argument("--wave", action="append",
                     help="centroid file (.jsonl) of the wand wave (repeatable with --pan-tilt)")
    src.add_argument("--simulate", action="store_true",
                     help="render the wave and the L-frame with the simulated studio first")
    w.add_argument("--floor", help="centroid file of the L-frame lying still on the floor "
                   "(required with --wave; without it the world is the reference camera's frame "
                   "only if --no-floor is given)")
    w.add_argument("--no-floor", action="store_true", help="no L-frame: world = reference camera")
    w.add_argument("--pan-tilt", action="store_true",
                   help="calibrate the DH heads too: the waves' encoder angles enter the chain "
                   "(give a wave with the heads at home and one with them following the wand); "
                   "-o is then a studio YAML")
    w.add_argument("--init", help="studio YAML with the cameras' nominal intrinsics "
                   "(default: the packaged studio)")
    w.add_argument("--wand", default=None, help="marker offsets along the wand, mm "
                   "(default 0,60,200,300,500)")
    w.add_argument("--floor-frame", default=None, help="L-frame marker centres in the world, mm, "
                   "'x,y,z;x,y,z;...' (default: 0,0,7;500,0,7;1000,0,7;0,800,7)")
    w.add_argument("--wave-s", type=float, default=60.0, help="--simulate: wave length, s")
    w.add_argument("--every", type=int, default=5, help="use every n-th frame of the wave")
    w.add_argument("--write-centroids", metavar="DIR",
                   help="--simulate: also write wave.jsonl and floor.jsonl here")
    w.add_argument("-o", "--output", required=True, help="wand calibration (JSON) to write")
    w.add_argument("--report", help="write the text report here too")
    w.add_argument("--plots", help="folder for coverage.png and convergence.png")
    w.add_argument("--no-progress", action="store_true", help="no progress bars")
    w.set_defaults(func=run_wand)

    b = csub.add_parser("bump-check", help="compare a new wand wave with a saved calibration")
    b.add_argument("--calibration", required=True, help="wand calibration JSON (calibrate wand)")
    bsrc = b.add_mutually_exclusive_group(required=True)
    bsrc.add_argument("--wave", help="centroid file of the new, short wave")
    bsrc.add_argument("--simulate", action="store_true",
                      help="render a new wave with the simulated studio (see --move)")
    b.add_argument("--init", help="--simulate: studio YAML (default: the packaged studio)")
    b.add_argument("--move", metavar="CAMERA", help="--simulate: knock this camera first")
    b.add_argument("--move-mm", type=float, default=2.0, help="--move: sideways shift, mm")
    b.add_argument("--move-deg", type=float, default=0.1, help="--move: turn about z, deg")
    b.add_argument("--wave-s", type=float, default=10.0, help="--simulate: wave length, s")
    b.add_argument("--every", type=int, default=5, help="use every n-th frame of the wave")
    b.add_argument("--max-shift-px", type=float, default=0.2,
                   help="a camera whose image of the wave shifts more than this moved, px")
    b.set_defaults(func=run_bump_check)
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


def _bar(enabled: bool, total: int | None, desc: str, unit: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled, file=sys.stderr,
                leave=False, dynamic_ncols=True)


def run_wand(args: argparse.Namespace) -> int:
    from ..calib import CalibrationError
    from ..calib import wand as W
    from ..config import load_studio_config
    from ..io.atomic import check_output_folder
    from ..reconstruct import read_centroids, write_centroids

    check_output_folder(args.output)
    if args.report:
        check_output_folder(args.report)
    if args.wave and len(args.wave) > 1 and not args.pan_tilt:
        raise CalibrationError("calibrate wand: several --wave files need --pan-tilt")
    if args.wave and not args.floor and not args.no_floor:
        raise CalibrationError("calibrate wand: --floor (the L-frame's centroid file) is needed "
                               "to set the world; give --no-floor to skip it")
    if args.every < 1:
        raise CalibrationError(f"calibrate wand: --every must be >= 1, got {args.every}")
    try:
        wand = W.parse_wand(args.wand or W.DEFAULT_WAND_MM)
        floor_model = (W.parse_floor_frame(args.floor_frame) if args.floor_frame
                       else np.asarray(W.DEFAULT_FLOOR_FRAME_MM) + [0.0, 0.0, 7.0])
    except ValueError as e:
        raise CalibrationError(str(e)) from None
    cfg = load_studio_config(args.init)
    show = not args.no_progress
    noise_floor = None
    if args.simulate:
        from ..calib import wand_sim as WS

        n = int(args.wave_s * cfg.frame_rate_hz) // args.every + 1
        waves: list = []
        for tracking in ("home", "follow") if args.pan_tilt else ("home",):
            with _bar(show, n, f"rendering the wave (heads {tracking})", "frame") as bar:
                wave = WS.film_wave(cfg, args.wave_s, args.every, wand.offsets_mm,
                                    seed=len(waves) + 1, tracking=tracking,
                                    progress=lambda k, total: bar.update(1))
            waves.append(wave.frames)
            if noise_floor is None:
                noise_floor = wave.noise_floor_px
        floor_frames, _ = WS.film_floor_frame(cfg, floor_model - [0.0, 0.0, 7.0])
        if args.write_centroids:
            d = Path(args.write_centroids)
            d.mkdir(parents=True, exist_ok=True)
            for i, fr in enumerate(waves):
                write_centroids(d / f"wave{i}.jsonl", fr, cfg.frame_rate_hz)
            write_centroids(d / "floor.jsonl", floor_frames, cfg.frame_rate_hz)
    else:
        waves = [read_centroids(w)[1] for w in args.wave]
        floor_frames = read_centroids(args.floor)[1] if args.floor else []
    frames = [f for fr in waves for f in fr]
    seen = {ob.camera for f in frames for ob in f.cameras}
    cams = [c for c in cfg.cameras if c.id in seen]
    if len(cams) < 2:
        raise CalibrationError(f"calibrate wand: the wave has {len(cams)} of the config's cameras "
                               f"({[c.id for c in cfg.cameras]}); at least 2 are needed")
    ids = [c.id for c in cams]
    sightings = W.pool_sightings([W.find_sightings(fr, ids, wand) for fr in waves])
    with _bar(show, None, "bundle adjustment", "it") as bar:
        def progress(stage: int, it: int, cost: float) -> None:
            bar.update(1)
            bar.set_postfix(stage=("coarse", "fine")[stage], cost=f"{cost:.4g}")

        if args.pan_tilt:
            return _finish_pan_tilt(args, cfg, cams, wand, sightings, floor_frames, floor_model,
                                    progress if show else None)
        init = W.initial_cameras(ids, [c.intrinsics.to_core() for c in cams])
        cal = W.calibrate_wand(init, wand, sightings, progress=progress if show else None)
    if floor_frames:
        W.set_world_from_floor(cal, W.floor_centroids(floor_frames, ids), floor_model)
    report = W.format_wand_report(cal, noise_floor)
    print(report, end="")
    if args.report:
        Path(args.report).write_text(report, encoding="utf-8")
    if args.plots:
        from ..calib.wand_plots import plot_coverage, plot_wand_convergence

        d = Path(args.plots)
        d.mkdir(parents=True, exist_ok=True)
        plot_coverage(cal, d / "coverage.png")
        plot_wand_convergence(cal, d / "convergence.png")
        print(f"plots: {d / 'coverage.png'}, {d / 'convergence.png'}")
    W.save_wand_calibration(cal, args.output)
    print(f"wrote {args.output}")
    return 0


def _finish_pan_tilt(args, cfg, cams, wand, sightings, floor_frames, floor_model, progress) -> int:
    from ..calib import CalibrationError
    from ..calib import wand as W

    ids = [c.id for c in cams]
    cal = W.calibrate_wand_pan_tilt([c.to_core() for c in cams], wand, sightings,
                                    progress=progress)
    if floor_frames:
        first = {ob.camera: ob for ob in floor_frames[0].cameras}
        missing = [i for i in ids if i not in first or first[i].pan_rad is None
                   or first[i].tilt_rad is None]
        if missing:
            raise CalibrationError(f"calibrate wand --pan-tilt: the floor file gives no head "
                                   f"angles for {missing}")
        angles = np.array([[first[i].pan_rad, first[i].tilt_rad] for i in ids])
        W.set_world_from_floor_heads(cal, W.floor_centroids(floor_frames, ids), angles,
                                     floor_model)
    s = cal.summary
    lines = ["Wand calibration of pan-tilt heads", "",
             f"{len(sightings)} sightings in {s.num_frames} frames; {s.iterations} LM iterations, "
             f"{s.solve_time_s:.2f} s; RMS {s.rms_px:.4f} px", "",
             f"{'camera':<10}{'sightings':>10}{'dropped':>9}{'RMS px':>9}{'p95 px':>9}"
             f"{'start px':>10}  note"]
    for q in s.quality:
        lines.append(f"{q.id:<10}{q.num_sightings:>10}{q.num_outliers:>9}{q.rms_px:>9.4f}"
                     f"{q.p95_px:>9.4f}{q.initial_rms_px:>10.2f}"
                     + ("  SUSPECT: " + q.why_suspect if q.suspect else ""))
    lines.append(f"\nwand length |error| mean {s.length_error_mean_mm:.3f} mm, p95 "
                 f"{s.length_error_p95_mm:.3f} mm")
    if cal.floor is not None:
        lines.append(f"floor frame: fit {cal.floor.rms_mm:.3f} mm RMS")
    report = "\n".join(lines) + "\n"
    print(report, end="")
    if args.report:
        Path(args.report).write_text(report, encoding="utf-8")
    W.write_pan_tilt_config(cfg, cal, args.output)
    print(f"wrote {args.output}")
    return 0


def run_bump_check(args: argparse.Namespace) -> int:
    from ..calib import CalibrationError
    from ..calib import wand as W
    from ..reconstruct import read_centroids

    saved, wand = W.load_wand_calibration(args.calibration)
    ids = [c.id for c in saved]
    if args.simulate:
        from ..calib import wand_sim as WS
        from ..config import load_studio_config

        cfg = load_studio_config(args.init)
        if args.move:
            if args.move not in [c.id for c in cfg.cameras]:
                raise CalibrationError(f"bump-check --move: no camera '{args.move}' "
                                       f"(cameras: {[c.id for c in cfg.cameras]})")
            cfg = WS.moved_config(cfg, args.move, (args.move_mm, 0.0, 0.0),
                                  (0.0, 0.0, args.move_deg))
        frames = WS.film_wave(cfg, args.wave_s, args.every, wand.offsets_mm, seed=7).frames
    else:
        _, frames = read_centroids(args.wave)
    b = W.check_bump(saved, wand, W.find_sightings(frames, ids, wand), args.max_shift_px)
    print(W.format_bump_report(b, args.max_shift_px), end="")
    return 3 if b.moved else 0
