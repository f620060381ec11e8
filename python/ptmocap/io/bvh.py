"""Biovision BVH export of a :class:`ptmocap.skeleton.SkeletonMotion` (docs/skeleton.md).

One BVH joint per bone, named after its part; the hierarchy is the skeleton's tree. Frame:
the skeleton's lab frame L (Y up, as BVH readers expect), millimetres. OFFSET: the bone's joint
in its parent's segment frame (fixed per subject); channels: the root ``Xposition Yposition
Zposition Zrotation Xrotation Yrotation``, every other joint ``Zrotation Xrotation Yrotation``,
i.e. parent_from_joint = Rz Rx Ry (intrinsic, degrees) of the segment frames, unwrapped from
frame to frame. The joint positions a reader computes from the file are the skeleton's
``joints_mm`` (to the printed precision, 1e-4 mm). A leaf's End Site is its part's marker
centroid. A bone without a pose in a frame (its part and all neighbours lost) holds its nearest
posed frame's rotation (BVH has no missing value); the count is returned.
"""

from __future__ import annotations

import os
import re
from typing import Any

import numpy as np

from .atomic import check_output_folder

__all__ = ["write_bvh", "bvh_channels", "bvh_order"]


def _fill(valid: np.ndarray) -> np.ndarray:
    """Per frame, the index of the nearest valid frame before it (else after it); -1 if none."""
    f = len(valid)
    idx = np.where(valid, np.arange(f), -1)
    fwd = np.maximum.accumulate(idx)
    back = np.where(valid, np.arange(f), f)
    back = np.minimum.accumulate(back[::-1])[::-1]
    out = np.where(fwd >= 0, fwd, np.where(back < f, back, -1))
    return out


def bvh_order(skeleton: Any) -> list[int]:
    """Bone indices in the file's (depth-first) order."""
    children: dict[str, list[int]] = {b.name: [] for b in skeleton.bones}
    for k, b in enumerate(skeleton.bones):
        if b.parent is not None:
            children[b.parent].append(k)
    out: list[int] = []

    def visit(k: int) -> None:
        out.append(k)
        for c in children[skeleton.bones[k].name]:
            visit(c)

    visit(0)
    return out


def bvh_channels(motion: Any) -> tuple[np.ndarray, int]:
    """The MOTION values (F, 6 + 3 (B - 1)) in file order (:func:`bvh_order`), and the number
    of bone-frames held from a neighbouring frame."""
    from scipy.spatial.transform import Rotation

    sk = motion.skeleton
    L = sk.world_from_lab
    F, B = motion.valid.shape
    seg = motion.world_from_segment
    cols = []
    held = 0
    for b in bvh_order(sk):
        bone = sk.bones[b]
        valid = motion.valid[:, b]
        src = _fill(valid)
        held += int((~valid & (src >= 0)).sum())
        local = np.tile(np.eye(3), (F, 1, 1))
        ok = src >= 0
        if bone.parent is None:
            pos = np.zeros((F, 3))
            pos[ok] = motion.joints_mm[src[ok], 0] @ L
            local[ok] = np.einsum("ji,fjk->fik", L, seg[src[ok], 0])
            cols.append(pos)
        else:
            p = sk.bone_names.index(bone.parent)
            local[ok] = np.einsum("fji,fjk->fik", seg[src[ok], p], seg[src[ok], b])
        euler = Rotation.from_matrix(local).as_euler("ZXY")  # intrinsic: Rz(a) Rx(b) Ry(c)
        cols.append(np.degrees(np.unwrap(euler, axis=0)))
    return np.concatenate(cols, axis=1), held


def write_bvh(path: str | os.PathLike[str], motion: Any) -> int:
    """Writes ``motion`` as BVH (atomically); returns the number of held bone-frames."""
    from .atomic import atomic_path

    sk = motion.skeleton
    check_output_folder(path)
    children: dict[str, list[int]] = {b.name: [] for b in sk.bones}
    for k, b in enumerate(sk.bones):
        if b.parent is not None:
            children[b.parent].append(k)
    lines = ["HIERARCHY"]

    def emit(k: int, depth: int) -> None:
        b = sk.bones[k]
        pad = "  " * depth
        off = np.zeros(3) if b.parent is None else b.offset_mm
        name = re.sub(r"\s+", "_", b.name.strip()) or f"bone{k}"
        lines.append(f"{pad}{'ROOT' if b.parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        if b.parent is None:
            lines.append(
                f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            )
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        for c in children[b.name]:
            emit(c, depth + 1)
        if not children[b.name]:
            e = b.end_mm
            lines.extend(
                [
                    f"{pad}  End Site",
                    f"{pad}  {{",
                    f"{pad}    OFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}",
                    f"{pad}  }}",
                ]
            )
        lines.append(f"{pad}}}")

    emit(0, 0)
    values, held = bvh_channels(motion)
    lines += ["MOTION", f"Frames: {motion.num_frames}", f"Frame Time: {1.0 / motion.rate_hz:.8f}"]
    lines += [" ".join(f"{v:.4f}" for v in row) for row in values]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="ascii")
    return held
