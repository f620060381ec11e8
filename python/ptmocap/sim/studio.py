"""The simulated studio seen from Python: :class:`SimulatedStudio` streams :class:`SimFrame`
objects (images, ground truth, encoder log). See the package docstring for the names."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _core
from ..config import CameraConfig, StudioConfig, head_motors
from ..errors import ConfigError
from ..io import Take, read_take
from .defaults import DEFAULT_TAKE, WALKING2_CAPSULES, WALKING2_PHYSICAL, default_take_path
from .motion import MotionSource, PlacedMotion, ResampledTake, placement_from_config

__all__ = [
    "FLAG_MISSING",
    "FLAG_IN_FRONT",
    "FLAG_IN_VIEW",
    "FLAG_OCCLUDED_BY_BODY",
    "FLAG_OCCLUDED_BY_MARKER",
    "FLAG_DRAWN",
    "EncoderSamples",
    "FrameTruth",
    "SimFrame",
    "SimulatedStudio",
    "load_motion",
]

FLAG_MISSING = _core.SIM_FLAG_MISSING
FLAG_IN_FRONT = _core.SIM_FLAG_IN_FRONT
FLAG_IN_VIEW = _core.SIM_FLAG_IN_VIEW
FLAG_OCCLUDED_BY_BODY = _core.SIM_FLAG_OCCLUDED_BY_BODY
FLAG_OCCLUDED_BY_MARKER = _core.SIM_FLAG_OCCLUDED_BY_MARKER
FLAG_DRAWN = _core.SIM_FLAG_DRAWN


@dataclass
class FrameTruth:
    """Ground truth of one frame (C cameras, M markers)."""

    points: np.ndarray  # (M, 3) float64 mm, world; NaN = missing (a gap: not drawn)
    labels: list[str]  # M marker names
    pixels: np.ndarray  # (C, M, 2) float64 px: true projection (true camera); NaN behind
    radius_px: np.ndarray  # (C, M) float64 image radius of each marker; NaN behind
    flags: np.ndarray  # (C, M) uint8 FLAG_* bits
    pan_tilt: np.ndarray  # (C, 2) float64 rad: true head angles at the frame time
    cam_from_world: np.ndarray  # (C, 4, 4) float64: true pose, point_in_cam = T @ [p, 1] (mm)
    ghosts: list[np.ndarray] = field(default_factory=list)  # C x (K, 4) [u, v, radius_px, peak_dn]

    @property
    def missing(self) -> np.ndarray:
        """(C, M) bool: no position in this frame."""
        return (self.flags & FLAG_MISSING) != 0

    @property
    def in_front(self) -> np.ndarray:
        return (self.flags & FLAG_IN_FRONT) != 0

    @property
    def in_view(self) -> np.ndarray:
        """(C, M) bool: in front, in the lens's valid field and centre inside the image."""
        return (self.flags & FLAG_IN_VIEW) != 0

    @property
    def occluded_by_body(self) -> np.ndarray:
        return (self.flags & FLAG_OCCLUDED_BY_BODY) != 0

    @property
    def occluded_by_marker(self) -> np.ndarray:
        return (self.flags & FLAG_OCCLUDED_BY_MARKER) != 0

    @property
    def occluded(self) -> np.ndarray:
        """(C, M) bool: in view but hidden (by the body or a nearer marker)."""
        return (self.flags & (FLAG_OCCLUDED_BY_BODY | FLAG_OCCLUDED_BY_MARKER)) != 0

    @property
    def drawn(self) -> np.ndarray:
        """(C, M) bool: rendered into the image."""
        return (self.flags & FLAG_DRAWN) != 0


@dataclass
class EncoderSamples:
    """Encoder readings logged (at ``simulation.encoder_rate_hz``) up to this frame's time."""

    camera: np.ndarray  # (N,) int32 camera index
    timestamp_ns: np.ndarray  # (N,) int64
    counts: np.ndarray  # (N, 2) int64 pan, tilt counts
    angles: np.ndarray  # (N, 2) float64 rad (counts converted)

    def __len__(self) -> int:
        return int(self.timestamp_ns.shape[0])


