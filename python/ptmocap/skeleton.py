"""Skeletons and joint angles from a body model and labeled markers (docs/skeleton.md).

The engine is ``ptm::skeleton`` (``cpp/ptm/skeleton/skeleton.h``): a tree of bones over the body
model's parts rooted at the pelvis, segment frames fixed in the parts (origin at the proximal
joint centre, Y along the segment, Z lateral: the SARA hinge axis where a joint is 1-DOF), joint
angles of each segment relative to its parent in a documented rotation sequence (ISB Z-X-Y;
shoulders Y-X-Y), continuous from frame to frame, and a whole-skeleton least-squares pose for the
parts a frame misses (flagged estimated).

Offline use::

    motion = skeleton_from_markers(model, points, labels)   # points (F, M, 3) mm, NaN = missing
    motion.angles_deg       # (F, B, 3)
    motion.joints_mm        # (F, B, 3) joint centres, world frame
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from .errors import ConfigError
from .label import BodyModel
from .model_fit import kabsch_batch

__all__ = [
    "Skeleton",
    "SkeletonMotion",
    "part_poses",
    "fit_hinges",
    "skeleton_from_markers",
    "angle_names",
    "default_sequence",
    "HINGE_NAME",
    "motion_take",
]

# Knees and elbows are hinges (their SARA axis is the segment's Z) by the child bone's name; the
# SARA ratio does not tell them on the real takes (tools/bench/skeleton_hinges.py: knees and
# elbows 0.15-0.82, other joints 0.10-0.96), so it is reported, not thresholded.
HINGE_NAME = re.compile(
    r"shank|tibia|leg_?low|lowleg|forearm|lowerarm|lower_arm|ulna|radius", re.IGNORECASE
)
# Bone names whose joint follows the ISB shoulder sequence (Y-X-Y: plane of elevation,
# elevation, axial rotation; Wu et al. 2005).
_SHOULDER = re.compile(r"upper_?arm|humer|uarm", re.IGNORECASE)
_AXIS_NAMES = {"X": "adduction", "Y": "rotation", "Z": "flexion"}


def default_sequence(bone: str) -> str:
    """ISB rotation sequence of a bone by its name: ``YXY`` for an upper arm, else ``ZXY``."""
    return "YXY" if _SHOULDER.search(bone) else "ZXY"


def angle_names(bone: str, sequence: str, root: bool = False) -> list[str]:
    """The three angle names of a bone (OpenSim-like: ``lthigh_flexion``; the root's ``tilt``,
    ``list``, ``rotation`` for Z-X-Y)."""
    if root and sequence == "ZXY":
        names = ["tilt", "list", "rotation"]
    elif sequence == "YXY":
        names = ["elevation_plane", "elevation", "axial_rotation"]
    else:
        names = [_AXIS_NAMES[a] for a in sequence]
        if names[0] == names[2]:
            names[2] += "2"
    return [f"{bone}_{n}" for n in names]


@dataclass
class BoneInfo:
    name: str
    parent: Optional[str]
    kind: str  # root | ball | hinge
    sequence: str
    length_mm: float
    offset_mm: np.ndarray  # (3,) joint in the parent's segment frame (BVH OFFSET)
    end_mm: np.ndarray  # (3,) the part's marker centroid in the segment frame (a leaf's end site)


class Skeleton:
    """A built skeleton (``ptmocap._core.SkeletonData``) with its bones described."""

    def __init__(self, core: Any, model: BodyModel, hinges: Mapping[str, Any]) -> None:
        self.core = core
        self.model = model
        self.hinges = dict(hinges)  # child bone -> fitted SARA HingeAxis (hinge or not)
        self.hinge_bones: list[str] = [b.name for b in core.bones if b.kind == "hinge"]
        names = [b.name for b in core.bones]
        parts = list(model.parts.values())
        self.bones: list[BoneInfo] = []
        for b in core.bones:
            local = np.asarray(parts[b.part].local_mm)
            pfs = np.asarray(b.part_from_segment)
            end = pfs.T @ (local.mean(axis=0) - np.asarray(b.joint_in_part))
            self.bones.append(
                BoneInfo(
                    b.name,
                    names[b.parent] if b.parent >= 0 else None,
                    b.kind,
                    b.sequence,
                    float(b.length_mm),
                    np.asarray(b.offset_in_parent_segment),
                    end,
                )
            )
        self.world_from_lab = np.asarray(core.world_from_lab)

    @property
    def bone_names(self) -> list[str]:
        return [b.name for b in self.bones]

    @property
    def angle_names(self) -> list[str]:
        return [
            n
            for k, b in enumerate(self.bones)
            for n in angle_names(b.name, b.sequence, root=k == 0)
        ]

    @classmethod
    def build(
        cls,
        model: BodyModel,
        rotations: Optional[np.ndarray] = None,
        found: Optional[np.ndarray] = None,
        root: Optional[str] = None,
        sequences: Optional[Mapping[str, str]] = None,
        hinges: Optional[Sequence[str]] = None,
    ) -> Skeleton:
        """The skeleton of ``model``; with part ``rotations`` (F, P, 3, 3) and ``found`` (F, P) of a
        take, SARA axes fitted on every link, and the ``hinges`` (child bone names; default the
        names :data:`HINGE_NAME` matches) made hinges about them. ``sequences``: bone name ->
        rotation sequence (default by name, :func:`default_sequence`)."""
        from . import _core

        if root is not None and root not in model.parts:
            raise ConfigError(
                "--root", f"no part '{root}' in the body model (parts: {', '.join(model.parts)})"
            )
        data = model.to_core()
        try:
            plain = _core.build_skeleton(data, root or "")
        except ValueError as e:
            raise ConfigError("model", str(e), model.source) from None
        names = [b.name for b in plain.bones]
        seqs = {n: default_sequence(n) for n in names}
        for n, s in (sequences or {}).items():
            if n not in names:
                raise ConfigError(
                    "sequences", f"no bone '{n}' in the skeleton (bones: {', '.join(names)})"
                )
            seqs[n] = s
        chosen = [n for n in names[1:] if HINGE_NAME.search(n)] if hinges is None else list(hinges)
        for n in chosen:
            if n not in names[1:]:
                raise ConfigError(
                    "--hinge", f"no non-root bone '{n}' in the skeleton (bones: {', '.join(names)})"
                )
        axes: dict[str, Any] = {}
        if rotations is not None and found is not None:
            axes = fit_hinges(model, plain, rotations, found)
        used = [(n, axes[n]) for n in chosen if n in axes]
        try:
            core = _core.build_skeleton(data, root or "", used, 1.0, "ZXY", list(seqs.items()))
        except ValueError as e:
            raise ConfigError("sequences", str(e), model.source) from None
        sk = cls(core, model, axes)
        sk.hinge_bones = [n for n, _ in used]
        return sk

    def solve(
        self,
        rotations: np.ndarray,
        translations: np.ndarray,
        found: np.ndarray,
        rate_hz: float = 100.0,
    ) -> SkeletonMotion:
        """Joint angles of every frame (see :class:`SkeletonMotion`); frames in order, continuity
        carried from each to the next."""
        from . import _core

        solver = _core.SkeletonSolver(self.core)
        out = solver.solve_batch(
            np.ascontiguousarray(rotations, dtype=np.float64),
            np.ascontiguousarray(translations, dtype=np.float64),
            np.ascontiguousarray(found, dtype=bool),
        )
        return SkeletonMotion(
            self,
            rate_hz,
            out["valid"],
            out["estimated"],
            out["gimbal"],
            np.degrees(out["angles_rad"]),
            out["joints_mm"],
            out["world_from_segment"],
        )


@dataclass
class SkeletonMotion:
    """Per frame F and bone B: ``valid``, ``estimated`` (posed by the missing-part fit),
    ``gimbal`` (F, B) bool; ``angles_deg`` (F, B, 3) in each bone's sequence (relative to the
    parent's segment; the root's to the lab frame L); ``joints_mm`` (F, B, 3) the joint centres
    chained with fixed bone lengths, world frame; ``world_from_segment`` (F, B, 3, 3). NaN where
    not valid."""

    skeleton: Skeleton
    rate_hz: float
    valid: np.ndarray
    estimated: np.ndarray
    gimbal: np.ndarray
    angles_deg: np.ndarray
    joints_mm: np.ndarray
    world_from_segment: np.ndarray
    report: dict = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return int(self.valid.shape[0])


def part_poses(
    model: BodyModel, points: np.ndarray, labels: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """world_from_part of every model part in every frame by a rigid fit (Kabsch) of its visible
    markers (>= 3). ``points`` (F, M, 3) mm with NaN, ``labels`` its M names (matched with or
    without a subject prefix). Returns rotations (F, P, 3, 3), translations (F, P, 3) (NaN where
    not found) and found (F, P)."""
    from .io.virtual import name_index

    index = name_index(list(labels))
    missing = [m for m in model.marker_names if m not in index]
    if missing:
        shown = ", ".join(missing[:6]) + (" ..." if len(missing) > 6 else "")
        raise ConfigError(
            "model",
            f"marker(s) {shown} of the body model not in the take (label it first: ptmocap label)",
            model.source,
        )
    pts = np.asarray(points, dtype=np.float64)
    f = pts.shape[0]
    parts = list(model.parts.values())
    rot = np.full((f, len(parts), 3, 3), np.nan)
    tr = np.full((f, len(parts), 3), np.nan)
    for p, part in enumerate(parts):
        sub = pts[:, [index[m] for m in part.markers]]
        vis = np.all(np.isfinite(sub), axis=2)
        ok = vis.sum(axis=1) >= 3
        if not ok.any():
            continue
        local = np.asarray(part.local_mm)
        for mask in np.unique(vis[ok], axis=0):
            rows = np.flatnonzero(ok & np.all(vis == mask, axis=1))
            r, t, _ = kabsch_batch(local[mask], sub[rows][:, mask])
            rot[rows, p] = r
            tr[rows, p] = t
    found = np.isfinite(tr[:, :, 0])
    return rot, tr, found


def fit_hinges(
    model: BodyModel, plain: Any, rotations: np.ndarray, found: np.ndarray
) -> dict[str, Any]:
    """SARA axis of every link of the tree ``plain`` (``_core.SkeletonData``) over the frames where
    both parts are found: child bone name -> ``_core.HingeAxis`` (with its ratio; frames with
    fewer than 20 such frames are left out)."""
    from . import _core

    names = list(model.parts)
    parent_of = {
        b.name: (plain.bones[b.parent].name if b.parent >= 0 else None) for b in plain.bones
    }
    out: dict[str, Any] = {}
    for lk in model.links:
        if not lk.joints:
            continue
        a, b = names.index(lk.part_a), names.index(lk.part_b)
        if parent_of.get(lk.part_b) == lk.part_a:
            child = lk.part_b
        elif parent_of.get(lk.part_a) == lk.part_b:
            child = lk.part_a
        else:
            continue
        both = found[:, a] & found[:, b]
        h = _core.fit_hinge_axis(
            np.ascontiguousarray(rotations[both, a]), np.ascontiguousarray(rotations[both, b])
        )
        if h is not None:
            out[child] = h
    return out


def skeleton_from_markers(
    model: BodyModel,
    points: np.ndarray,
    labels: Sequence[str],
    rate_hz: float = 100.0,
    root: Optional[str] = None,
    sequences: Optional[Mapping[str, str]] = None,
    hinges: Optional[Sequence[str]] = None,
) -> SkeletonMotion:
    """Part poses, hinge axes (SARA over the take), skeleton and joint angles of a labeled take."""
    rot, tr, found = part_poses(model, points, labels)
    sk = Skeleton.build(model, rot, found, root=root, sequences=sequences, hinges=hinges)
    motion = sk.solve(rot, tr, found, rate_hz)
    motion.report = {
        "hinges": {
            n: {"ratio": float(h.ratio), "frames": int(h.frames), "hinge": n in sk.hinge_bones}
            for n, h in sk.hinges.items()
        },
        "frames": motion.num_frames,
        "valid": {b: int(motion.valid[:, k].sum()) for k, b in enumerate(sk.bone_names)},
        "estimated": {b: int(motion.estimated[:, k].sum()) for k, b in enumerate(sk.bone_names)},
    }
    return motion


def motion_take(motion: SkeletonMotion, take: Any) -> Any:
    """``take`` (its markers) with the skeleton's outputs added as C3D writes them, as Vicon does:
    ``<bone>Angles`` points (the bone's joint angles in degrees, x y z = q0 q1 q2 of its sequence;
    listed in ``metadata["point_groups"]["ANGLES"]``, POINT:ANGLES) and ``<bone>JC`` points (its
    joint centre, mm, world frame). Estimated bones carry the estimated flag (C3D residual 0);
    frames without a pose are missing. Both are virtual (``ptmocap.io.virtual``)."""
    from .io.take import FLAG_ESTIMATED, Take

    sk = motion.skeleton
    if motion.num_frames != take.num_frames:
        raise ValueError(f"motion has {motion.num_frames} frames, the take {take.num_frames}")
    names = sk.bone_names
    angles = [f"{n}Angles" for n in names]
    centres = [f"{n}JC" for n in names]
    clash = [n for n in angles + centres if n in take.labels]
    if clash:
        raise ConfigError("take", f"the take already has point(s) named {', '.join(clash[:3])}")
    new = np.concatenate([motion.angles_deg, motion.joints_mm], axis=1)
    valid = np.concatenate([motion.valid, motion.valid], axis=1)
    new[~valid] = np.nan
    est = np.concatenate([motion.estimated, motion.estimated], axis=1) & valid
    f, m = take.points.shape[:2]
    k = new.shape[1]
    flags = np.zeros((f, m + k), dtype=np.uint8)
    if take.flags is not None:
        flags[:, :m] = take.flags
    flags[:, m:] = np.where(est, FLAG_ESTIMATED, 0)
    residuals = None
    if take.residuals is not None:
        residuals = np.concatenate([take.residuals, np.where(est, 0.0, np.nan)], axis=1)
    masks = None
    if take.camera_masks is not None:
        masks = np.concatenate([take.camera_masks, np.zeros((f, k), dtype=np.uint8)], axis=1)
    meta = dict(take.metadata)
    desc = list(meta.get("descriptions") or [])
    if len(desc) == m:
        seqs = [b.sequence for b in sk.bones]
        meta["descriptions"] = (
            desc + [f"joint angles, deg, {s}" for s in seqs] + ["joint centre"] * len(names)
        )
    meta["virtual"] = list(meta.get("virtual", [])) + angles + centres
    groups = dict(meta.get("point_groups") or {})
    groups["ANGLES"] = list(groups.get("ANGLES", [])) + angles
    meta["point_groups"] = groups
    return Take(
        np.concatenate([take.points, new], axis=1),
        list(take.labels) + angles + centres,
        take.rate,
        take.first_frame,
        residuals=residuals,
        flags=flags,
        metadata=meta,
        camera_masks=masks,
    )
