"""``ptmocap label``: label every frame of a take with a body model (offline).

The input's point names and order are ignored: every frame is an unlabeled point cloud (points
may be shuffled from frame to frame, NaN slots allowed). Virtual and computed points of the input
(model outputs such as joint centres and segment axes, the angle, force, moment and power
channels: ``ptmocap.io.virtual``) are left out, with a line saying how many, unless
``--keep-virtual``; unlabeled ``*NN`` trajectories stay in. The output take has the model's marker
names, in ``model.marker_names`` order. Estimated markers (missing in the frame, placed from the
fitted pose of their part) are written with the estimated flag: in C3D their residual word is 0
(the C3D convention for interpolated/filled data), in TRC they are written like observed values
(TRC has no flag; use ``--assignments`` to tell them apart). Unlabeled frames/markers are NaN.

Modes: ``offline`` (the default) labels with the temporal prior forward and backward through
the take and merges the two passes, the most labels for a recorded take; ``stream`` (``--prior``)
labels forward only, as the studio does live; ``per-frame`` labels every frame on its own.
On the real takes (docs/labeling.md) offline and stream reach >= 99.5 % of findable markers with
<= 0.2 % wrong labels on all five takes, per frame on two.

``--option KEY=VALUE`` sets any other labeler option (``LabelerOptions``), e.g.
``continuity=0`` or ``ambiguity_margin=0.5``; an unknown key or a value out of range is an error
before anything is read.

Several subjects and objects in one volume (a scene, :mod:`ptmocap.scene`): ``--model A.yaml
--model B.yaml [--name alice --name bob]`` labels them together as one body, each marker named
``subject:marker``; ``--count N`` (one per ``--model``) uses a model for N identical subjects,
``wand1``..``wandN``. A subject's name is its ``--name``, else the prefix its model's markers carry,
else the model file's stem (``wand`` for wand.yaml). A C3D output lists the subjects in its SUBJECTS group. With the
temporal prior (offline, stream) identical subjects keep their names from frame to frame.

``--assignments A.npz`` saves ``labels`` (marker names), ``assignment`` (int32, frames x input
points: index into labels, -1 = unlabeled) and ``estimated`` (bool, frames x markers).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from ._args import whole_number

__all__ = ["register", "run"]


_positive = whole_number(1)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("label", help="label a take (C3D/TRC) with a body model",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", help="input take (.c3d, .trc or QTM .tsv); names and order of its points are ignored")
    p.add_argument("-o", "--output", required=True, help="output take (.c3d, .trc or .tsv)")
    p.add_argument("--model", required=True, action="append",
                   help="body model YAML (ptmocap model fit); repeat for several subjects in one volume")
    p.add_argument("--name", action="append", metavar="SUBJECT",
                   help="subject name of each --model, in order (default: the model's marker prefix, or its file's stem)")
    p.add_argument("--count", action="append", type=_positive, metavar="N",
                   help="identical subjects of each --model, in order, named NAME1..NAMEN (default 1)")
    p.add_argument("--assignments", help="also write per-frame assignments to this .npz")
    p.add_argument("--threads", type=int, default=0, help="worker threads (default: all cores)")
    p.add_argument("--method", choices=["fast", "reference"], default="fast")
    p.add_argument("--mode", choices=["offline", "stream", "per-frame"], default="offline",
                   help="offline (default): the temporal prior forward and backward, merged (the most labels for "
                        "a recorded take); stream: forward only, as live; per-frame: every frame on its own")
    p.add_argument("--per-frame", dest="mode", action="store_const", const="per-frame", help="same as --mode per-frame")
    p.add_argument("--prior", dest="mode", action="store_const", const="stream", help="same as --mode stream")
    p.add_argument("--bidirectional", dest="mode", action="store_const", const="offline",
                   help="same as --mode offline (the default)")
    p.add_argument("--isolated-min-found", type=int, default=3, metavar="N",
                   help="a part none of whose linked neighbours is found keeps its markers unlabeled unless "
                        "N of them are observed (default 3: label it; 4: conservative, nearly no wrong labels)")
    p.add_argument("--chunk", type=_positive, default=1024, help="frames per C++ call (progress granularity)")
    p.add_argument("--prior-chunk", type=_positive, default=256, metavar="N",
                   help="with the prior, it restarts every N frames (chunks label in parallel; longer chunks "
                        "carry tracks further: walking2 offline 96.8 -> 97.4 %% findable from 50 to 250)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", type=_option,
                   help="a labeler option (repeatable), e.g. continuity=0, partial_neighbours=0, "
                        "ambiguity_margin=0.5, track_coast_frames=5 (docs/labeling.md)")
    p.add_argument("--keep-virtual", action="store_true",
                   help="also feed the input's virtual/computed points (model outputs, joint centres, "
                        "angles, forces; left out by default) to the labeler as observations")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


# Set by the command itself (mode, threads, method, chunks): not through --option.
_OWN = {"num_threads", "method", "use_prior", "bidirectional", "prior_chunk", "isolated_min_found"}


def _option(text: str) -> tuple[str, float | int | bool]:
    from ..label import parse_labeler_option

    try:
        return parse_labeler_option(text, exclude=_OWN)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def label_points(model, points: np.ndarray, threads: int = 0, method: str = "fast", prior: bool = False,
                 chunk: int = 1024, progress: bool = False, isolated_min_found: int = 3, bidirectional: bool = False,
                 prior_chunk: int = 256, options: dict | None = None):
    """Labels (F, N, 3) points; returns (markers (F, M, 3) with NaN, estimated (F, M) bool,
    assignment (F, N) int32, results). ``options``: more LabelerOptions fields."""
    from ..label import Labeler

    lab = Labeler(model, threads=threads, method=method, use_prior=prior or bidirectional,
                  isolated_min_found=isolated_min_found, bidirectional=bidirectional, prior_chunk=prior_chunk,
                  **(options or {}))
    f, n, _ = points.shape
    m = len(model.marker_names)
    out = np.full((f, m, 3), np.nan)
    est = np.zeros((f, m), dtype=bool)
    assignment = np.full((f, n), -1, dtype=np.int32)
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=f, unit="frame", file=sys.stderr)
        except ImportError:  # pragma: no cover
            bar = None
    results = []
    for start in range(0, f, chunk):
        stop = min(f, start + chunk)
        rs = lab.label_batch(points[start:stop])
        for k, r in enumerate(rs):
            fi = start + k
            a = r.assignment
            assignment[fi] = a
            sel = a >= 0
            out[fi, a[sel]] = points[fi, sel]
            for mi, pos in r.estimated.items():
                out[fi, mi] = pos
                est[fi, mi] = True
        results.extend(rs)
        if bar is not None:
            bar.update(stop - start)
    if bar is not None:
        bar.close()
    return out, est, assignment, results


def run(args: argparse.Namespace) -> int:
    from ..errors import FileFormatError
    from ..io import Take, check_output_path, read_take, write_take
    from ..io.atomic import check_output_folder
    from ..io.take import FLAG_ESTIMATED
    from ..label import BodyModel

    check_output_path(args.output)
    if args.assignments:
        check_output_folder(args.assignments)

    options = dict(args.option)
    if options:  # their ranges, before anything is read
        from ..label import check_labeler_options

        check_labeler_options(options, "--option")
    scene = _scene(args, BodyModel)
    model = BodyModel.load(args.model[0]) if scene is None else scene.model
    from ..io.virtual import drop_virtual

    take = drop_virtual(read_take(args.input), keep=args.keep_virtual, command="label")
    pts = take.points.copy()
    pts[np.all(pts == 0.0, axis=2)] = np.nan  # x = y = z = 0 is "missing" in many C3D writers
    if not np.isfinite(pts).any():
        raise FileFormatError(args.input, f"no marker position in any of its {take.num_frames} "
                              "frames (all missing): nothing to label")
    t0 = time.perf_counter()
    out, est, assignment, results = label_points(
        model, pts, args.threads, args.method, args.mode != "per-frame", args.chunk,
        progress=not args.quiet and take.num_frames > 500, isolated_min_found=args.isolated_min_found,
        bidirectional=args.mode == "offline", prior_chunk=args.prior_chunk, options=options)
    wall = time.perf_counter() - t0
    names = model.marker_names
    # A labeled marker keeps its input point's residual and camera mask where the input has them
    # (> 0); NaN otherwise, which C3D writes as the smallest measured residual.
    residuals = np.full(out.shape[:2], np.nan)
    masks = np.zeros(out.shape[:2], np.uint8)
    fi, pi = np.nonzero(assignment >= 0)
    if take.residuals is not None:
        r = take.residuals[fi, pi]
        residuals[fi, assignment[fi, pi]] = np.where(r > 0, r, np.nan)
    if take.camera_masks is not None:
        masks[fi, assignment[fi, pi]] = take.camera_masks[fi, pi]
    residuals[est] = 0.0
    masks[est] = 0
    flags = np.where(est, FLAG_ESTIMATED, 0).astype(np.uint8)
    meta: dict = {}
    prefixes = {n.rsplit(":", 1)[0] for n in names if ":" in n}
    if scene is not None:
        meta["subjects"] = scene.subject_names
    elif len(prefixes) == 1 and all(":" in n for n in names):  # the model's subject prefix
        meta["subject"] = prefixes.pop()
    write_take(args.output, Take(points=out, labels=names, rate=take.rate, first_frame=take.first_frame,
                                 residuals=residuals, flags=flags, metadata=meta, camera_masks=masks))
    if args.assignments:
        np.savez_compressed(args.assignments, labels=np.array(names), assignment=assignment, estimated=est)
    f = take.num_frames
    observed = np.isfinite(pts[..., 0])
    full = int(np.sum(np.all(np.isfinite(out[..., 0]), axis=1)))
    unlabeled = int(np.sum(observed & (assignment < 0)))
    us = np.mean([r.time_us for r in results]) if results else 0.0
    print(f"ptmocap label: {f} frames, {len(names)} markers, {args.mode} -> {args.output}")
    print(f"  frames fully labeled : {full} / {f} ({100.0 * full / max(1, f):.1f} %)")
    print(f"  markers estimated    : {int(est.sum())} ({100.0 * est.sum() / max(1, est.size):.2f} % of marker-frames)")
    print(f"  unlabeled points     : {unlabeled} of {int(observed.sum())} observed")
    print(f"  time                 : {us:.1f} us/frame in C++, {wall:.2f} s wall")
    if scene is not None:
        labeled = np.isfinite(out[..., 0]) & ~est
        for k, name in enumerate(scene.subject_names):
            cols = scene.marker_subject == k
            print(f"  subject {name:13s}: {int(labeled[:, cols].sum())} marker-frames labeled, "
                  f"{int(est[:, cols].sum())} estimated ({int(cols.sum())} markers)")
    return 0


def _scene(args: argparse.Namespace, body_model):
    """The scene of several --model / --name / --count, or None for one plain model."""
    from ..errors import ConfigError
    from ..scene import Scene

    models, names, counts = args.model, args.name, args.count
    if len(models) == 1 and not names and not counts:
        return None
    if names and len(names) != len(models):
        raise ConfigError("--name", f"{len(names)} names for {len(models)} --model (give one per --model)")
    if counts and len(counts) != len(models):
        raise ConfigError("--count", f"{len(counts)} counts for {len(models)} --model (give one per --model)")
    loaded = [body_model.load(m) for m in models]
    try:
        return Scene.from_models(loaded, names, counts)
    except ValueError as e:
        raise ConfigError("--model", str(e)) from None
