"""``ptmocap export TAKE -o out.c3d|out.trc``: a studio take as a labeled C3D or TRC file."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write a studio take as C3D or TRC (labels, estimated "
                       "flags, frame rate)")
    p.add_argument("take", help="take directory or take.ptmt file recorded by ptmocap-studio")
    p.add_argument("-o", "--output", required=True, help="out.c3d or out.trc")
    p.add_argument("--unlabeled", action="store_true", help="also write unlabeled points (*N)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..io import write_take
    from ..studio_take import read_studio_take, studio_take_to_take

    st = read_studio_take(args.take)
    take = studio_take_to_take(st, include_unlabeled=args.unlabeled)
    write_take(args.output, take)
    est = int(take.estimated().sum())
    vis = take.visible()
    print(f"wrote {args.output}: {take.num_frames} frames x {take.num_markers} markers at "
          f"{take.rate:g} Hz, {100 * vis.mean():.1f}% present, {est} estimated marker-frames"
          + (f" ({st.truncated_bytes} trailing bytes of an unfinished record ignored)"
             if st.truncated_bytes else ""))
    return 0
