#!/usr/bin/env python3
"""Joint-angle error of the skeleton on the simulated studio, per joint (RMS, degrees).

    PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/skeleton_accuracy.py \
        [--seconds 4] [--take DIR]

Runs ``ptmocap-studio`` on its simulated default (the real walking2 take filmed by six pan-tilt
cameras, every frame processed) with the body model fitted on tests/data's walking2 and its
segments file, recording a take (or reads ``--take``, recorded so). Truth: the simulator's
ground truth is the real take's markers resampled and placed on the floor; the true part poses
are rigid fits of those noise-free markers (``ptmocap.skeleton.part_poses``). Measured: the part
poses the studio's labeler found live, as recorded. One skeleton (built, with its SARA hinge
axes, from the true poses) solves both, so the error is the pipeline's alone. Prints per joint
the RMS of each angle over the frames where both are posed, split by whether the measured bone
was observed or estimated (its part lost), and the frames counted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--take", help="a take recorded by ptmocap-studio with --every-frame")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args()

    from ptmocap.config import load_studio_config
    from ptmocap.io import read_take
    from ptmocap.label import BodyModel
    from ptmocap.model_fit import fit_model, load_segments
    from ptmocap.sim import studio as simstudio
    from ptmocap.skeleton import Skeleton, part_poses
    from ptmocap.studio_take import read_studio_take

    tmp = tempfile.TemporaryDirectory()
    if args.take is None:
        data = ROOT / "tests" / "data"
        take = read_take(data / "opensim-core_walking2.c3d")
        pts = take.points.copy()
        pts[np.all(pts == 0.0, axis=2)] = np.nan
        model, _ = fit_model(
            load_segments(data / "segments" / "opensim-core_walking2.yaml"), pts, take.labels
        )
        model_path = Path(tmp.name) / "walking2.yaml"
        model.save(model_path)
        take_dir = Path(tmp.name) / "take"
        studio = Path(sys.executable).parent / "ptmocap-studio"
        r = subprocess.run(
            [
                str(studio),
                "--model",
                str(model_path),
                "--seconds",
                str(args.seconds),
                "--every-frame",
                "--take-dir",
                str(take_dir),
                "--no-stream",
                "--quiet",
            ],
            stdout=subprocess.DEVNULL,
        )
        if r.returncode != 0:
            sys.exit(
                f"skeleton_accuracy: {studio.name} failed (exit {r.returncode}); see its error above"
            )
    else:
        take_dir = Path(args.take)
    st = read_studio_take(take_dir)
    model = BodyModel.load(take_dir / "body.yaml")
    cfg = load_studio_config()  # the packaged studio the take was recorded with (its default)
    motion, _ = simstudio.load_motion(cfg)
    rate = st.frame_rate_hz
    n = max(2, int(np.floor(motion.duration_s * rate + 1e-9)) + 1)
    idx = np.array([f.frame_index for f in st.frames]) % n
    truth_pts = np.asarray(motion.positions(idx / rate), dtype=np.float64)
    # Truth part poses: rigid fits of the noise-free markers.
    t_rot, t_tr, t_found = part_poses(model, truth_pts, list(motion.labels))
    # Measured part poses: as the studio's labeler found them.
    P = len(model.parts)
    m_rot = np.full((len(st.frames), P, 3, 3), np.nan)
    m_tr = np.full((len(st.frames), P, 3), np.nan)
    m_found = np.zeros((len(st.frames), P), dtype=bool)
    for k, fr in enumerate(st.frames):
        parts = fr.parts
        m_found[k] = parts["found"].astype(bool)
        m_rot[k] = parts["R"].reshape(P, 3, 3)
        m_tr[k] = parts["t"].reshape(P, 3)
    sk = Skeleton.build(model, t_rot, t_found)
    truth = sk.solve(t_rot, t_tr, t_found, rate)
    meas = sk.solve(m_rot, m_tr, m_found, rate)
    both = truth.valid & meas.valid
    # Angles 360 deg apart are the same joint pose: the error is wrapped to (-180, 180].
    err = (meas.angles_deg - truth.angles_deg + 180.0) % 360.0 - 180.0

    # Branch-free figure: the angle of the rotation between the true and measured joint rotations.
    def geodesic(m):
        out = np.full(both.shape, np.nan)
        for b, bone in enumerate(sk.bones):
            p = sk.bone_names.index(bone.parent) if bone.parent else None

            def rel(x, b=b, p=p):
                w = x.world_from_segment
                lab = np.broadcast_to(sk.world_from_lab, w[:, b].shape)
                return np.einsum("fji,fjk->fik", lab if p is None else w[:, p], w[:, b])

            d = np.einsum("fji,fjk->fik", rel(truth), rel(m))
            out[:, b] = np.degrees(
                np.arccos(np.clip((np.trace(d, axis1=1, axis2=2) - 1) / 2, -1, 1))
            )
        return out

    geo = geodesic(meas)
    bone_part = [list(model.parts).index(b.name) for b in sk.bones]
    print(
        f"joint-angle error, simulated studio: {len(st.frames)} frames at {rate:g} Hz "
        f"(take {take_dir if args.take else 'recorded for this run'}); hinges {', '.join(sk.hinge_bones)}"
    )
    print(
        f"{'joint (bone)':14s} {'seq':4s} {'observed: RMS deg (a0 a1 a2)':>30s} {'rot rms/med':>11s} {'frames':>7s} "
        f"{'estimated: RMS deg':>24s} {'rot rms/med':>11s} {'frames':>7s}"
    )
    figures = {}
    for b, bone in enumerate(sk.bones):
        row = {}
        cells = []
        # Estimated: where the studio found every part, this bone's part is dropped for 26 frames
        # (0.1 s) in every 52 and posed by the whole-skeleton fit; the error over those frames.
        # (The studio's own losses come with most parts lost at once, hanging them from whatever
        # part is seen: no figure of the fit.)
        gap = m_found.all(axis=1) & ((np.arange(len(m_found)) // 26) % 2 == 1)
        dropped = m_found.copy()
        dropped[gap, bone_part[b]] = False
        est = sk.solve(m_rot, m_tr, dropped, rate)
        est_err = (est.angles_deg - truth.angles_deg + 180.0) % 360.0 - 180.0
        for label, sel in (
            ("observed", both[:, b] & ~meas.estimated[:, b]),
            ("estimated", gap & truth.valid[:, b] & est.estimated[:, b]),
        ):
            if label == "estimated":
                err_b, geo_b = est_err, geodesic(est)
            else:
                err_b, geo_b = err, geo
            if sel.any():
                rms = np.sqrt(np.mean(err_b[sel, b] ** 2, axis=0))
                rot = float(np.sqrt(np.mean(geo_b[sel, b] ** 2)))
                med = float(np.median(geo_b[sel, b]))
                cells.append(
                    (" ".join(f"{v:6.2f}" for v in rms), f"{rot:5.1f}/{med:4.2f}", int(sel.sum()))
                )
                row[label] = {
                    "rms_deg": rms.tolist(),
                    "rotation_rms_deg": rot,
                    "rotation_median_deg": med,
                    "frames": int(sel.sum()),
                }
            else:
                cells.append(("-", "-", 0))
        figures[bone.name] = row
        print(
            f"{bone.name:14s} {bone.sequence:4s} {cells[0][0]:>30s} {cells[0][1]:>11s} {cells[0][2]:7d} "
            f"{cells[1][0]:>24s} {cells[1][1]:>11s} {cells[1][2]:7d}"
        )
    jerr = np.linalg.norm(meas.joints_mm - truth.joints_mm, axis=2)
    ok = both & ~meas.estimated
    print(
        f"joint centres (observed bones): RMS {np.sqrt(np.mean(jerr[ok] ** 2)):.2f} mm, median "
        f"{np.median(jerr[ok]):.2f} mm, 99th percentile {np.quantile(jerr[ok], 0.99):.2f} mm over "
        f"{int(ok.sum())} bone-frames"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
