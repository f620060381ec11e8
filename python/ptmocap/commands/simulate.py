"""``ptmocap simulate``: film a take with the simulated studio and write images, truth and the
encoder log (file formats: :mod:`ptmocap.sim.files`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="render a take with the simulated pan-tilt studio (images + truth)",
        description="Renders the simulated studio's cameras filming a take: lossless 8-bit "
                    "images (one raw stack per camera, or PNGs), ground truth (truth.npz) and "
                    "the encoder log (encoders.csv). See docs/simulation.md.")
    p.add_argument("--config", help="studio YAML (default: the packaged six-camera studio)")
    p.add_argument("--motion", help="C3D or TRC take (default: simulation.motion.take, i.e. the "
                                    "shipped walking2.c3d)")
    p.add_argument("--frames", type=int, default=None,
                   help="number of frames at the studio frame rate (default: the whole take)")
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--seed", type=int, default=None, help="override simulation.seed")
    p.add_argument("--tracking", choices=["follow", "home"], default=None,
                   help="override simulation.tracking")
    p.add_argument("--format", choices=["raw-u8", "png"], default="raw-u8",
                   help="image encoding: one raw stack per camera (default) or one PNG per frame")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..config import load_studio_config
    from ..errors import ConfigError
    from ..sim import SimulatedStudio
    from ..sim.files import RecordingWriter

    cfg = load_studio_config(args.config)
    if args.seed is not None:
        cfg.simulation.seed = args.seed
    if args.frames is not None and args.frames < 1:
        raise ConfigError("--frames", f"must be >= 1, got {args.frames}")
    studio = SimulatedStudio(cfg, args.motion, tracking=args.tracking)
    n = studio.num_frames if args.frames is None else args.frames
    if n > studio.num_frames:
        print(f"ptmocap simulate: the motion lasts {studio.num_frames} frames; "
              f"writing {studio.num_frames}, not {n}")
        n = studio.num_frames
    out = Path(args.out)
    writer = RecordingWriter(out, studio, encoding=args.format)
    t0 = time.perf_counter()
    drawn = 0
    try:
        for frame in tqdm(studio.frames(n), total=n, unit="frame", disable=args.quiet,
                          desc="simulate"):
            writer.write(frame)
            drawn += int(frame.truth.drawn.sum())
    finally:
        writer.close()
    dt = time.perf_counter() - t0
    print(f"ptmocap simulate: {n} frames x {studio.num_cameras} cameras, {len(studio.labels)} "
          f"markers ({drawn / max(n, 1) / studio.num_cameras:.1f} drawn per camera-frame) in "
          f"{dt:.1f} s ({n / dt:.0f} fps) -> {out}/")
    return 0
