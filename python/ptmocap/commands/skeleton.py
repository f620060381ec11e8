"""``ptmocap skeleton TAKE --model M.yaml -o out.bvh|out.mot``: skeleton and joint angles of a
labeled take (offline).

The input is a labeled marker file (.c3d, .trc, QTM .tsv) or a studio take folder; its markers
are matched to the body model by name (label an unlabeled file first: ``ptmocap label``). Every
part is posed by a rigid fit of its visible markers (>= 3), hinge axes (knees, elbows by name;
``--hinge`` to choose) by SARA over the take, and the joint angles of every frame computed in
C++ (``ptm::skeleton``: ISB sequences, Z-X-Y, shoulders Y-X-Y; continuous; a part missing in a
frame posed by a least-squares fit of the whole skeleton and flagged estimated). Outputs:

* ``.bvh``: the hierarchy (one joint per part, OFFSETs fixed per subject, mm, Y up) and the
  motion; joints with no pose in a frame hold their nearest posed frame.
* ``.mot``: OpenSim joint angles (degrees; the root's position in metres), NaN where none.
* ``.c3d``: the input's markers plus ``<bone>Angles`` points (degrees, listed in POINT:ANGLES as
  Vicon writes them) and ``<bone>JC`` joint centres; estimated bones flagged (residual 0).

docs/skeleton.md has the frames, sequences and the figures.
"""

from __future__ import annotations

import argparse

__all__ = ["register", "run"]


def _sequence(text: str) -> tuple[str, str]:
    bone, sep, seq = text.partition("=")
    if not sep or not bone or len(seq) != 3:
        raise argparse.ArgumentTypeError(
            f"expected BONE=SEQUENCE (e.g. lupperarm=YXY), got {text!r}"
        )
    return bone, seq.upper()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "skeleton",
        help="skeleton and joint angles of a labeled take, as BVH or OpenSim .mot",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="labeled take: .c3d, .trc, QTM .tsv, or a studio take folder")
    p.add_argument("--model", required=True, help="body model YAML with joints (ptmocap model fit)")
    p.add_argument("-o", "--output", required=True, help="out.bvh, out.mot or out.c3d")
    p.add_argument("--root", help="root part (default: pelvis, else the part with the most links)")
    p.add_argument(
        "--hinge",
        action="append",
        metavar="BONE",
        help="a 1-DOF joint (its child part; repeatable); default: the shanks and forearms by name",
    )
    p.add_argument(
        "--sequence",
        action="append",
        default=[],
        type=_sequence,
        metavar="BONE=SEQ",
        help="rotation sequence of a bone's joint (default ZXY; upper arms YXY)",
    )
    p.set_defaults(func=run)


def _read(path: str):
    from pathlib import Path

    from ..io import read_take

    if Path(path).is_dir() or path.endswith(".ptmt"):
        from ..studio_take import read_studio_take, require_frames, studio_take_to_take

        st = read_studio_take(path)
        require_frames(st)
        return studio_take_to_take(st)
    return read_take(path)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from ..errors import ConfigError
    from ..io.atomic import check_output_folder
    from ..label import BodyModel
    from ..skeleton import skeleton_from_markers

    suffix = Path(args.output).suffix.lower()
    if suffix not in (".bvh", ".mot", ".c3d"):
        raise ConfigError("-o", f"unknown output type '{suffix}' (expected .bvh, .mot or .c3d)")
    check_output_folder(args.output)
    model = BodyModel.load(args.model)
    take = _read(args.input)
    pts = take.points.copy()
    pts[np.all(pts == 0.0, axis=2)] = np.nan
    motion = skeleton_from_markers(
        model,
        pts,
        take.labels,
        take.rate,
        root=args.root,
        sequences=dict(args.sequence),
        hinges=args.hinge,
    )
    if suffix == ".bvh":
        from ..io.bvh import write_bvh

        held = write_bvh(args.output, motion)
        extra = f", {held} bone-frames held from a neighbouring frame"
    elif suffix == ".mot":
        from ..io.mot import motion_table, write_mot

        write_mot(args.output, *motion_table(motion))
        extra = ""
    else:
        from ..io import write_take
        from ..skeleton import motion_take

        write_take(args.output, motion_take(motion, take))
        extra = ""
    sk = motion.skeleton
    valid = motion.valid.all(axis=1)
    print(
        f"wrote {args.output}: {motion.num_frames} frames at {take.rate:g} Hz, {len(sk.bones)} "
        f"bones (root {sk.bones[0].name}; hinges {', '.join(sk.hinge_bones) or 'none'}), "
        f"{100 * valid.mean():.1f}% of frames with every bone, "
        f"{int(motion.estimated.sum())} estimated bone-frames{extra}"
    )
    return 0
