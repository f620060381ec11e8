"""``ptmocap smoke``: load a real take, project it into the studio's cameras, print a summary.

The README's main command until the realtime studio exists: it exercises the file readers, the
configuration and the geometry core end to end on real motion.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

__all__ = ["register", "run"]

DEFAULT_TAKE = "tests/data/opensim-core_walking2.c3d"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("smoke", help="project a real take into the studio and print a summary")
    p.add_argument("--config", help="studio YAML (default: the packaged six-camera studio)")
    p.add_argument("--take", default=DEFAULT_TAKE, help=f"C3D or TRC take (default {DEFAULT_TAKE})")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..config import load_studio_config
    from ..io import read_take

    cfg = load_studio_config(args.config)
    take = read_take(args.take)
    vis = take.visible()
    moving = vis.any(axis=0)
    # Centre the take on the floor (the file's world frame is the lab's, not ours).
    pts = take.points[:, moving]
    centre = np.nanmean(pts.reshape(-1, 3), axis=0)
    up = 2 if abs(np.nanmean(pts[..., 2])) > abs(np.nanmean(pts[..., 1])) else 1
    shift = -centre
    shift[up] = 0.0
    pts = pts + shift
    if up == 1:  # Y-up file: rotate to Z-up
        pts = pts[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    cams = cfg.nominal_cameras()
    flat = pts.reshape(-1, 3)
    ok_rows = np.isfinite(flat[:, 0])
    t0 = time.perf_counter()
    seen = np.zeros((len(cams), flat.shape[0]), dtype=bool)
    for i, cam in enumerate(cams):
        _, valid, in_image = cam.project(np.ascontiguousarray(np.nan_to_num(flat)))
        seen[i] = valid & in_image & ok_rows
    dt = time.perf_counter() - t0
    count = seen.sum(axis=0)[ok_rows]
    print(f"ptmocap smoke run: {Path(args.take).name}")
    print(f"  take    : {take.num_frames} frames x {int(moving.sum())} markers at {take.rate:g} Hz "
          f"({take.num_frames / take.rate:.2f} s), {100 * vis[:, moving].mean():.1f}% visible")
    print(f"  studio  : {cfg.studio.name}, {len(cams)} cameras, {cfg.frame_rate_hz:g} fps")
    for i, cam in enumerate(cams):
        print(f"    {cam.id}: centre {np.round(cam.center).astype(int).tolist()} mm, "
              f"home pan {np.degrees(cam.pan):6.1f} tilt {np.degrees(cam.tilt):5.1f} deg, "
              f"sees {100 * seen[i][ok_rows].mean():5.1f}% of marker-frames")
    print(f"  coverage: marker-frames seen by >=2 cameras {100 * (count >= 2).mean():.1f}%, "
          f">=3 cameras {100 * (count >= 3).mean():.1f}% (fixed cameras at home)")
    print(f"  projected {int(ok_rows.sum()) * len(cams)} points in {1e3 * dt:.1f} ms")
    return 0
