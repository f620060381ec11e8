"""Multi-view reconstruction of unlabeled markers from moving pan-tilt cameras.

A thin layer over ``ptmocap._core.Reconstructor`` (``cpp/ptm/reconstruct``; the method is in
``docs/reconstruction.md``), plus the centroid file format read by ``ptmocap reconstruct``.

Centroid file (JSON lines, UTF-8; ``.jsonl``). The first line is a header, every other line
one frame::

    {"format": "ptmocap-centroids", "version": 1, "rate_hz": 262.0}
    {"frame": 0, "timestamp_ns": 0,
     "cameras": [{"id": "cam0", "pan_rad": 0.01, "tilt_rad": 0.52,
                  "centroids": [[101.25, 88.5], [300.1, 41.0]], "flags": [0, 4]},
                 {"id": "cam1", "encoder": [[-500000, 0.3, 0.41], [500000, 0.31, 0.41]],
                  "centroids": []}]}

* ``frame`` (int, increasing) and ``timestamp_ns`` (int, mid-exposure time, ns) are required.
* Each camera entry names a camera of the studio config by ``id`` and gives its head angles at
  the exposure either directly (``pan_rad``, ``tilt_rad``) or as encoder samples
  ``[[timestamp_ns, pan_rad, tilt_rad], ...]``. Encoder samples of all frames are pooled per
  camera and interpolated linearly at each frame's timestamp, so a frame may carry the samples
  logged since the previous one. A camera with neither gives no pose for that frame (flagged).
* ``centroids`` are distorted pixel coordinates (pixel centres at integers); ``flags``
  (optional, one per centroid) are extraction ``BLOB_*`` bits (merged blobs are down-weighted).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Optional, Sequence, Union

import numpy as np

from . import _core
from .errors import FileFormatError

__all__ = [
    "FRAME_ANGLES_OUT_OF_RANGE",
    "FRAME_BAD_FLAGS_SIZE",
    "FRAME_FEWER_THAN_TWO_CAMERAS",
    "FRAME_INVALID_CENTROIDS",
    "FRAME_UNKNOWN_CAMERA",
    "FRAME_UNKNOWN_POSE",
    "POINT_FROM_MERGED",
    "POINT_TWO_VIEWS",
    "CameraObservation",
    "CentroidFrame",
    "FramePoints",
    "Reconstructor",
    "make_options",
    "read_centroids",
    "reconstruct_take",
    "write_centroids",
]

FRAME_FEWER_THAN_TWO_CAMERAS = int(_core.FRAME_FEWER_THAN_TWO_CAMERAS)
FRAME_UNKNOWN_CAMERA = int(_core.FRAME_UNKNOWN_CAMERA)
FRAME_UNKNOWN_POSE = int(_core.FRAME_UNKNOWN_POSE)
FRAME_ANGLES_OUT_OF_RANGE = int(_core.FRAME_ANGLES_OUT_OF_RANGE)
FRAME_INVALID_CENTROIDS = int(_core.FRAME_INVALID_CENTROIDS)
FRAME_BAD_FLAGS_SIZE = int(_core.FRAME_BAD_FLAGS_SIZE)
POINT_TWO_VIEWS = int(_core.POINT_TWO_VIEWS)
POINT_FROM_MERGED = int(_core.POINT_FROM_MERGED)

FORMAT_NAME = "ptmocap-centroids"
FORMAT_VERSION = 1


@dataclass
class CameraObservation:
    """One camera in one frame.

    ``pan_rad`` / ``tilt_rad`` are the head angles at the exposure (None = unknown); or give
    ``encoder`` samples (K, 3) ``[timestamp_ns, pan_rad, tilt_rad]`` to interpolate from.
    """

    camera: str
    centroids: np.ndarray  # (N, 2) float64 px
    pan_rad: Optional[float] = None
    tilt_rad: Optional[float] = None
    encoder: Optional[np.ndarray] = None
    flags: Optional[np.ndarray] = None  # (N,) uint32 BLOB_* bits


@dataclass
class CentroidFrame:
    frame: int
    timestamp_ns: int
    cameras: list[CameraObservation]


@dataclass
class FramePoints:
    """Reconstructed points of one frame (P rows) and what went wrong, if anything.

    ``observations`` is (K, 3) int32 rows ``[point, camera_index, centroid_index]``.
    """

    frame: int
    positions_mm: np.ndarray  # (P, 3)
    rms_residual_px: np.ndarray  # (P,)
    rms_residual_mm: np.ndarray  # (P,)
    quality: np.ndarray  # (P,) in (0, 1]
    num_views: np.ndarray  # (P,)
    point_flags: np.ndarray  # (P,) POINT_* bits
    observations: np.ndarray  # (K, 3)
    observation_residual_px: np.ndarray  # (K,)
    flags: int = 0  # FRAME_* bits
    messages: list[str] = field(default_factory=list)
    camera_status: list[dict] = field(default_factory=list)
    num_candidate_pairs: int = 0
    num_rejected_ghosts: int = 0

    def __len__(self) -> int:
        return int(self.positions_mm.shape[0])

    def camera_masks(self) -> np.ndarray:
        """(P,) uint8: bit k set when camera k (rig index; C3D stores cameras 0-6) saw point p."""
        out = np.zeros(len(self), np.uint8)
        obs = np.asarray(self.observations, dtype=np.int64).reshape(-1, 3)
        ok = (obs[:, 1] >= 0) & (obs[:, 1] < 7) & (obs[:, 0] >= 0) & (obs[:, 0] < len(self))
        np.bitwise_or.at(out, obs[ok, 0], (1 << obs[ok, 1]).astype(np.uint8))
        return out

    @staticmethod
    def _from_dict(d: dict) -> "FramePoints":
        return FramePoints(
            frame=int(d["frame_index"]), positions_mm=np.asarray(d["positions_mm"]).reshape(-1, 3),
            rms_residual_px=d["rms_residual_px"], rms_residual_mm=d["rms_residual_mm"],
            quality=d["quality"], num_views=d["num_views"], point_flags=d["point_flags"],
            observations=d["observations"], observation_residual_px=d["observation_residual_px"],
            flags=int(d["flags"]), messages=list(d["messages"]), camera_status=list(d["cameras"]),
            num_candidate_pairs=int(d["num_candidate_pairs"]),
            num_rejected_ghosts=int(d["num_rejected_ghosts"]))


def make_options(**fields: Any) -> _core.ReconstructOptions:
    """``ReconstructOptions`` from keyword fields; unknown names / bad values raise ValueError."""
    o = _core.ReconstructOptions()
    for k, v in fields.items():
        if k.startswith("_") or not hasattr(o, k) or k == "check":
            raise ValueError(f"ReconstructOptions has no field '{k}'")
        setattr(o, k, v)
    o.check()  # ValueError naming the field
    return o


class Reconstructor:
    """Per-frame reconstruction for a rig of cameras.

    Parameters
    ----------
    cameras : list of ``_core.Camera`` (their current angles are ignored)
    options : ``_core.ReconstructOptions``, optional
    **fields : option fields, e.g. ``gate_mm=4.0``
    """

    def __init__(self, cameras: Sequence[_core.Camera], options: Optional[_core.ReconstructOptions] = None,
                 **fields: Any) -> None:
        if options is None:
            options = make_options(**fields)
        elif fields:
            raise ValueError("give either options or option fields, not both")
        self.cameras = list(cameras)
        self.camera_ids = [c.id for c in self.cameras]
        self._index = {cid: i for i, cid in enumerate(self.camera_ids)}
        self._rec = _core.Reconstructor(self.cameras, options)

    def _entries(self, frame: int, timestamp_ns: int, observations: Iterable[CameraObservation]) -> list:
        entries = []
        for ob in observations:
            idx = self._index.get(ob.camera, -1) if isinstance(ob.camera, str) else int(ob.camera)
            pan, tilt = ob.pan_rad, ob.tilt_rad
            if (pan is None or tilt is None) and ob.encoder is not None and len(ob.encoder):
                enc = np.asarray(ob.encoder, dtype=np.float64).reshape(-1, 3)
                track = _core.EncoderTrack(enc[:, 0].astype(np.int64), enc[:, 1], enc[:, 2])
                status, p, t = track.at(int(timestamp_ns))
                if status == _core.AngleStatus.OK:
                    pan, tilt = p, t
            c = np.asarray(ob.centroids, dtype=np.float64).reshape(-1, 2)
            fl = None if ob.flags is None else np.asarray(ob.flags, dtype=np.uint32)
            entries.append((idx, pan, tilt, c, fl))
        return entries

    def reconstruct_frame(self, frame: int, timestamp_ns: int,
                          observations: Iterable[CameraObservation]) -> FramePoints:
        """Points of one frame. Bad input is reported in ``flags`` / ``messages``, never raised."""
        d = self._rec.reconstruct(int(frame), int(timestamp_ns), self._entries(frame, timestamp_ns, observations))
        return FramePoints._from_dict(d)

    def triangulate_known(self, frame: int, timestamp_ns: int, observations: Iterable[CameraObservation],
                          tracks: Sequence[Sequence[tuple[int, int]]]) -> FramePoints:
        """The oracle: triangulates given correspondences; ``tracks[i]`` lists
        ``(entry_index, centroid_index)`` pairs; row i of the result is track i (NaN if < 2 views)."""
        d = self._rec.triangulate_known(int(frame), int(timestamp_ns),
                                        self._entries(frame, timestamp_ns, observations),
                                        [list(map(tuple, t)) for t in tracks])
        return FramePoints._from_dict(d)


# ---------------------------------------------------------------------------------------------
# Centroid files


def write_centroids(path: Union[str, os.PathLike], frames: Iterable[CentroidFrame], rate_hz: float) -> None:
    """Writes a centroid file (format in the module docstring)."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(json.dumps({"format": FORMAT_NAME, "version": FORMAT_VERSION, "rate_hz": float(rate_hz)}) + "\n")
        for fr in frames:
            cams = []
            for ob in fr.cameras:
                e: dict[str, Any] = {"id": ob.camera,
                                     "centroids": np.asarray(ob.centroids, dtype=float).reshape(-1, 2).tolist()}
                if ob.pan_rad is not None and ob.tilt_rad is not None:
                    e["pan_rad"] = float(ob.pan_rad)
                    e["tilt_rad"] = float(ob.tilt_rad)
                if ob.encoder is not None:
                    enc = np.asarray(ob.encoder, dtype=float).reshape(-1, 3)
                    e["encoder"] = [[int(r[0]), float(r[1]), float(r[2])] for r in enc]
                if ob.flags is not None:
                    e["flags"] = [int(v) for v in np.asarray(ob.flags).ravel()]
                cams.append(e)
            f.write(json.dumps({"frame": int(fr.frame), "timestamp_ns": int(fr.timestamp_ns),
                                "cameras": cams}) + "\n")
    os.replace(tmp, p)


