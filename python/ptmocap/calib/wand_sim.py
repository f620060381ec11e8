"""A wand wave and an L-frame filmed by the simulated studio (issue 27): rendered 8-bit images,
the project's extractor, centroid frames out, with the simulator's truth beside them.

The heads stay at home (``tracking="home"``): the cameras are fixed at their home orientation,
which is what the wand calibration calibrates. The wand follows a smooth Lissajous path through
the volume the home views share while its direction sweeps the sphere, so every camera sees it
at many depths, image positions and foreshortenings.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import StudioConfig
from ..extract import MarkerExtractor
from ..reconstruct import CameraObservation, CentroidFrame
from ..sim import SimulatedStudio
from .wand import DEFAULT_FLOOR_FRAME_MM, DEFAULT_WAND_MM

__all__ = [
    "FloorFrameScene",
    "SimulatedWave",
    "WandDance",
    "film_floor_frame",
    "film_wave",
    "moved_config",
]


class WandDance:
    """Motion source: a wand of ``offsets_mm`` waved for ``duration_s`` around ``centre_mm``.

    The wand's middle follows x = a_x sin(w_x t + p_x), ... (incommensurate w, amplitudes
    ``half_size_mm``); its direction is (sin th cos ph, sin th sin ph, cos th) with th and ph
    turning slowly, so it covers all orientations over the wave.
    """

    def __init__(
        self,
        offsets_mm: Sequence[float] = DEFAULT_WAND_MM,
        duration_s: float = 60.0,
        centre_mm: Sequence[float] = (0.0, 0.0, 1000.0),
        half_size_mm: Sequence[float] = (900.0, 900.0, 700.0),
        seed: int = 1,
    ) -> None:
        self.offsets_mm = np.asarray(offsets_mm, dtype=np.float64)
        self.labels = [f"wand{k}" for k in range(len(self.offsets_mm))]
        self._duration = float(duration_s)
        self.centre = np.asarray(centre_mm, dtype=np.float64)
        self.half = np.asarray(half_size_mm, dtype=np.float64)
        rng = np.random.default_rng(seed)
        self._w = 2 * np.pi * np.array([0.071, 0.053, 0.113]) * rng.uniform(0.9, 1.1, 3)
        self._p = rng.uniform(0, 2 * np.pi, 3)
        self._wa = 2 * np.pi * np.array([0.17, 0.041]) * rng.uniform(0.9, 1.1, 2)

    @property
    def duration_s(self) -> float:
        return self._duration

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        t = np.asarray(times_s, dtype=np.float64)[:, None]
        mid = self.centre + self.half * np.sin(self._w * t + self._p)
        th = 0.5 * np.pi + 0.45 * np.pi * np.sin(self._wa[0] * t[:, 0])
        ph = self._wa[1] * t[:, 0] * 2 * np.pi
        d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
        s = self.offsets_mm - 0.5 * (self.offsets_mm[0] + self.offsets_mm[-1])
        return mid[:, None, :] + s[None, :, None] * d[:, None, :]


class FloorFrameScene:
    """Motion source: the L-frame's markers lying still on the floor (world mm)."""

    def __init__(
        self,
        points_mm: Sequence[Sequence[float]] = DEFAULT_FLOOR_FRAME_MM,
        duration_s: float = 1.0,
        marker_lift_mm: float = 7.0,
    ) -> None:
        self.points = np.asarray(points_mm, dtype=np.float64).copy()
        self.points[:, 2] += marker_lift_mm  # the sphere centres sit one radius above the floor
        self.labels = [f"floor{k}" for k in range(len(self.points))]
        self._duration = float(duration_s)

    @property
    def duration_s(self) -> float:
        return self._duration

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        n = len(np.asarray(times_s))
        return np.broadcast_to(self.points, (n, len(self.points), 3)).copy()


@dataclass
class SimulatedWave:
    """Centroid frames of a filmed wave with the truth."""

    frames: list[CentroidFrame]
    camera_ids: list[str]
    true_cameras: list  # _core.Camera at the home angles (the simulator's truth)
    true_cam_from_world: np.ndarray  # (C, 4, 4) at the first frame
    noise_floor_px: dict[str, float]  # per camera: RMS per coordinate, extracted - true, px
    num_images: int


