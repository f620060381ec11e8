"""Calibration observations and the calibration frame: in memory and as CSV.

Observation file (CSV, one row per marker seen at one head orientation; header required)::

    camera,pan_rad,tilt_rad,timestamp_ns,marker_id,X_mm,Y_mm,Z_mm,x_px,y_px
    cam0,0.1234,0.5678,1000000,7,1200.0,-350.0,850.0,301.25,188.50

* ``camera``       camera id as in the studio YAML
* ``pan_rad``, ``tilt_rad``  joint angles the encoders reported, radians (``pan_deg`` /
  ``tilt_deg`` columns are accepted instead, degrees)
* ``timestamp_ns`` capture time, integer nanoseconds (informational)
* ``marker_id``    integer id of the calibration-frame marker
* ``X_mm Y_mm Z_mm`` the marker's known world position (mm); every row of one marker must carry
  the same position. Empty cells mean "look the id up in the frame file" (``--frame``).
* ``x_px y_px``    observed centroid in pixels (pixel centres at integers, OpenCV convention)

Frame file (CSV): ``marker_id,X_mm,Y_mm,Z_mm``.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _core
from ..errors import FileFormatError
from ..io.atomic import atomic_path

__all__ = [
    "OBSERVATION_COLUMNS",
    "Observations",
    "CalibrationFrameData",
    "read_observations",
    "write_observations",
    "read_frame",
    "write_frame",
    "default_frame",
]

OBSERVATION_COLUMNS = ["camera", "pan_rad", "tilt_rad", "timestamp_ns", "marker_id", "X_mm",
                       "Y_mm", "Z_mm", "x_px", "y_px"]


@dataclass
class CalibrationFrameData:
    """Markers at known world positions; they define the world frame.

    marker_ids : (M,) int64
    points : (M, 3) float64, mm
    """

    marker_ids: np.ndarray
    points: np.ndarray

    def __post_init__(self) -> None:
        self.marker_ids = np.asarray(self.marker_ids, dtype=np.int64).reshape(-1)
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        if len(self.marker_ids) != len(self.points):
            raise ValueError(f"calibration frame: {len(self.marker_ids)} ids for "
                             f"{len(self.points)} points")
        if len(np.unique(self.marker_ids)) != len(self.marker_ids):
            raise ValueError("calibration frame: duplicate marker ids")

    def to_core(self) -> _core.CalibrationFrame:
        return _core.CalibrationFrame(self.marker_ids, np.ascontiguousarray(self.points))

    def position(self, marker_id: int) -> np.ndarray:
        idx = np.flatnonzero(self.marker_ids == marker_id)
        if len(idx) == 0:
            raise KeyError(f"marker id {marker_id} is not in the calibration frame "
                           f"({len(self.marker_ids)} markers)")
        return self.points[idx[0]]


@dataclass
class Observations:
    """Observations of calibration-frame markers (N rows), see the module docstring.

    camera : (N,) str ; pan, tilt : (N,) float64 rad ; timestamp_ns : (N,) int64 ;
    marker_id : (N,) int64 ; points : (N, 3) float64 mm (NaN = look up in the frame) ;
    pixels : (N, 2) float64 px
    """

    camera: np.ndarray
    pan: np.ndarray
    tilt: np.ndarray
    timestamp_ns: np.ndarray
    marker_id: np.ndarray
    points: np.ndarray
    pixels: np.ndarray
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.camera = np.asarray(self.camera, dtype=object).reshape(-1)
        n = len(self.camera)
        self.pan = np.asarray(self.pan, dtype=np.float64).reshape(-1)
        self.tilt = np.asarray(self.tilt, dtype=np.float64).reshape(-1)
        self.timestamp_ns = np.asarray(self.timestamp_ns, dtype=np.int64).reshape(-1)
        self.marker_id = np.asarray(self.marker_id, dtype=np.int64).reshape(-1)
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        self.pixels = np.asarray(self.pixels, dtype=np.float64).reshape(-1, 2)
        for name in ("pan", "tilt", "timestamp_ns", "marker_id", "points", "pixels"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"observations: {name} has {len(getattr(self, name))} rows, "
                                 f"camera has {n}")

    def __len__(self) -> int:
        return len(self.camera)

    @property
    def camera_ids(self) -> list[str]:
        """Camera ids in order of first appearance."""
        seen: dict[str, None] = {}
        for c in self.camera:
            seen.setdefault(str(c), None)
        return list(seen)

    def select(self, mask: np.ndarray) -> Observations:
        return Observations(self.camera[mask], self.pan[mask], self.tilt[mask],
                            self.timestamp_ns[mask], self.marker_id[mask], self.points[mask],
                            self.pixels[mask], self.source)

    def for_camera(self, camera_id: str) -> Observations:
        return self.select(self.camera == camera_id)

    @staticmethod
    def concatenate(parts: list[Observations]) -> Observations:
        if not parts:
            return Observations([], [], [], [], [], np.zeros((0, 3)), np.zeros((0, 2)))
        return Observations(*(np.concatenate([getattr(p, k) for p in parts]) for k in
                              ("camera", "pan", "tilt", "timestamp_ns", "marker_id", "points",
                               "pixels")))

    def frame(self, frame: CalibrationFrameData | None = None) -> CalibrationFrameData:
        """The calibration frame these observations refer to: ``frame`` if given (every id must be
        in it; positions in the rows, if any, must agree with it to 1e-3 mm), else the positions
        carried by the rows (every row of one id must agree)."""
        where = self.source or "observations"
        known: dict[int, np.ndarray] = {}
        first_row: dict[int, int] = {}
        if frame is not None:
            for i, p in zip(frame.marker_ids, frame.points):
                known[int(i)] = p
        for row, (mid, p) in enumerate(zip(self.marker_id, self.points)):
            mid = int(mid)
            has = bool(np.all(np.isfinite(p)))
            if mid not in known:
                if frame is not None:
                    raise FileFormatError(where, f"row {row + 1}: marker id {mid} is not in the "
                                          f"calibration frame ({len(frame.marker_ids)} markers)")
                if not has:
                    raise FileFormatError(where, f"row {row + 1}: marker id {mid} has no X_mm "
                                          "Y_mm Z_mm and no frame file gives its position")
                known[mid] = p
                first_row[mid] = row
            elif has and np.max(np.abs(known[mid] - p)) > 1e-3:
                ref = f"row {first_row[mid] + 1}" if mid in first_row else "the frame file"
                raise FileFormatError(where, f"row {row + 1}: marker id {mid} at "
                                      f"{p.tolist()} mm but {ref} puts it at "
                                      f"{known[mid].tolist()} mm")
        ids = np.array(sorted(known), dtype=np.int64)
        return CalibrationFrameData(ids, np.array([known[i] for i in ids]).reshape(-1, 3))

    def core_arrays(self) -> dict:
        """The keyword arrays of ``_core.calibrate_pan_tilt`` / ``calibrate_joint``."""
        return {"pan": self.pan, "tilt": self.tilt, "marker_ids": self.marker_id,
                "pixels": np.ascontiguousarray(self.pixels), "timestamps_ns": self.timestamp_ns}


def _float(path: str, row: int, col: str, text: str, allow_empty: bool = False) -> float:
    text = text.strip()
    if text == "" and allow_empty:
        return math.nan
    try:
        v = float(text)
    except ValueError:
        raise FileFormatError(path, f"row {row}: column {col}: expected a number, got "
                              f"{text!r}") from None
    if not math.isfinite(v):
        raise FileFormatError(path, f"row {row}: column {col}: not a finite number ({text!r})")
    return v


def _int(path: str, row: int, col: str, text: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise FileFormatError(path, f"row {row}: column {col}: expected an integer, got "
                              f"{text!r}") from None


def read_observations(path: str | os.PathLike) -> Observations:
    """Reads an observation CSV (see the module docstring); errors name the row and column."""
    p = str(path)
    if not Path(p).is_file():
        raise FileFormatError(p, "no such file")
    with open(p, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise FileFormatError(p, "empty file (expected a header line)") from None
        deg = "pan_deg" in header and "pan_rad" not in header
        need = [c if not (deg and c in ("pan_rad", "tilt_rad")) else c.replace("_rad", "_deg")
                for c in OBSERVATION_COLUMNS]
        missing = [c for c in need if c not in header]
        if missing:
            raise FileFormatError(p, f"header: missing column(s) {missing} (have {header})")
        col = {c: header.index(c) for c in need}
        cams, pan, tilt, ts, ids, pts, px = [], [], [], [], [], [], []
        scale = math.pi / 180.0 if deg else 1.0
        for lineno, rec in enumerate(reader, start=2):
            if not rec or all(not c.strip() for c in rec):
                continue
            if len(rec) < len(header):
                raise FileFormatError(p, f"row {lineno}: {len(rec)} fields, header has "
                                      f"{len(header)}")
            def g(c: str, rec: list = rec) -> str:
                return rec[col[c]]

            cam = g("camera").strip()
            if not cam:
                raise FileFormatError(p, f"row {lineno}: column camera is empty")
            cams.append(cam)
            pan.append(scale * _float(p, lineno, need[1], g(need[1])))
            tilt.append(scale * _float(p, lineno, need[2], g(need[2])))
            ts.append(_int(p, lineno, "timestamp_ns", g("timestamp_ns")))
            ids.append(_int(p, lineno, "marker_id", g("marker_id")))
            xyz = [_float(p, lineno, c, g(c), allow_empty=True) for c in ("X_mm", "Y_mm", "Z_mm")]
            if any(math.isnan(v) for v in xyz) and not all(math.isnan(v) for v in xyz):
                raise FileFormatError(p, f"row {lineno}: X_mm Y_mm Z_mm must be all given or all "
                                      "empty")
            pts.append(xyz)
            px.append([_float(p, lineno, c, g(c)) for c in ("x_px", "y_px")])
    if not cams:
        raise FileFormatError(p, "no observations (only a header)")
    return Observations(cams, pan, tilt, ts, ids, np.array(pts), np.array(px), source=p)


def write_observations(path: str | os.PathLike, obs: Observations) -> None:
    """Writes the CSV atomically (temporary file + rename)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(OBSERVATION_COLUMNS)
            for i in range(len(obs)):
                X = obs.points[i]
                xyz = ["" if not np.isfinite(v) else f"{v:.4f}" for v in X]
                w.writerow([obs.camera[i], f"{obs.pan[i]:.12g}", f"{obs.tilt[i]:.12g}",
                            int(obs.timestamp_ns[i]), int(obs.marker_id[i]), *xyz,
                            f"{obs.pixels[i, 0]:.5f}", f"{obs.pixels[i, 1]:.5f}"])


