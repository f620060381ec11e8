"""Association of extracted blobs to the calibration frame's markers, by projecting the frame with
the current estimate of the camera and matching.

One-to-one assignment (Hungarian, ``scipy.optimize.linear_sum_assignment``) on pixel distance,
gated at ``gate_px``; a match is also dropped when another blob or marker lies almost as close
(ambiguity ratio), so extra blobs near a marker do not steal it. With a rough estimate (the
nominal camera can be tens of pixels off at the image edge, where the unmodelled distortion is
largest) each view's median displacement is removed first. Calibrate, re-associate with the
calibrated camera and a tight gate, calibrate again:
:func:`ptmocap.calib.pipeline.calibrate_from_blobs`.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .. import _core
from .observations import CalibrationFrameData, Observations
from .sweep import Blobs

__all__ = ["associate_view", "associate"]


def associate_view(camera: _core.Camera, blobs: Blobs, frame: CalibrationFrameData,
                   gate_px: float = 25.0, ambiguity_ratio: float = 0.6,
                   remove_median_shift: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Matches one view's blobs to frame markers. Returns (marker_ids (K,), blob_index (K,))."""
    cam = _core.Camera(camera.id, camera.intrinsics, camera.head)
    cam.set_angles(blobs.pan, blobs.tilt)
    pred, valid, _ = cam.project(np.ascontiguousarray(frame.points))
    w, h = cam.intrinsics.width, cam.intrinsics.height
    near = valid & (pred[:, 0] > -gate_px) & (pred[:, 1] > -gate_px) & \
        (pred[:, 0] < w + gate_px) & (pred[:, 1] < h + gate_px)
    mk = np.flatnonzero(near)
    if len(mk) == 0 or len(blobs.pixels) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    P = pred[mk]
    B = blobs.pixels
    shift = np.zeros(2)
    if remove_median_shift:
        # Coarse: nearest blob per marker within 3 gates; the median offset corrects the view.
        d0 = np.linalg.norm(P[:, None, :] - B[None, :, :], axis=2)
        j = d0.argmin(axis=1)
        ok = d0[np.arange(len(P)), j] < 3 * gate_px
        if ok.sum() >= 3:
            shift = np.median(B[j[ok]] - P[ok], axis=0)
    D = np.linalg.norm((P + shift)[:, None, :] - B[None, :, :], axis=2)
    big = 1e6
    cost = np.where(D <= gate_px, D, big)
    r, c = linear_sum_assignment(cost)
    keep = cost[r, c] < big
    r, c = r[keep], c[keep]
    ids, idx = [], []
    for ri, ci in zip(r, c):
        d = D[ri, ci]
        row = np.delete(D[ri], ci)
        col = np.delete(D[:, ci], ri)
        second = min(row.min() if len(row) else np.inf, col.min() if len(col) else np.inf)
        if d <= ambiguity_ratio * second:
            ids.append(frame.marker_ids[mk[ri]])
            idx.append(ci)
    return np.array(ids, dtype=np.int64), np.array(idx, dtype=np.int64)


def associate(camera: _core.Camera, views: list[Blobs], frame: CalibrationFrameData,
              gate_px: float = 25.0, ambiguity_ratio: float = 0.6,
              remove_median_shift: bool = True) -> Observations:
    """Associates every view of one camera; returns the labelled observations (with the frame's
    known positions filled in)."""
    parts = []
    for v in views:
        ids, idx = associate_view(camera, v, frame, gate_px, ambiguity_ratio, remove_median_shift)
        n = len(ids)
        pts = np.array([frame.position(int(i)) for i in ids]).reshape(-1, 3)
        parts.append(Observations([v.camera_id] * n, np.full(n, v.pan), np.full(n, v.tilt),
                                  np.full(n, v.timestamp_ns), ids, pts, v.pixels[idx]))
    return Observations.concatenate(parts)
