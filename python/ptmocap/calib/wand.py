"""Wand calibration of fixed cameras (issue 27) and the bump check.

The everyday calibration of an optical studio: a wand of 3 or 5 collinear markers at known
spacings is waved through the volume, then an L-frame of 3-4 markers is laid on the floor.
The C++ solver (``ptmocap._core.calibrate_wand``, ``cpp/ptm/calib/wand_calibration.h``) detects
nothing itself: this module finds the wand in each camera's centroids (:func:`find_sightings`),
runs the solver, puts the result in the floor frame's world (:func:`set_world_from_floor`),
grades it (:func:`format_wand_report`), saves / loads it (JSON, :func:`save_wand_calibration`)
and compares a new short wave with it (:func:`check_bump`). docs/calibration.md, "Wand".

Centroids come in the project's centroid file (:mod:`ptmocap.reconstruct`); the heads must stay
at one orientation during the wave (a pan-tilt head is a fixed camera at that orientation).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np

from .. import _core
from ..errors import FileFormatError
from ..io.atomic import atomic_path
from .pipeline import CalibrationError

__all__ = [
    "DEFAULT_FLOOR_FRAME_MM",
    "DEFAULT_WAND_MM",
    "PanTiltWandCalibration",
    "Sightings",
    "WandCalibration",
    "calibrate_wand",
    "calibrate_wand_pan_tilt",
    "check_bump",
    "find_sightings",
    "floor_centroids",
    "format_bump_report",
    "format_wand_report",
    "initial_cameras",
    "load_wand_calibration",
    "parse_floor_frame",
    "parse_wand",
    "pool_sightings",
    "save_wand_calibration",
    "set_world_from_floor",
    "set_world_from_floor_heads",
    "write_pan_tilt_config",
]

# Five markers with unequal gaps (cross-ratios 1.14 and 1.64: the ends are told apart), 500 mm.
DEFAULT_WAND_MM = (0.0, 60.0, 200.0, 300.0, 500.0)
# L-frame: corner at the origin, the x arm 1000 mm with a middle marker, the y arm 800 mm. The
# world's tilt error is about (floor-marker error) / (arm length): ~0.1 mm / 1 m here.
DEFAULT_FLOOR_FRAME_MM = ((0.0, 0.0, 0.0), (500.0, 0.0, 0.0), (1000.0, 0.0, 0.0), (0.0, 800.0, 0.0))

FORMAT_NAME = "ptmocap-wand-calibration"
FORMAT_VERSION = 1


def parse_wand(text: str | Sequence[float]) -> _core.WandModel:
    """A wand from ``"0,60,200,300,500"`` (mm) or a sequence; ValueError names the problem."""
    if isinstance(text, str):
        try:
            vals = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise ValueError(
                f"--wand: expected comma-separated offsets in mm, got {text!r}"
            ) from None
    else:
        vals = [float(v) for v in text]
    try:
        return _core.WandModel(vals)
    except ValueError as e:
        raise ValueError(f"--wand {','.join(f'{v:g}' for v in vals)}: {e}") from None


def parse_floor_frame(text: str | Sequence[Sequence[float]]) -> np.ndarray:
    """Floor-frame markers (3 or 4, world mm) from ``"x,y,z;x,y,z;..."`` or rows."""
    try:
        rows = (
            [[float(v) for v in r.split(",")] for r in text.split(";") if r.strip()]
            if isinstance(text, str)
            else [[float(v) for v in r] for r in text]
        )
    except ValueError:
        raise ValueError(f"--floor-frame: expected 'x,y,z;x,y,z;...' in mm, got {text!r}") from None
    a = np.asarray(rows, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or not 3 <= len(a) <= 4:
        raise ValueError(
            f"--floor-frame: need 3 or 4 markers of 3 coordinates, got shape {a.shape}"
        )
    return a


@dataclass
class Sightings:
    """Wand sightings: frame index (N,), camera index (N,), pixels (N, K, 2) in wand order."""

    camera_ids: list[str]
    frames: np.ndarray
    cameras: np.ndarray
    pixels: np.ndarray
    frames_seen: int = 0  # wave frames looked at
    rejected: dict[str, int] = field(default_factory=dict)  # camera -> views with no wand read
    pan_tilt: np.ndarray | None = None  # (N, 2) rad: the head's angles (NaN when not given)

    def __len__(self) -> int:
        return len(self.frames)

    def flat_pixels(self) -> np.ndarray:
        return np.ascontiguousarray(self.pixels.reshape(-1, 2))

    def per_camera(self) -> dict[str, int]:
        return {cid: int(np.sum(self.cameras == i)) for i, cid in enumerate(self.camera_ids)}


def find_sightings(
    frames: Sequence,
    camera_ids: Sequence[str],
    wand: _core.WandModel,
    max_line_distance_px: float = 1.5,
    max_ratio_error: float = 0.04,
) -> Sightings:
    """Finds the wand in every camera's centroids of every frame.

    Parameters
    ----------
    frames : sequence of :class:`ptmocap.reconstruct.CentroidFrame`
    camera_ids : the cameras to calibrate, in order (others in the frames are ignored)
    """
    index = {c: i for i, c in enumerate(camera_ids)}
    K = wand.num_markers
    fr, cam, px, ang = [], [], [], []
    rejected = {c: 0 for c in camera_ids}
    for f in frames:
        for ob in f.cameras:
            i = index.get(ob.camera)
            c = np.asarray(ob.centroids, dtype=np.float64).reshape(-1, 2)
            if i is None or len(c) < K:
                continue
            w = _core.detect_wand(c, wand, max_line_distance_px, max_ratio_error)
            if w is None:
                rejected[ob.camera] += 1
                continue
            fr.append(f.frame)
            cam.append(i)
            px.append(w)
            ang.append(
                (
                    np.nan if ob.pan_rad is None else ob.pan_rad,
                    np.nan if ob.tilt_rad is None else ob.tilt_rad,
                )
            )
    return Sightings(
        list(camera_ids),
        np.asarray(fr, dtype=np.int64),
        np.asarray(cam, dtype=np.int64),
        np.asarray(px, dtype=np.float64).reshape(-1, K, 2),
        len(frames),
        rejected,
        np.asarray(ang, dtype=np.float64).reshape(-1, 2),
    )


@dataclass
class WandCalibration:
    """A wand calibration: the cameras in the world and how well the data fitted."""

    summary: _core.WandCalibrationSummary
    cameras: list[_core.FixedCamera]  # in the world (after the floor frame) or the calib frame
    wand: _core.WandModel
    sightings: Sightings
    floor: _core.FloorAlignment | None = None
    floor_points_mm: np.ndarray | None = None

    @property
    def camera_ids(self) -> list[str]:
        return [c.id for c in self.cameras]

    def suspects(self) -> list[str]:
        return [q.id for q in self.summary.quality if q.suspect]


def calibrate_wand(
    initial: Sequence[_core.FixedCamera],
    wand: _core.WandModel,
    sightings: Sightings,
    options: _core.WandCalibrationOptions | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> WandCalibration:
    """Runs the solver; CalibrationError (one line, the solver's reason) when it fails."""
    if len(sightings) == 0:
        raise CalibrationError(
            "wand calibration: the wand was not found in any camera's "
            "centroids (wrong --wand spacing, or not in view?)"
        )
    s = _solved(
        _core.calibrate_wand(
            list(initial),
            wand,
            sightings.frames,
            sightings.cameras,
            sightings.flat_pixels(),
            options or _core.WandCalibrationOptions(),
            progress,
        )
    )
    return WandCalibration(s, list(s.cameras), wand, sightings)


_Summary = TypeVar("_Summary", _core.WandCalibrationSummary, _core.PanTiltWandSummary)


def _solved(s: _Summary) -> _Summary:
    """The summary of a solve that succeeded; CalibrationError (one line, the solver's reason)
    otherwise."""
    if s.status != _core.CalibStatus.SUCCESS:
        raise CalibrationError(f"wand calibration: {s.status.name}: {s.message}")
    return s


def _align_floor(
    cameras: Sequence[_core.FixedCamera],
    centroids: Sequence[np.ndarray],
    floor_model_mm: np.ndarray,
    max_px: float,
    max_rms_mm: float,
) -> tuple[_core.FloorAlignment, np.ndarray]:
    """The floor frame triangulated with ``cameras`` and fitted to its model: the alignment and
    the triangulated markers (P, 3) mm; CalibrationError when it does not fit."""
    pts = _core.triangulate_static_markers(
        list(cameras), [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in centroids], max_px
    )
    a = _core.align_floor_frame(np.asarray(floor_model_mm, dtype=np.float64), pts, max_rms_mm)
    if not a.ok:
        raise CalibrationError(a.message)
    return a, pts


def set_world_from_floor(
    cal: WandCalibration,
    centroids: Sequence[np.ndarray],
    floor_model_mm: np.ndarray,
    max_px: float = 2.0,
    max_rms_mm: float = 5.0,
) -> None:
    """Triangulates the floor frame from one view per camera (``centroids[i]`` (P_i, 2) of
    camera i, unordered) and moves the cameras into its world: origin at the corner, x along
    the first arm, z up."""
    a, pts = _align_floor(cal.cameras, centroids, floor_model_mm, max_px, max_rms_mm)
    cal.cameras = _core.apply_world_frame(a.rotation, a.translation, cal.cameras)
    cal.floor = a
    cal.floor_points_mm = pts


@dataclass
class PanTiltWandCalibration:
    """A wand calibration of pan-tilt units moving during the wave: intrinsics and DH heads."""

    summary: _core.PanTiltWandSummary
    cameras: list[_core.Camera]
    wand: _core.WandModel
    sightings: Sightings
    floor: _core.FloorAlignment | None = None


def calibrate_wand_pan_tilt(
    initial: Sequence[_core.Camera],
    wand: _core.WandModel,
    sightings: Sightings,
    options: _core.WandCalibrationOptions | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> PanTiltWandCalibration:
    """Heads and intrinsics from a wave the heads followed; every sighting needs its encoder
    angles (``CameraObservation.pan_rad`` / ``tilt_rad``). ``initial``: the configured heads."""
    if len(sightings) == 0:
        raise CalibrationError("wand calibration: the wand was not found in any camera's centroids")
    pt = sightings.pan_tilt
    if pt is None or not np.all(np.isfinite(pt)):
        bad = 0 if pt is None else int(np.sum(~np.all(np.isfinite(pt), axis=1)))
        raise CalibrationError(
            f"wand calibration of pan-tilt heads: {bad or len(sightings)} sightings have no "
            "head angles (give pan_rad / tilt_rad or encoder samples in the centroid file)"
        )
    s = _solved(
        _core.calibrate_wand_pan_tilt(
            list(initial),
            wand,
            sightings.frames,
            sightings.cameras,
            sightings.flat_pixels(),
            np.ascontiguousarray(pt[:, 0]),
            np.ascontiguousarray(pt[:, 1]),
            options or _core.WandCalibrationOptions(),
            progress,
        )
    )
    return PanTiltWandCalibration(s, list(s.cameras), wand, sightings)


def set_world_from_floor_heads(
    cal: PanTiltWandCalibration,
    centroids: Sequence[np.ndarray],
    angles: np.ndarray,
    floor_model_mm: np.ndarray,
    max_px: float = 2.0,
    max_rms_mm: float = 5.0,
) -> None:
    """As :func:`set_world_from_floor` for pan-tilt units: ``angles`` (C, 2) rad are the heads'
    angles while the L-frame was filmed."""
    fixed = []
    for cam, (p, t) in zip(cal.cameras, np.asarray(angles, dtype=np.float64).reshape(-1, 2)):
        R, tr = cam.head.cam_from_world(float(p), float(t))
        fixed.append(_core.FixedCamera(cam.id, cam.intrinsics, np.asarray(R), np.asarray(tr)))
    a, _ = _align_floor(fixed, centroids, floor_model_mm, max_px, max_rms_mm)
    cal.cameras = _core.apply_world_frame_heads(a.rotation, a.translation, cal.cameras)
    cal.floor = a


def pool_sightings(waves: Sequence[Sightings]) -> Sightings:
    """Several waves as one (frame indices offset so that waves never share a wand pose), e.g.
    a wave with the heads at home and one with the heads following the wand."""
    if not waves:
        raise CalibrationError("wand calibration: no wave given")
    ids = waves[0].camera_ids
    for w in waves[1:]:
        if w.camera_ids != ids:
            raise CalibrationError(
                f"wand calibration: the waves' cameras differ ({ids} vs {w.camera_ids})"
            )
    offset, fr = 0, []
    for w in waves:
        fr.append(w.frames + offset)
        offset += int(w.frames.max()) + 1 if len(w.frames) else 0
    K = waves[0].pixels.shape[1]
    pt = [w.pan_tilt if w.pan_tilt is not None else np.full((len(w), 2), np.nan) for w in waves]
    return Sightings(
        ids,
        np.concatenate(fr),
        np.concatenate([w.cameras for w in waves]),
        np.concatenate([w.pixels for w in waves]).reshape(-1, K, 2),
        sum(w.frames_seen for w in waves),
        {},
        np.concatenate(pt),
    )


def write_pan_tilt_config(cfg, cal: PanTiltWandCalibration, path: str | os.PathLike) -> Path:
    """The studio YAML ``cfg`` with the calibrated cameras' intrinsics and heads (atomic)."""
    import copy

    from ..config import HeadConfig, IntrinsicsConfig, save_studio_config

    out = copy.deepcopy(cfg)
    for cam in cal.cameras:
        c = out.camera(cam.id)
        c.intrinsics = IntrinsicsConfig.from_core(cam.intrinsics)
        limits = (c.head.pan_limits_deg, c.head.tilt_limits_deg)
        c.head = HeadConfig.from_core(cam.head)
        c.head.pan_limits_deg, c.head.tilt_limits_deg = limits
    save_studio_config(out, path)
    return Path(path)


def floor_centroids(
    frames: Sequence, camera_ids: Sequence[str], match_px: float = 1.0
) -> list[np.ndarray]:
    """Per camera, the L-frame's centroids averaged over the frames of a still capture (blobs
    matched to the first frame's within ``match_px``; frames that do not match are skipped)."""
    per: dict[str, list[np.ndarray]] = {c: [] for c in camera_ids}
    for f in frames:
        for ob in f.cameras:
            if ob.camera in per:
                per[ob.camera].append(np.asarray(ob.centroids, dtype=np.float64).reshape(-1, 2))
    out = []
    for cid in camera_ids:
        views = per[cid]
        if not views or not len(views[0]):
            out.append(np.zeros((0, 2)))
            continue
        ref = views[0]
        acc = [ref]
        for xy in views[1:]:
            if len(xy) != len(ref):
                continue
            d = np.linalg.norm(xy[None, :, :] - ref[:, None, :], axis=2)
            j = d.argmin(axis=1)
            if np.all(d[np.arange(len(ref)), j] < match_px):
                acc.append(xy[j])
        out.append(np.mean(acc, axis=0))
    return out


def initial_cameras(
    ids: Sequence[str], intrinsics: Sequence[_core.Intrinsics]
) -> list[_core.FixedCamera]:
    """Fixed cameras with the given (nominal) intrinsics; their poses come from the wand."""
    return [_core.FixedCamera(i, k) for i, k in zip(ids, intrinsics)]


# ---- Files -----------------------------------------------------------------------------------


def _rotvec(R: np.ndarray) -> list[float]:
    """Angle-axis vector of a rotation matrix, through the quaternion (Shepperd's method: stable
    at every angle, including near 180 deg where the axis sign matters)."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    i = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if i == 0:
        w = math.sqrt(1.0 + tr) / 2.0
        q = np.array(
            [
                w,
                (R[2, 1] - R[1, 2]) / (4 * w),
                (R[0, 2] - R[2, 0]) / (4 * w),
                (R[1, 0] - R[0, 1]) / (4 * w),
            ]
        )
    else:
        a = i - 1
        b, c = (a + 1) % 3, (a + 2) % 3
        r = math.sqrt(max(0.0, 1.0 + R[a, a] - R[b, b] - R[c, c]))
        v = np.zeros(3)
        v[a] = r / 2.0
        v[b] = (R[b, a] + R[a, b]) / (2 * r)
        v[c] = (R[c, a] + R[a, c]) / (2 * r)
        q = np.array([(R[c, b] - R[b, c]) / (2 * r), *v])
    if q[0] < 0:
        q = -q
    n = float(np.linalg.norm(q[1:]))
    if n < 1e-15:
        return [0.0, 0.0, 0.0]
    ang = 2.0 * math.atan2(n, q[0])
    return [float(x) for x in q[1:] / n * ang]


def _rotmat(rotvec: Sequence[float] | np.ndarray) -> np.ndarray:
    v = np.asarray(rotvec, dtype=np.float64)
    ang = float(np.linalg.norm(v))
    if ang < 1e-15:
        return np.eye(3)
    k = v / ang
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * (K @ K)


def save_wand_calibration(cal: WandCalibration, path: str | os.PathLike) -> Path:
    """Writes the calibration as JSON (temporary file + rename)."""
    s = cal.summary
    doc = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "wand_mm": list(cal.wand.offsets_mm),
        "world": "floor frame" if cal.floor is not None else "reference camera",
        "rms_px": s.rms_px,
        "length_error_mean_mm": s.length_error_mean_mm,
        "length_error_p95_mm": s.length_error_p95_mm,
    }
    cams: list[dict] = []
    doc["cameras"] = cams
    for c, q in zip(cal.cameras, s.quality):
        k = c.intrinsics
        cams.append(
            {
                "id": c.id,
                "intrinsics": {
                    "alpha": k.alpha,
                    "cx": k.cx,
                    "cy": k.cy,
                    "k1": k.k1,
                    "k2": k.k2,
                    "p1": k.p1,
                    "p2": k.p2,
                    "width": k.width,
                    "height": k.height,
                },
                "cam_from_world": {
                    "rotation_vector": _rotvec(c.rotation),
                    "translation_mm": [float(v) for v in c.translation],
                },
                "rms_px": q.rms_px,
                "p95_px": q.p95_px,
                "sightings": q.num_sightings,
            }
        )
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return Path(path)


def load_wand_calibration(
    path: str | os.PathLike,
) -> tuple[list[_core.FixedCamera], _core.WandModel]:
    """Reads a file written by :func:`save_wand_calibration`; FileFormatError names the field."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise FileFormatError(p, f"not JSON (line {e.lineno}: {e.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
        raise FileFormatError(p, f"not a wand calibration (format must be '{FORMAT_NAME}')")
    cams = []
    try:
        wand = parse_wand(doc["wand_mm"])
        for i, c in enumerate(doc["cameras"]):
            where = f"cameras[{i}]"
            try:
                k = c["intrinsics"]
                intr = _core.Intrinsics()
                for name in ("alpha", "cx", "cy", "k1", "k2", "p1", "p2"):
                    setattr(intr, name, float(k[name]))
                intr.width, intr.height = int(k["width"]), int(k["height"])
                pose = c["cam_from_world"]
                R = _rotmat([float(v) for v in pose["rotation_vector"]])
                t = np.asarray([float(v) for v in pose["translation_mm"]], dtype=np.float64)
                if t.shape != (3,) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(R)):
                    raise ValueError("cam_from_world must be finite 3-vectors")
                cams.append(_core.FixedCamera(str(c["id"]), intr, R, t))
            except KeyError as e:
                raise FileFormatError(p, f"{where}: missing {e.args[0]!r}") from None
            except (TypeError, ValueError) as e:
                raise FileFormatError(p, f"{where}: {e}") from None
    except KeyError as e:
        raise FileFormatError(p, f"missing {e.args[0]!r}") from None
    except ValueError as e:
        if isinstance(e, FileFormatError):
            raise
        raise FileFormatError(p, str(e)) from None
    if len(cams) < 2:
        raise FileFormatError(p, f"needs at least 2 cameras, has {len(cams)}")
    return cams, wand


# ---- Reports ---------------------------------------------------------------------------------


def format_wand_report(cal: WandCalibration, noise_floor_px: dict[str, float] | None = None) -> str:
    """Per-camera image error and spread, wand length error (mean, p95), suspects."""
    s = cal.summary
    lines = ["Wand calibration", "================", ""]
    lines.append(
        f"wand {cal.wand.num_markers} markers, {cal.wand.length_mm:.1f} mm; "
        f"{len(cal.sightings)} sightings in {s.num_frames} frames "
        f"(of {cal.sightings.frames_seen} looked at); reference camera "
        f"{cal.cameras[s.reference_camera].id}"
    )
    lines.append(
        f"solve: {s.iterations} LM iterations, init {s.init_time_s:.2f} s, "
        f"bundle adjustment {s.solve_time_s:.2f} s; RMS {s.rms_px:.4f} px"
    )
    lines.append("")
    head = (
        f"{'camera':<10}{'sightings':>10}{'dropped':>9}{'RMS px':>9}{'p95 px':>9}{'start px':>10}"
    )
    if noise_floor_px:
        head += f"{'floor px':>10}{'ratio':>7}"
    lines += [head + "  note", "-" * (len(head) + 6)]
    for q in s.quality:
        row = (
            f"{q.id:<10}{q.num_sightings:>10}{q.num_outliers:>9}{q.rms_px:>9.4f}{q.p95_px:>9.4f}"
            f"{q.initial_rms_px:>10.2f}"
        )
        if noise_floor_px:
            nf = noise_floor_px.get(q.id, float("nan"))
            row += f"{nf:>10.4f}{q.rms_px / nf if nf > 0 else float('nan'):>7.3f}"
        lines.append(row + ("  SUSPECT: " + q.why_suspect if q.suspect else ""))
    lines.append("")
    e = np.abs(np.asarray(s.length_error_mm))
    lines.append(
        f"wand length (ends triangulated without the length constraint), {len(e)} frames: "
        f"|error| mean {s.length_error_mean_mm:.3f} mm, p95 {s.length_error_p95_mm:.3f} mm, "
        f"signed mean {np.mean(s.length_error_mm) if len(e) else float('nan'):+.3f} mm"
    )
    if cal.floor is not None and cal.floor_points_mm is not None:
        lines.append(
            f"floor frame: {len(cal.floor_points_mm)} markers triangulated, fit "
            f"{cal.floor.rms_mm:.3f} mm RMS"
        )
    else:
        lines.append("floor frame: none (world = the reference camera's frame)")
    sus = cal.suspects()
    lines.append("suspect cameras: " + (", ".join(sus) if sus else "none"))
    return "\n".join(lines) + "\n"


def check_bump(
    saved: Sequence[_core.FixedCamera],
    wand: _core.WandModel,
    sightings: Sightings,
    max_displacement_px: float = 0.2,
    min_sightings: int = 10,
) -> _core.BumpSummary:
    """Compares a new wave with the saved calibration (cameras matched by id)."""
    ids = [c.id for c in saved]
    if sightings.camera_ids != ids:
        raise CalibrationError(
            f"bump check: the wave's cameras {sightings.camera_ids} are not the calibration's {ids}"
        )
    if len(sightings) == 0:
        raise CalibrationError("bump check: the wand was not found in the new wave")
    b = _core.check_bump(
        list(saved),
        wand,
        sightings.frames,
        sightings.cameras,
        sightings.flat_pixels(),
        max_displacement_px,
        min_sightings,
    )
    if b.status != _core.CalibStatus.SUCCESS:
        raise CalibrationError(f"bump check: {b.status.name}: {b.message}")
    return b


def format_bump_report(b: _core.BumpSummary, max_displacement_px: float) -> str:
    lines = [
        "Bump check (new wave against the saved calibration)",
        "",
        f"{'camera':<10}{'sightings':>10}{'RMS saved':>11}{'RMS refit':>11}{'shift px':>10}"
        f"{'turn deg':>10}{'move mm':>9}  verdict",
        "-" * 80,
    ]
    for c in b.cameras:
        if not c.judged:
            verdict = "not judged (too few sightings with two other cameras)"
        else:
            verdict = "MOVED" if c.moved else "ok"
        lines.append(
            f"{c.id:<10}{c.num_sightings:>10}{c.rms_saved_px:>11.4f}{c.rms_refit_px:>11.4f}"
            f"{c.displacement_px:>10.3f}{c.rotation_deg:>10.4f}{c.translation_mm:>9.2f}  {verdict}"
        )
    lines.append("")
    lines.append(
        f"moved (image shift > {max_displacement_px} px): "
        + (", ".join(b.moved) if b.moved else "none")
    )
    return "\n".join(lines) + "\n"