def read_frame(path: str | os.PathLike) -> CalibrationFrameData:
    """Reads a frame CSV ``marker_id,X_mm,Y_mm,Z_mm``."""
    p = str(path)
    if not Path(p).is_file():
        raise FileFormatError(p, "no such file")
    with open(p, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        need = ["marker_id", "X_mm", "Y_mm", "Z_mm"]
        if any(c not in header for c in need):
            raise FileFormatError(p, f"header: need columns {need}, have {header}")
        col = [header.index(c) for c in need]
        ids, pts = [], []
        for lineno, rec in enumerate(reader, start=2):
            if not rec or all(not c.strip() for c in rec):
                continue
            ids.append(_int(p, lineno, "marker_id", rec[col[0]]))
            pts.append([_float(p, lineno, c, rec[i]) for c, i in zip(need[1:], col[1:])])
    if not ids:
        raise FileFormatError(p, "no markers")
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise FileFormatError(p, f"duplicate marker id(s) {dup}")
    return CalibrationFrameData(np.array(ids), np.array(pts))


def write_frame(path: str | os.PathLike, frame: CalibrationFrameData) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["marker_id", "X_mm", "Y_mm", "Z_mm"])
            for i, p in zip(frame.marker_ids, frame.points):
                w.writerow([int(i), *(f"{v:.4f}" for v in p)])


def default_frame(floor_size_mm: tuple[float, float] = (5000.0, 5000.0), num_poles: int = 16,
                  markers_per_pole: int = 3, max_height_mm: float = 1800.0,
                  seed: int = 2002) -> CalibrationFrameData:
    """A simulated calibration frame for a studio: ``num_poles`` poles on a jittered grid over the
    central 80% of the floor (world origin at the floor centre, z up), each with
    ``markers_per_pole`` markers at seeded heights between 100 mm and ``max_height_mm`` (depth
    variety across the volume; a flat frame leaves the focal length / distance coupling weak)."""
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(num_poles)))
    xs = (np.arange(side) + 0.5) / side - 0.5
    pts = []
    for k in range(num_poles):
        gx, gy = xs[k % side], xs[k // side]
        x = 0.8 * floor_size_mm[0] * (gx + rng.uniform(-0.15, 0.15) / side)
        y = 0.8 * floor_size_mm[1] * (gy + rng.uniform(-0.15, 0.15) / side)
        for h in np.sort(rng.uniform(100.0, max_height_mm, markers_per_pole)):
            pts.append([x, y, h])
    pts_a = np.array(pts)
    return CalibrationFrameData(np.arange(len(pts_a)), pts_a)