def _extract_frames(
    studio: SimulatedStudio, ks: Sequence[int], progress: Callable[[int, int], None] | None
):
    C = studio.num_cameras
    ex = [MarkerExtractor() for _ in range(C)]
    frames: list[CentroidFrame] = []
    err: list[list[np.ndarray]] = [[] for _ in range(C)]
    first_T = None
    for n, k in enumerate(ks):
        fr = studio.render(k)
        if first_T is None:
            first_T = fr.truth.cam_from_world.copy()
        obs = []
        for c, img in enumerate(fr.images):
            b = ex[c].extract(img)
            # The heads' genlocked encoder readings (what a real system records).
            pan, tilt = (float(v) for v in fr.encoder_angles[c])
            obs.append(CameraObservation(fr.camera_ids[c], b.xy.copy(), pan, tilt, flags=b.flags))
            # Extraction error: each drawn marker's nearest blob within 1 px.
            drawn = fr.truth.drawn[c]
            tp = fr.truth.pixels[c][drawn]
            if len(tp) and len(b.xy):
                d = np.linalg.norm(b.xy[None, :, :] - tp[:, None, :], axis=2)
                j = d.argmin(axis=1)
                ok = d[np.arange(len(tp)), j] < 1.0
                err[c].append(b.xy[j[ok]] - tp[ok])
        frames.append(CentroidFrame(k, fr.timestamp_ns, obs))
        if progress:
            progress(n + 1, len(ks))
    floor = {}
    for c, cid in enumerate(studio.camera_ids):
        e = np.concatenate(err[c]) if err[c] else np.zeros((0, 2))
        floor[cid] = float(np.sqrt(np.mean(e**2))) if len(e) else float("nan")
    return frames, floor, first_T


def film_wave(
    cfg: StudioConfig,
    duration_s: float = 60.0,
    every: int = 10,
    offsets_mm: Sequence[float] = DEFAULT_WAND_MM,
    seed: int = 1,
    progress: Callable[[int, int], None] | None = None,
    tracking: str = "home",
) -> SimulatedWave:
    """Renders every ``every``-th frame of a wand wave of ``duration_s`` and extracts it.
    ``tracking="follow"``: the heads follow the wand (pan-tilt calibration), else they hold
    home (fixed cameras)."""
    studio = SimulatedStudio(
        cfg, WandDance(offsets_mm, duration_s, seed=seed), tracking=tracking, capsules=[]
    )
    ks = list(range(0, studio.num_frames, max(1, int(every))))
    frames, floor, T = _extract_frames(studio, ks, progress)
    true = [c.to_core() for c in studio.true_cameras]
    return SimulatedWave(
        frames, list(studio.camera_ids), true, T, floor, len(ks) * studio.num_cameras
    )


def film_floor_frame(
    cfg: StudioConfig,
    points_mm: Sequence[Sequence[float]] = DEFAULT_FLOOR_FRAME_MM,
    num_frames: int = 8,
) -> tuple[list[CentroidFrame], np.ndarray]:
    """``num_frames`` centroid frames of the L-frame lying on the floor, and the true marker
    centres (M, 3) mm (the sphere centres, one radius above the given floor points)."""
    scene = FloorFrameScene(points_mm, duration_s=num_frames / cfg.frame_rate_hz)
    studio = SimulatedStudio(cfg, scene, tracking="home", capsules=[])
    frames, _, _ = _extract_frames(studio, list(range(num_frames)), None)
    return frames, scene.points


def moved_config(
    cfg: StudioConfig,
    camera_id: str,
    shift_mm: Sequence[float] = (2.0, 0.0, 0.0),
    turn_deg: Sequence[float] = (0.0, 0.0, 0.1),
) -> StudioConfig:
    """A copy of ``cfg`` whose camera ``camera_id`` has been knocked: its head base shifted by
    ``shift_mm`` and turned by the angle-axis ``turn_deg`` (the simulator's truth moves by the
    same amount, as its seeded errors are added to the configured values)."""
    out = copy.deepcopy(cfg)
    cam = out.camera(camera_id)
    b = cam.head.base
    b.translation_mm = [float(v) + float(s) for v, s in zip(b.translation_mm, shift_mm)]
    # Compose the turn with the base rotation (world_from_base' = Turn * world_from_base).
    from .wand import _rotmat, _rotvec

    R = _rotmat(np.radians(turn_deg)) @ _rotmat(np.radians(b.rotation_deg))
    b.rotation_deg = [math.degrees(v) for v in _rotvec(R)]
    return out
