"""``ptmocap view``: markers, labels, links, part poses and moving camera frusta in rerun, from a
recorded take or live from a QTM real-time stream (ptmocap's studio or any QTM server)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run", "parse_host_port"]


def parse_host_port(text: str, default_port: int = 22223) -> tuple[str, int]:
    """``"host"``, ``"host:port"`` -> (host, port)."""
    host, _, port = text.rpartition(":") if ":" in text else (text, "", "")
    if not host:
        raise ValueError(f"view --connect: empty host in {text!r}")
    if port:
        if not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"view --connect: bad port {port!r} in {text!r}")
        return host, int(port)
    return host, default_port


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="3D view (rerun) of a take or of a live QTM real-time stream")
    p.add_argument("take", nargs="?", help="C3D or TRC take to show")
    p.add_argument(
        "--connect", metavar="HOST[:PORT]", help="read a live stream (QTM RT protocol, port 22223)"
    )
    p.add_argument(
        "--save", metavar="OUT.rrd", help="write a rerun recording instead of opening the viewer"
    )
    p.add_argument("--config", help="studio YAML for the cameras (default: the packaged studio)")
    p.add_argument("--model", help="take: body model YAML with joints; also draw its skeleton's bones")
    p.add_argument("--frames", type=int, help="stop after this many frames")
    p.add_argument("--step", type=int, default=1, help="take: log every n-th frame (default 1)")
    p.add_argument("--duration", type=float, help="stream: stop after this many seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..io import read_take
    from ..view import view_stream, view_take

    if bool(args.take) == bool(args.connect):
        raise SystemExit("ptmocap view: give either a TAKE or --connect HOST[:PORT]")
    spawn = args.save is None
    if args.take:
        model = None
        if args.model:
            from ..label import BodyModel

            model = BodyModel.load(args.model)
        logger = view_take(
            read_take(args.take),
            model=model,
            config=args.config,
            save=args.save,
            spawn=spawn,
            max_frames=args.frames,
            step=args.step,
            progress=True,
        )
        source = Path(args.take).name
    else:
        host, port = parse_host_port(args.connect)
        if args.duration is None and args.frames is None and args.save is not None:
            raise SystemExit("ptmocap view --connect --save: also give --duration or --frames")
        logger = view_stream(
            host,
            port,
            save=args.save,
            spawn=spawn,
            duration_s=args.duration,
            max_frames=args.frames,
        )
        source = f"{host}:{port}"
    where = args.save if args.save else "the rerun viewer"
    print(
        f"view: {logger.frames_logged} frames of {source} ({len(logger.labels)} labels, "
        f"{len(logger.links)} links, {len(logger.body_names)} parts) -> {where}"
    )
    return 0
