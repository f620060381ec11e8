"""Files of a simulated recording (written by ``ptmocap simulate``), and their readers.

A recording directory holds::

    images.json          header of the image stacks (format below)
    images/<id>.u8       one raw stack per camera: num_frames x height x width uint8, row-major,
                         frame after frame, no header (lossless; np.memmap-able)
    images/<id>/NNNNNN.png   instead, with --format png: one 8-bit grayscale PNG per frame
    truth.npz            ground truth, arrays below (F frames, C cameras, M markers)
    encoders.csv         encoder log: camera_id,timestamp_ns,pan_counts,tilt_counts,pan_rad,tilt_rad
    studio.yaml          the configuration used (nominal cameras)
    studio_true.yaml     the same with the simulator's true cameras (what calibration recovers)

``images.json``::

    {"format": "ptmocap-sim-images", "version": 1, "encoding": "raw-u8" | "png",
     "num_frames": F, "frame_rate_hz": 262.0, "width": 512, "height": 512,
     "layout": "frame, row, column", "first_frame": k0,
     "cameras": [{"id": "cam0", "path": "images/cam0.u8"}, ...]}

``truth.npz`` arrays: ``frame_index`` (F,) int64; ``timestamp_ns`` (F,) int64 (t_k, mid-exposure);
``labels`` (M,) str; ``camera_ids`` (C,) str; ``points`` (F, M, 3) mm (NaN = gap);
``pixels`` (F, C, M, 2) px; ``radius_px`` (F, C, M); ``flags`` (F, C, M) uint8 (bits
``flag_missing``, ``flag_in_front``, ``flag_in_view``, ``flag_occluded_by_body``,
``flag_occluded_by_marker``, ``flag_drawn``, stored as scalars); ``pan_tilt`` (F, C, 2) rad, true;
``cam_from_world`` (F, C, 4, 4); ``encoder_counts`` / ``encoder_angles`` (F, C, 2) latched at t_k;
``ghosts`` (G, 6) [frame_index, camera, u, v, radius_px, peak_dn]; ``hot_pixels`` (K, 3) int32
[camera, u, v];
``true_intrinsics`` / ``nominal_intrinsics`` (C, 7) [alpha cx cy k1 k2 p1 p2];
``true_head_params`` / ``nominal_head_params`` (C, 20) (ptm/geometry/pan_tilt_head.h layout).
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FileFormatError
from .studio import (
    FLAG_DRAWN,
    FLAG_IN_FRONT,
    FLAG_IN_VIEW,
    FLAG_MISSING,
    FLAG_OCCLUDED_BY_BODY,
    FLAG_OCCLUDED_BY_MARKER,
    SimFrame,
    SimulatedStudio,
)

__all__ = ["RecordingWriter", "read_images", "read_truth", "read_encoders"]

FORMAT = "ptmocap-sim-images"


class RecordingWriter:
    """Writes frames of a :class:`SimulatedStudio` into a recording directory."""

    def __init__(self, out_dir: str | os.PathLike, studio: SimulatedStudio,
                 encoding: str = "raw-u8") -> None:
        if encoding not in ("raw-u8", "png"):
            raise ValueError(f"encoding must be raw-u8 or png, got {encoding!r}")
        self.dir = Path(out_dir)
        (self.dir / "images").mkdir(parents=True, exist_ok=True)
        self.studio = studio
        self.encoding = encoding
        self._files = []
        ids = studio.camera_ids
        if encoding == "raw-u8":
            self._files = [open(self.dir / "images" / f"{i}.u8", "wb") for i in ids]
        else:
            for i in ids:
                (self.dir / "images" / i).mkdir(exist_ok=True)
        self._enc = open(self.dir / "encoders.csv", "w", newline="")
        self._csv = csv.writer(self._enc)
        self._csv.writerow(["camera_id", "timestamp_ns", "pan_counts", "tilt_counts", "pan_rad",
                            "tilt_rad"])
        self._rows: dict[str, list] = {k: [] for k in (
            "frame_index", "timestamp_ns", "points", "pixels", "radius_px", "flags", "pan_tilt",
            "cam_from_world", "encoder_counts", "encoder_angles")}
        self._ghosts: list[np.ndarray] = []
        self._shape: tuple[int, int] | None = None

    def write(self, frame: SimFrame) -> None:
        stack = frame.image_stack
        self._shape = (int(stack.shape[1]), int(stack.shape[2]))
        if self.encoding == "raw-u8":
            for f, img in zip(self._files, stack):
                f.write(np.ascontiguousarray(img).tobytes())
        else:
            from PIL import Image

            for cid, img in zip(frame.camera_ids, stack):
                Image.fromarray(np.ascontiguousarray(img), mode="L").save(
                    self.dir / "images" / cid / f"{frame.index:06d}.png", optimize=False)
        t = frame.truth
        r = self._rows
        r["frame_index"].append(frame.index)
        r["timestamp_ns"].append(frame.timestamp_ns)
        r["points"].append(t.points)
        r["pixels"].append(t.pixels)
        r["radius_px"].append(t.radius_px)
        r["flags"].append(t.flags)
        r["pan_tilt"].append(t.pan_tilt)
        r["cam_from_world"].append(t.cam_from_world)
        r["encoder_counts"].append(frame.encoder_counts)
        r["encoder_angles"].append(frame.encoder_angles)
        for c, g in enumerate(t.ghosts):
            if len(g):
                self._ghosts.append(np.column_stack([np.full(len(g), frame.index),
                                                     np.full(len(g), c), g]))
        s = frame.encoder_samples
        ids = frame.camera_ids
        for i in range(len(s)):
            self._csv.writerow([ids[int(s.camera[i])], int(s.timestamp_ns[i]), int(s.counts[i, 0]),
                                int(s.counts[i, 1]), f"{s.angles[i, 0]:.9f}",
                                f"{s.angles[i, 1]:.9f}"])

    def close(self) -> None:
        from ..config import save_studio_config

        for f in self._files:
            f.close()
        self._enc.close()
        st = self.studio
        n = len(self._rows["frame_index"])
        h, w = self._shape or (0, 0)
        header = {
            "format": FORMAT, "version": 1, "encoding": self.encoding, "num_frames": n,
            "frame_rate_hz": st.frame_rate_hz, "width": w, "height": h,
            "layout": "frame, row, column",
            "first_frame": int(self._rows["frame_index"][0]) if n else 0,
            "cameras": [{"id": i, "path": f"images/{i}.u8" if self.encoding == "raw-u8"
                         else f"images/{i}/"} for i in st.camera_ids],
        }
        (self.dir / "images.json").write_text(json.dumps(header, indent=1) + "\n")
        arrays: dict[str, Any] = {k: np.asarray(v) for k, v in self._rows.items()}
        true, nominal = st.true_cameras, st.cfg.cameras
        np.savez_compressed(
            self.dir / "truth.npz", **arrays,
            labels=np.asarray(st.labels), camera_ids=np.asarray(st.camera_ids),
            ghosts=(np.concatenate(self._ghosts) if self._ghosts else np.zeros((0, 6))),
            hot_pixels=np.concatenate(
                [np.column_stack([np.full(len(h), c), h]) for c in range(st.num_cameras)
                 for h in [st.hot_pixels(c)]]).astype(np.int32).reshape(-1, 3),
            true_intrinsics=np.array([c.intrinsics.to_core().to_params() for c in true]),
            nominal_intrinsics=np.array([c.intrinsics.to_core().to_params() for c in nominal]),
            true_head_params=np.array([c.head.to_core().to_params() for c in true]),
            nominal_head_params=np.array([c.head.to_core().to_params() for c in nominal]),
            flag_missing=FLAG_MISSING, flag_in_front=FLAG_IN_FRONT, flag_in_view=FLAG_IN_VIEW,
            flag_occluded_by_body=FLAG_OCCLUDED_BY_BODY,
            flag_occluded_by_marker=FLAG_OCCLUDED_BY_MARKER, flag_drawn=FLAG_DRAWN)
        import copy

        save_studio_config(st.cfg, self.dir / "studio.yaml")
        true_cfg = copy.deepcopy(st.cfg)
        true_cfg.cameras = copy.deepcopy(true)
        save_studio_config(true_cfg, self.dir / "studio_true.yaml")


def read_images(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """Camera id -> (F, H, W) uint8 images of a recording (memory-mapped for raw stacks)."""
    d = Path(out_dir)
    hp = d / "images.json"
    try:
        h = json.loads(hp.read_text())
    except (OSError, ValueError) as e:
        raise FileFormatError(hp, f"cannot read the image header ({e})") from None
    if h.get("format") != FORMAT or h.get("version") != 1:
        raise FileFormatError(hp, f"not a {FORMAT} v1 header")
    n, hgt, w = int(h["num_frames"]), int(h["height"]), int(h["width"])
    out: dict[str, np.ndarray] = {}
    for cam in h["cameras"]:
        p = d / cam["path"]
        if h["encoding"] == "raw-u8":
            size = p.stat().st_size if p.exists() else -1
            if size != n * hgt * w:
                raise FileFormatError(p, f"expected {n} x {hgt} x {w} = {n * hgt * w} bytes, "
                                         f"found {size}")
            out[cam["id"]] = np.memmap(p, dtype=np.uint8, mode="r", shape=(n, hgt, w))
        else:
            from PIL import Image

            files = sorted(p.glob("*.png"))
            if len(files) != n:
                raise FileFormatError(p, f"expected {n} PNG frames, found {len(files)}")
            out[cam["id"]] = np.stack([np.asarray(Image.open(f)) for f in files])
    return out


def read_truth(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of ``truth.npz`` (see the module docstring)."""
    with np.load(Path(out_dir) / "truth.npz") as z:
        return {k: z[k] for k in z.files}


def read_encoders(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """The encoder log as arrays: camera_id (N,) str, timestamp_ns, pan/tilt counts and rad."""
    p = Path(out_dir) / "encoders.csv"
    with p.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or rows[0] != ["camera_id", "timestamp_ns", "pan_counts", "tilt_counts",
                               "pan_rad", "tilt_rad"]:
        raise FileFormatError(p, "not a ptmocap encoder log (bad header)")
    body = rows[1:]
    return {
        "camera_id": np.array([r[0] for r in body]),
        "timestamp_ns": np.array([int(r[1]) for r in body], dtype=np.int64),
        "pan_counts": np.array([int(r[2]) for r in body], dtype=np.int64),
        "tilt_counts": np.array([int(r[3]) for r in body], dtype=np.int64),
        "pan_rad": np.array([float(r[4]) for r in body]),
        "tilt_rad": np.array([float(r[5]) for r in body]),
    }