@dataclass
class SimFrame:
    """One genlocked frame of every camera."""

    index: int  # k
    timestamp_ns: int  # t_k = k / frame_rate (mid-exposure)
    image_stack: np.ndarray  # (C, H, W) uint8
    truth: FrameTruth
    encoder_counts: np.ndarray  # (C, 2) int64 pan/tilt counts latched at t_k
    encoder_angles: np.ndarray  # (C, 2) float64 rad, the same converted
    encoder_samples: EncoderSamples
    camera_ids: list[str]

    @property
    def images(self) -> list[np.ndarray]:
        """C (H, W) uint8 images (views of ``image_stack``)."""
        return list(self.image_stack)


def _resolve(path: str, cfg: StudioConfig) -> Path:
    p = Path(path)
    if not p.is_absolute() and cfg.source:
        q = Path(cfg.source).parent / p
        if q.exists():
            return q
    return p


def load_motion(cfg: StudioConfig, take: None | str | Path | Take = None
                ) -> tuple[PlacedMotion, list[tuple[list[str], list[str], float]]]:
    """The placed motion and the body capsules of ``cfg.simulation.motion``.

    ``take`` overrides ``simulation.motion.take`` (a path, or a Take already read).
    """
    m = cfg.simulation.motion
    is_default = False
    if isinstance(take, Take):
        t = take
    else:
        path = take if take is not None else m.take
        if not path:
            path, is_default = default_take_path(), True
        else:
            path = _resolve(str(path), cfg)
            is_default = Path(path).name == DEFAULT_TAKE
        t = read_take(path)
    markers = m.markers
    if markers is None:
        markers = [x for x in WALKING2_PHYSICAL if x in t.labels] if is_default else None
    src = ResampledTake(t, markers=markers, up_axis=m.up_axis, trim_empty=m.trim_empty,
                        start_s=m.start_s)
    if m.capsules is not None:
        caps = [(list(c.a), list(c.b), c.radius_mm) for c in m.capsules]
    else:
        caps = WALKING2_CAPSULES if is_default else []
    for i, (a, b, _) in enumerate(caps):
        unknown = [n for n in (*a, *b) if n not in src.labels]
        if unknown:
            raise ConfigError(f"simulation.motion.capsules[{i}]",
                              f"markers {unknown} are not among the rendered markers")
    return PlacedMotion(src, placement_from_config(m)), caps


def _studio_options(cfg: StudioConfig) -> _core.SimStudioOptions:
    s, r = cfg.simulation, cfg.simulation.render
    o = _core.SimStudioOptions()
    o.frame_rate_hz = cfg.frame_rate_hz
    o.exposure_us = r.exposure_us
    o.marker_diameter_mm = r.marker_diameter_mm
    o.peak_dn_at_reference = r.peak_dn_at_reference
    o.reference_distance_mm = r.reference_distance_mm
    o.marker_occlusion = r.marker_occlusion
    o.encoder_rate_hz = s.encoder_rate_hz
    o.random_ghosts_per_frame = r.random_ghosts_per_frame
    o.ghost_radius_px = r.ghost_radius_px
    o.ghost_peak_dn = r.ghost_peak_dn
    ids = [c.id for c in cfg.cameras]
    ghosts = []
    for i, g in enumerate(r.fixed_ghosts):
        if g.camera and g.camera not in ids:
            raise ConfigError(f"simulation.render.fixed_ghosts[{i}].camera",
                              f"no camera '{g.camera}' (cameras: {ids})")
        ghosts.append(_core.FixedGhost(ids.index(g.camera) if g.camera else -1, g.u, g.v,
                                       g.radius_px, g.peak_dn))
    o.fixed_ghosts = ghosts
    ro = _core.RenderOptions()
    ro.background_dn = r.background_dn
    ro.read_noise_dn = r.read_noise_dn
    ro.edge_width_px = r.edge_width_px
    ro.edge_steps = r.edge_steps
    ro.motion_blur_samples = r.motion_blur_samples
    ro.hot_pixel_fraction = r.hot_pixel_fraction
    ro.hot_pixel_dn = r.hot_pixel_dn
    o.render = ro
    o.seed = s.seed & 0xFFFFFFFFFFFFFFFF
    try:
        o.check()
    except ValueError as e:
        raise ConfigError("simulation.render", str(e), cfg.source) from None
    return o