def _num(v: Any, path: Path, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise FileFormatError(path, f"{where}: expected a number, got {v!r}")
    return float(v)


def read_centroids(path: Union[str, os.PathLike]) -> tuple[dict, list[CentroidFrame]]:
    """(header, frames) of a centroid file; raises :class:`FileFormatError` naming the line."""
    p = Path(path)
    if not p.exists():
        raise FileFormatError(p, "no such file")
    frames: list[CentroidFrame] = []
    header: Optional[dict] = None
    last = None
    with open(p, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as e:
                raise FileFormatError(p, f"line {lineno}: not JSON ({e.msg})") from None
            if header is None:
                if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
                    raise FileFormatError(p, f"line {lineno}: expected the header "
                                             f'{{"format": "{FORMAT_NAME}", "version": 1, ...}}')
                if obj.get("version") != FORMAT_VERSION:
                    raise FileFormatError(p, f"line {lineno}: unsupported version {obj.get('version')!r}")
                header = obj
                continue
            where = f"line {lineno}"
            if not isinstance(obj, dict) or "frame" not in obj or "timestamp_ns" not in obj:
                raise FileFormatError(p, f"{where}: a frame needs 'frame' and 'timestamp_ns'")
            k, t = obj["frame"], obj["timestamp_ns"]
            if not isinstance(k, int) or not isinstance(t, int):
                raise FileFormatError(p, f"{where}: 'frame' and 'timestamp_ns' must be integers")
            if last is not None and k <= last:
                raise FileFormatError(p, f"{where}: frame {k} does not follow frame {last}")
            last = k
            where = f"line {lineno} (frame {k})"
            cams = obj.get("cameras", [])
            if not isinstance(cams, list):
                raise FileFormatError(p, f"{where}: 'cameras' must be a list")
            obs = []
            for j, c in enumerate(cams):
                w = f"{where}, cameras[{j}]"
                if not isinstance(c, dict) or not isinstance(c.get("id"), str):
                    raise FileFormatError(p, f"{w}: needs a string 'id'")
                w = f"{where}, camera '{c['id']}'"
                try:
                    cent = np.asarray(c.get("centroids", []), dtype=np.float64)
                except (TypeError, ValueError):
                    raise FileFormatError(p, f"{w}: 'centroids' must be a list of [x, y]") from None
                if cent.size == 0:
                    cent = np.zeros((0, 2))
                if cent.ndim != 2 or cent.shape[1] != 2:
                    raise FileFormatError(p, f"{w}: 'centroids' must be a list of [x, y], got shape {cent.shape}")
                pan = tilt = None
                if "pan_rad" in c or "tilt_rad" in c:
                    pan = _num(c.get("pan_rad"), p, w + " pan_rad")
                    tilt = _num(c.get("tilt_rad"), p, w + " tilt_rad")
                enc = None
                if "encoder" in c:
                    try:
                        enc = np.asarray(c["encoder"], dtype=np.float64).reshape(-1, 3)
                    except (TypeError, ValueError):
                        raise FileFormatError(p, f"{w}: 'encoder' must be a list of [t_ns, pan, tilt]") from None
                fl = None
                if "flags" in c:
                    fl = np.asarray(c["flags"], dtype=np.int64)
                    if fl.shape != (cent.shape[0],) or (fl < 0).any():
                        raise FileFormatError(p, f"{w}: 'flags' must hold one non-negative int per centroid")
                    fl = fl.astype(np.uint32)
                obs.append(CameraObservation(c["id"], cent, pan, tilt, enc, fl))
            frames.append(CentroidFrame(k, t, obs))
    if header is None:
        raise FileFormatError(p, "empty file (no header line)")
    return header, frames


def _pooled_tracks(frames: Sequence[CentroidFrame]) -> dict[str, _core.EncoderTrack]:
    """Per camera, one encoder track of all samples in the file (sorted, duplicates dropped)."""
    samples: dict[str, list[np.ndarray]] = {}
    for fr in frames:
        for ob in fr.cameras:
            if ob.encoder is not None and len(ob.encoder):
                samples.setdefault(ob.camera, []).append(np.asarray(ob.encoder).reshape(-1, 3))
    tracks = {}
    for cam, parts in samples.items():
        s = np.concatenate(parts)
        t = s[:, 0].astype(np.int64)
        order = np.argsort(t, kind="stable")
        t, s = t[order], s[order]
        keep = np.concatenate([[True], np.diff(t) > 0])
        tracks[cam] = _core.EncoderTrack(t[keep], s[keep, 1], s[keep, 2])
    return tracks


def reconstruct_take(cameras: Sequence[_core.Camera], frames: Sequence[CentroidFrame], rate_hz: float,
                     options: Optional[_core.ReconstructOptions] = None, progress: bool = False,
                     max_gap_ns: int = 20_000_000, max_extrapolation_ns: int = 2_000_000):
    """Reconstructs every frame; returns ``(take, results)``: a :class:`~ptmocap.io.Take` of
    unlabeled points (column j of frame k is the j-th point of that frame, NaN-padded;
    residuals = RMS reprojection residual in mm) and the list of :class:`FramePoints`."""
    from .io import Take

    rec = Reconstructor(cameras, options)
    tracks = _pooled_tracks(frames)
    results: list[FramePoints] = []
    it: Iterable[CentroidFrame] = frames
    if progress:
        from tqdm import tqdm

        it = tqdm(frames, desc="reconstruct", unit="frame")
    for fr in it:
        obs = []
        for ob in fr.cameras:
            if ob.pan_rad is None and ob.camera in tracks:
                status, p, t = tracks[ob.camera].at(fr.timestamp_ns, max_gap_ns, max_extrapolation_ns)
                if status == _core.AngleStatus.OK:
                    ob = CameraObservation(ob.camera, ob.centroids, p, t, None, ob.flags)
                else:
                    ob = CameraObservation(ob.camera, ob.centroids, None, None, None, ob.flags)
            elif ob.pan_rad is None:
                ob = CameraObservation(ob.camera, ob.centroids, None, None, None, ob.flags)
            obs.append(ob)
        results.append(rec.reconstruct_frame(fr.frame, fr.timestamp_ns, obs))
    m = max([len(r) for r in results] + [1])
    pts = np.full((len(results), m, 3), np.nan)
    res = np.full((len(results), m), np.nan)
    masks = np.zeros((len(results), m), np.uint8)
    for k, r in enumerate(results):
        n = len(r)
        pts[k, :n] = r.positions_mm
        masks[k, :n] = r.camera_masks()
        # C3D residual > 0 means measured; keep a floor so that a perfect fit is not "estimated".
        res[k, :n] = np.maximum(r.rms_residual_mm, 1e-3)
    labels = [f"U{j + 1:03d}" for j in range(m)]
    first = frames[0].frame + 1 if frames else 1
    take = Take(points=pts, labels=labels, rate=float(rate_hz), first_frame=first, residuals=res,
                metadata={"source": "ptmocap reconstruct", "unlabeled": True}, camera_masks=masks)
    return take, results
