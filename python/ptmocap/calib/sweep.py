"""Planning a pan/tilt sweep that observes the calibration frame well, and driving the heads
through it.

Planning (with the *nominal* camera: the truth is unknown before calibration): candidate
orientations on a grid over the joint range that sees the frame; a candidate is usable when at
least ``min_visible`` markers project inside the image (with a margin for the nominal's error).
A greedy selection then maximises coverage: each pick adds the most (image cell x marker)
pairs and (pan, tilt) joint-range cells not covered yet, so the frame sweeps the whole image
(which determines distortion and the principal point) and the joints move over their range (which
separates the axes). See docs/calibration.md.

Driving: the hardware layer (Modbus heads) once it lands; for now the simulator,
:func:`simulate_blobs`, projects the frame through the studio's *true* cameras
(``cfg.true_cameras()``) with ``_core.Camera`` (not ``ptmocap.sim``), adds Gaussian centroid
noise and optional extra blobs, and returns unlabelled blobs per orientation as a marker
extractor would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _core
from .observations import CalibrationFrameData

__all__ = ["SweepPlan", "plan_sweep", "Blobs", "simulate_blobs", "write_plans", "read_plans",
           "write_blobs", "read_blobs"]


@dataclass
class SweepPlan:
    """Planned orientations of one camera.

    pan, tilt : (K,) float64 rad ; expected_visible : (K,) int (markers in image, nominal)
    """

    camera_id: str
    pan: np.ndarray
    tilt: np.ndarray
    expected_visible: np.ndarray

    def __len__(self) -> int:
        return len(self.pan)


def _visible(cam: _core.Camera, pan: float, tilt: float, points: np.ndarray,
             margin_px: float) -> tuple[np.ndarray, np.ndarray]:
    cam.set_angles(pan, tilt)
    px, valid, _ = cam.project(points)
    w, h = cam.intrinsics.width, cam.intrinsics.height
    ok = valid & (px[:, 0] >= margin_px) & (px[:, 1] >= margin_px) & \
        (px[:, 0] <= w - 1 - margin_px) & (px[:, 1] <= h - 1 - margin_px)
    return ok, px


def plan_sweep(nominal: _core.Camera, frame: CalibrationFrameData, num_orientations: int = 50,
               min_visible: int = 8, margin_px: float = 12.0, image_cells: int = 6,
               joint_cells: int = 6, grid_step_rad: float | None = None) -> SweepPlan:
    """Plans ``num_orientations`` (pan, tilt) orientations of ``nominal`` (a ``_core.Camera``)
    observing ``frame``; raises ValueError when the frame is not visible from enough of them."""
    if num_orientations < 1:
        raise ValueError(f"num_orientations must be >= 1, got {num_orientations}")
    head = nominal.head
    cam = _core.Camera(nominal.id, nominal.intrinsics, head)
    pts = np.ascontiguousarray(frame.points)
    fov = nominal.intrinsics.horizontal_fov_rad()
    step = grid_step_rad if grid_step_rad else fov / 8.0
    # The joint range that sees the frame: aims at every marker, widened by half the field of view.
    aims = []
    centre = pts.mean(axis=0)
    home = head.aim_at(centre)
    hint = (home.pan, home.tilt) if home.ok else (0.0, 0.0)
    for p in pts:
        a = head.aim_at(p, hint[0], hint[1])
        if a.ok:
            aims.append((a.pan, a.tilt))
    if not aims:
        raise ValueError(f"camera '{nominal.id}': no marker of the calibration frame can be put "
                         "on the optical axis within the joint limits")
    aims_a = np.array(aims)
    lo = aims_a.min(axis=0) - 0.5 * fov
    hi = aims_a.max(axis=0) + 0.5 * fov
    lo[0], hi[0] = max(lo[0], head.pan_limits.min), min(hi[0], head.pan_limits.max)
    lo[1], hi[1] = max(lo[1], head.tilt_limits.min), min(hi[1], head.tilt_limits.max)
    cands = []
    for pan in np.arange(lo[0], hi[0] + 1e-9, step):
        for tilt in np.arange(lo[1], hi[1] + 1e-9, step):
            ok, px = _visible(cam, float(pan), float(tilt), pts, margin_px)
            if ok.sum() >= min_visible:
                cands.append((float(pan), float(tilt), ok, px))
    if len(cands) < min(num_orientations, 6):
        raise ValueError(f"camera '{nominal.id}': only {len(cands)} orientations see at least "
                         f"{min_visible} markers of the frame; move the frame into view or "
                         "lower min_visible")
    w, h = nominal.intrinsics.width, nominal.intrinsics.height
    m = len(pts)
    img_cov = np.zeros((m, image_cells, image_cells), dtype=int)
    joint_cov = np.zeros((joint_cells, joint_cells), dtype=int)
    span = np.maximum(hi - lo, 1e-9)
    chosen: list[int] = []
    avail = list(range(len(cands)))
    for _ in range(min(num_orientations, len(cands))):
        best, best_score = -1, -math.inf
        for k in avail:
            pan, tilt, ok, px = cands[k]
            idx = np.flatnonzero(ok)
            cu = np.clip((px[idx, 0] / w * image_cells).astype(int), 0, image_cells - 1)
            cv = np.clip((px[idx, 1] / h * image_cells).astype(int), 0, image_cells - 1)
            img_gain = np.sum(1.0 / (1.0 + img_cov[idx, cv, cu]))
            ju = min(int((pan - lo[0]) / span[0] * joint_cells), joint_cells - 1)
            jv = min(int((tilt - lo[1]) / span[1] * joint_cells), joint_cells - 1)
            joint_gain = len(idx) / (1.0 + joint_cov[jv, ju])
            score = img_gain + 0.5 * joint_gain
            if score > best_score:
                best, best_score = k, score
        pan, tilt, ok, px = cands[best]
        idx = np.flatnonzero(ok)
        cu = np.clip((px[idx, 0] / w * image_cells).astype(int), 0, image_cells - 1)
        cv = np.clip((px[idx, 1] / h * image_cells).astype(int), 0, image_cells - 1)
        img_cov[idx, cv, cu] += 1
        ju = min(int((pan - lo[0]) / span[0] * joint_cells), joint_cells - 1)
        jv = min(int((tilt - lo[1]) / span[1] * joint_cells), joint_cells - 1)
        joint_cov[jv, ju] += 1
        chosen.append(best)
        avail.remove(best)
    return SweepPlan(nominal.id, np.array([cands[k][0] for k in chosen]),
                     np.array([cands[k][1] for k in chosen]),
                     np.array([int(cands[k][2].sum()) for k in chosen]))


@dataclass
class Blobs:
    """Unlabelled marker centroids of one camera at one orientation (what extraction returns)."""

    camera_id: str
    pan: float
    tilt: float
    timestamp_ns: int
    pixels: np.ndarray  # (K, 2) px, shuffled
    true_marker_ids: np.ndarray  # (K,) int, -1 for extra blobs; simulation ground truth only


def simulate_blobs(truth: _core.Camera, plan: SweepPlan, frame: CalibrationFrameData,
                   noise_px: float = 0.1, extra_blobs_per_view: float = 0.0,
                   frame_rate_hz: float = 262.0, settle_frames: int = 131,
                   seed: int = 0) -> list[Blobs]:
    """Drives the simulated head of ``truth`` (a ``_core.Camera`` built from
    ``cfg.true_cameras()``) through ``plan``: at each orientation the frame's markers are projected
    through the true camera, those inside the image get Gaussian noise (``noise_px`` per
    coordinate), ``extra_blobs_per_view`` (Poisson mean) spurious blobs are added anywhere in the
    image, and the blobs are shuffled. Timestamps advance by ``settle_frames`` frames per move."""
    rng = np.random.default_rng(seed)
    cam = _core.Camera(truth.id, truth.intrinsics, truth.head)
    pts = np.ascontiguousarray(frame.points)
    w, h = truth.intrinsics.width, truth.intrinsics.height
    out = []
    for k, (pan, tilt) in enumerate(zip(plan.pan, plan.tilt)):
        cam.set_angles(float(pan), float(tilt))
        px, valid, in_image = cam.project(pts)
        sel = np.flatnonzero(valid & in_image)
        pix = px[sel] + rng.normal(0.0, noise_px, (len(sel), 2))
        ids = frame.marker_ids[sel]
        n_extra = rng.poisson(extra_blobs_per_view) if extra_blobs_per_view > 0 else 0
        if n_extra:
            pix = np.vstack([pix, rng.uniform([0, 0], [w - 1, h - 1], (n_extra, 2))])
            ids = np.concatenate([ids, -np.ones(n_extra, dtype=np.int64)])
        order = rng.permutation(len(pix))
        ts = int(round(k * settle_frames / frame_rate_hz * 1e9))
        out.append(Blobs(truth.id, float(pan), float(tilt), ts, pix[order], ids[order]))
    return out


# ---- Files: sweep plan and blobs (CSV) -------------------------------------------------------

PLAN_COLUMNS = ["camera", "pan_rad", "tilt_rad", "expected_visible"]
BLOB_COLUMNS = ["camera", "pan_rad", "tilt_rad", "timestamp_ns", "x_px", "y_px"]


def write_plans(path: str, plans: list[SweepPlan]) -> None:
    """Sweep CSV: camera,pan_rad,tilt_rad,expected_visible (atomic)."""
    import csv

    from ..io.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(PLAN_COLUMNS)
            for p in plans:
                for pan, tilt, n in zip(p.pan, p.tilt, p.expected_visible):
                    w.writerow([p.camera_id, f"{pan:.12g}", f"{tilt:.12g}", int(n)])


def read_plans(path: str) -> list[SweepPlan]:
    import csv

    from ..errors import FileFormatError

    rows: dict[str, list[tuple[float, float, int]]] = {}
    with open(path, newline="", encoding="utf-8") as f:
        r = csv.DictReader(f)
        if r.fieldnames is None or any(c not in r.fieldnames for c in PLAN_COLUMNS[:3]):
            raise FileFormatError(path, f"header: need columns {PLAN_COLUMNS[:3]}")
        for i, rec in enumerate(r, start=2):
            try:
                rows.setdefault(rec["camera"], []).append(
                    (float(rec["pan_rad"]), float(rec["tilt_rad"]),
                     int(rec.get("expected_visible") or 0)))
            except (TypeError, ValueError):
                raise FileFormatError(path, f"row {i}: expected numbers in pan_rad, "
                                      "tilt_rad") from None
    return [SweepPlan(c, np.array([v[0] for v in vs]), np.array([v[1] for v in vs]),
                      np.array([v[2] for v in vs])) for c, vs in rows.items()]


def write_blobs(path: str, views: list[Blobs]) -> None:
    """Blob CSV: camera,pan_rad,tilt_rad,timestamp_ns,x_px,y_px (one row per blob; atomic)."""
    import csv

    from ..io.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(BLOB_COLUMNS)
            for v in views:
                for x, y in v.pixels:
                    w.writerow([v.camera_id, f"{v.pan:.12g}", f"{v.tilt:.12g}", v.timestamp_ns,
                                f"{x:.5f}", f"{y:.5f}"])


def read_blobs(path: str) -> list[Blobs]:
    """Views grouped by (camera, pan, tilt, timestamp) in file order."""
    import csv

    from ..errors import FileFormatError

    groups: dict[tuple, list[tuple[float, float]]] = {}
    with open(path, newline="", encoding="utf-8") as f:
        r = csv.DictReader(f)
        if r.fieldnames is None or any(c not in r.fieldnames for c in BLOB_COLUMNS):
            raise FileFormatError(path, f"header: need columns {BLOB_COLUMNS}")
        for i, rec in enumerate(r, start=2):
            try:
                key = (rec["camera"], float(rec["pan_rad"]), float(rec["tilt_rad"]),
                       int(rec["timestamp_ns"]))
                groups.setdefault(key, []).append((float(rec["x_px"]), float(rec["y_px"])))
            except (TypeError, ValueError):
                raise FileFormatError(path, f"row {i}: malformed number") from None
    return [Blobs(k[0], k[1], k[2], k[3], np.array(v).reshape(-1, 2),
                  -np.ones(len(v), dtype=np.int64)) for k, v in groups.items()]