class SimulatedStudio:
    """The studio's cameras as the simulator's truth, filming a motion.

    Parameters
    ----------
    cfg : StudioConfig
        Cameras (nominal), ``simulation`` (truth errors, motors, renderer, motion, tracking).
    motion : None, path, Take or MotionSource
        None: ``simulation.motion.take`` (default: the shipped walking take); a path or a
        :class:`~ptmocap.io.Take`: resampled and placed as ``simulation.motion`` says; any
        object with ``labels``, ``duration_s`` and ``positions(times)`` (e.g. a
        :class:`~ptmocap.sim.scenes.PolyhedraScene`): used as is.
    tracking : {"follow", "home", "external"}, optional
        Overrides ``simulation.tracking``.
    capsules : list of (end A names, end B names, radius mm), optional
        Overrides the body capsules.
    """

    def __init__(self, cfg: StudioConfig,
                 motion: None | str | Path | Take | MotionSource = None,
                 tracking: str | None = None,
                 capsules: Sequence[tuple[Sequence[str], Sequence[str], float]] | None = None
                 ) -> None:
        self.cfg = cfg
        self.frame_rate_hz = cfg.frame_rate_hz
        self.tracking = tracking or cfg.simulation.tracking
        if self.tracking not in ("follow", "home", "external"):
            raise ValueError(f"tracking must be follow, home or external, got {self.tracking!r}")
        self.motion: MotionSource
        if motion is None or isinstance(motion, (str, Path, Take)):
            self.motion, caps = load_motion(cfg, motion)
        else:
            self.motion, caps = motion, []
        if capsules is not None:
            caps = [(list(a), list(b), float(r)) for a, b, r in capsules]
        self.labels: list[str] = list(self.motion.labels)
        self.capsules = caps
        self.true_cameras: list[CameraConfig] = cfg.true_cameras()
        self.camera_ids = [c.id for c in cfg.cameras]
        self._nominal = cfg.nominal_cameras()
        home = np.array([c.home for c in cfg.cameras], dtype=np.float64).reshape(-1, 2)
        motors = []
        for c in cfg.cameras:
            h = c.head
            motors.append(head_motors(cfg.simulation, h))
        core_caps = []
        for a, b, r in caps:
            core_caps.append(_core.Capsule([self.labels.index(n) for n in a],
                                           [self.labels.index(n) for n in b], r))
        self._core = _core.SimStudio([c.to_core() for c in self.true_cameras], motors, home,
                                     _studio_options(cfg), core_caps)
        self._aim = home.copy()
        self._next = 0
        self._block: tuple[int, np.ndarray] = (-1, np.zeros((0, 3, 0, 3)))
        blur = cfg.simulation.render.motion_blur_samples > 1
        self._half_exposure_s = 0.5e-6 * cfg.simulation.render.exposure_us if blur else 0.0

    # -- properties ---------------------------------------------------------------------------
    @property
    def num_cameras(self) -> int:
        return len(self.camera_ids)

    @property
    def num_frames(self) -> int:
        """Frames of the motion at the frame rate (t_k <= the motion's duration)."""
        return int(math.floor(self.motion.duration_s * self.frame_rate_hz + 1e-9)) + 1

    @property
    def next_frame(self) -> int:
        return self._next

    def hot_pixels(self, camera: int) -> np.ndarray:
        """(K, 2) int32 [u, v] of the hot pixels of camera index ``camera`` (fixed by the
        seed; empty unless ``simulation.render.hot_pixel_fraction`` > 0)."""
        return self._core.hot_pixels(camera)

    def timestamp_ns(self, k: int) -> int:
        return int(self._core.frame_timestamp_ns(k))

    def nominal_cameras(self) -> list[_core.Camera]:
        """The configured (nominal) cameras, what the pipeline starts from."""
        return self.cfg.nominal_cameras()

    # -- commands -----------------------------------------------------------------------------
    def set_targets(self, pan_tilt: np.ndarray) -> None:
        """Commands every head to (pan, tilt) rad, (C, 2) (NaN rows: no change)."""
        pt = np.asarray(pan_tilt, dtype=np.float64).reshape(self.num_cameras, 2)
        for c, (p, t) in enumerate(pt):
            if np.isfinite(p) and np.isfinite(t):
                self._core.set_target(c, float(p), float(t))

    def _follow(self, points: np.ndarray) -> None:
        ok = np.isfinite(points[:, 0])
        if not ok.any():
            return
        centroid = points[ok].mean(axis=0)
        for c, cam in enumerate(self._nominal):
            aim = cam.head.aim_at(centroid, self._aim[c, 0], self._aim[c, 1], 1e-9)
            if aim.ok:
                self._aim[c] = (aim.pan, aim.tilt)
                self._core.set_target(c, aim.pan, aim.tilt)

    # -- frames -------------------------------------------------------------------------------
    _BLOCK = 256

    def _points(self, k: int) -> np.ndarray:
        """(3, M, 3) positions at t_k, t_k - e/2, t_k + e/2, evaluated in blocks of frames."""
        k0, pts = self._block
        if not (0 <= k - k0 < pts.shape[0]):
            k0 = k
            t = (k0 + np.arange(self._BLOCK)) / self.frame_rate_hz
            h = self._half_exposure_s
            times = np.concatenate([t, t - h, t + h]) if h > 0.0 else t
            p = self.motion.positions(times).reshape(-1, self._BLOCK, len(self.labels), 3)
            pts = np.ascontiguousarray(np.swapaxes(p, 0, 1))  # (B, 1 or 3, M, 3)
            self._block = (k0, pts)
        return pts[k - k0]

    def render(self, k: int) -> SimFrame:
        """Renders frame k (k must increase from call to call: the motors run forward)."""
        p = self._points(k)
        points = p[0]
        if self.tracking == "follow":
            self._follow(points)
        if self._half_exposure_s > 0.0:
            d = self._core.render_frame(k, points, p[1], p[2])
        else:
            d = self._core.render_frame(k, points)
        self._next = k + 1
        T = np.zeros((self.num_cameras, 4, 4))
        T[:, :3, :3] = d.cam_from_world_rotation
        T[:, :3, 3] = d.cam_from_world_translation
        T[:, 3, 3] = 1.0
        truth = FrameTruth(points=d.points, labels=self.labels, pixels=d.pixels,
                           radius_px=d.radius_px, flags=d.flags, pan_tilt=d.pan_tilt,
                           cam_from_world=T, ghosts=list(d.ghosts))
        cam, ts, counts, angles = d.encoder_log
        return SimFrame(index=k, timestamp_ns=int(d.timestamp_ns), image_stack=d.images,
                        truth=truth, encoder_counts=d.encoder_counts,
                        encoder_angles=d.encoder_angles,
                        encoder_samples=EncoderSamples(cam, ts, counts, angles),
                        camera_ids=self.camera_ids)

    def frames(self, n: int | None = None) -> Iterator[SimFrame]:
        """Yields the next ``n`` frames (default: to the end of the motion), stopping early at
        the end of the motion."""
        stop = self.num_frames if n is None else min(self.num_frames, self._next + int(n))
        for k in range(self._next, stop):
            yield self.render(k)
