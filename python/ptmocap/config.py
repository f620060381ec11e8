"""The studio configuration: cameras (intrinsics, pan-tilt head DH chain, joint limits, motor
driver), the simulated studio, pipeline settings and outputs, from one YAML file.

Units in the file: millimetres (``_mm``), degrees (``_deg``), pixels (``alpha``, ``cx``, ``cy``).
In memory (and in C++) angles are radians. Rotations are angle-axis vectors whose length is the
angle (in the file, in degrees). See ``python/ptmocap/data/studio.yaml`` for the documented
default: six pan-tilt cameras on a 3 m ceiling around a 5 m x 5 m floor.

Every error names its key path::

    cameras[2].head.pan.a_mm: expected a number, got 'abc'
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np
import yaml

from . import _core
from ._schema import check, dump_dataclass, length, load_dataclass
from .errors import ConfigError
from .io.atomic import atomic_path

__all__ = [
    "StudioConfig",
    "CameraConfig",
    "IntrinsicsConfig",
    "HeadConfig",
    "DhLinkConfig",
    "PoseConfig",
    "DriverConfig",
    "SimulationConfig",
    "SimTruthConfig",
    "SimMotionConfig",
    "SimCapsuleConfig",
    "SimRenderConfig",
    "SimGhostConfig",
    "head_motors",
    "PipelineConfig",
    "OutputsConfig",
    "BOUND_SECTIONS",
    "load_studio_config",
    "save_studio_config",
    "default_config_path",
]

_positive = check(lambda v: v > 0, "must be > 0")
# Seeds are unsigned 64-bit in C++ and numpy's generators.
_seed = dict(check(lambda v: 0 <= v < 2**64, "must be in 0..2**64-1"), wide_int=True)


@dataclass
class IntrinsicsConfig:
    alpha: float = field(metadata=_positive)  # focal length in px, alpha = f * k (paper eq. 7)
    cx: float = 255.5  # principal point, px
    cy: float = 255.5
    k1: float = 0.0  # radial distortion
    k2: float = 0.0
    p1: float = 0.0  # tangential distortion
    p2: float = 0.0
    width: int = field(default=512, metadata=_positive)  # px
    height: int = field(default=512, metadata=_positive)

    def _validate(self, path: str, source: Any) -> None:
        if not (0 <= self.cx <= self.width and 0 <= self.cy <= self.height):
            raise ConfigError(f"{path}.cx", f"principal point ({self.cx}, {self.cy}) is outside "
                              f"the {self.width}x{self.height} image", source)

    def to_core(self) -> _core.Intrinsics:
        c = _core.Intrinsics()
        for k in ("alpha", "cx", "cy", "k1", "k2", "p1", "p2", "width", "height"):
            setattr(c, k, getattr(self, k))
        return c

    @staticmethod
    def from_core(c: _core.Intrinsics) -> "IntrinsicsConfig":
        return IntrinsicsConfig(**{k: getattr(c, k) for k in
                                   ("alpha", "cx", "cy", "k1", "k2", "p1", "p2", "width",
                                    "height")})


@dataclass
class PoseConfig:
    rotation_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0],
                                      metadata=length(3))  # angle-axis, |v| = angle in degrees
    translation_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0],
                                        metadata=length(3))


@dataclass
class DhLinkConfig:
    theta_offset_deg: float = 0.0  # encoder offset: joint angle reported as zero
    alpha_deg: float = 0.0  # twist about the previous x axis
    d_mm: float = 0.0  # offset along the joint axis
    a_mm: float = 0.0  # offset along the previous x axis


def _limits_ok(v: list[float]) -> bool:
    return v[0] < v[1]


@dataclass
class HeadConfig:
    base: PoseConfig  # world_from_base (O_0): z axis = pan axis
    pan: DhLinkConfig
    tilt: DhLinkConfig
    mount: PoseConfig  # tilt_from_cam
    pan_limits_deg: list[float] = field(
        default_factory=lambda: [-170.0, 170.0],
        metadata=check(_limits_ok, "joint limits reversed: need [min, max] with min < max", 2))
    tilt_limits_deg: list[float] = field(
        default_factory=lambda: [-10.0, 85.0],
        metadata=check(_limits_ok, "joint limits reversed: need [min, max] with min < max", 2))

    def to_core(self) -> _core.PanTiltHead:
        h = _core.PanTiltHead()
        d = math.radians
        h.base_rotation = np.radians(self.base.rotation_deg)
        h.base_translation = np.asarray(self.base.translation_mm, dtype=float)
        h.pan = _core.DhLink(d(self.pan.theta_offset_deg), d(self.pan.alpha_deg), self.pan.d_mm,
                             self.pan.a_mm)
        h.tilt = _core.DhLink(d(self.tilt.theta_offset_deg), d(self.tilt.alpha_deg),
                              self.tilt.d_mm, self.tilt.a_mm)
        h.mount_rotation = np.radians(self.mount.rotation_deg)
        h.mount_translation = np.asarray(self.mount.translation_mm, dtype=float)
        h.pan_limits = _core.JointLimits(d(self.pan_limits_deg[0]), d(self.pan_limits_deg[1]))
        h.tilt_limits = _core.JointLimits(d(self.tilt_limits_deg[0]), d(self.tilt_limits_deg[1]))
        return h

    @staticmethod
    def from_core(h: _core.PanTiltHead) -> "HeadConfig":
        deg = math.degrees

        def link(k: _core.DhLink) -> DhLinkConfig:
            return DhLinkConfig(deg(k.theta_offset), deg(k.alpha), k.d, k.a)

        return HeadConfig(
            base=PoseConfig([float(v) for v in np.degrees(h.base_rotation)],
                            [float(v) for v in h.base_translation]),
            pan=link(h.pan),
            tilt=link(h.tilt),
            mount=PoseConfig([float(v) for v in np.degrees(h.mount_rotation)],
                             [float(v) for v in h.mount_translation]),
            pan_limits_deg=[deg(h.pan_limits.min), deg(h.pan_limits.max)],
            tilt_limits_deg=[deg(h.tilt_limits.min), deg(h.tilt_limits.max)],
        )


@dataclass
class DriverConfig:
    # tcp / rtu: Modbus TCP or RTU; sim: Modbus TCP to a simulated driver on 127.0.0.1; none: no
    # pan-tilt head, the camera is fixed at home_deg (its calibrated head at those angles) and
    # its frames are reconstructed from that pose (live sources: genicam, v4l2).
    protocol: str = field(default="tcp", metadata=check(
        lambda v: v in ("tcp", "rtu", "sim", "none"), "must be tcp, rtu, sim or none"))
    host: str = "127.0.0.1"  # Modbus TCP
    port: int = field(default=5020, metadata=check(lambda v: 0 < v < 65536, "must be 1..65535"))
    serial_device: str = ""  # Modbus RTU, e.g. /dev/ttyUSB0
    baud: int = 115200
    pan_unit: int = 1  # Modbus unit ids of the two axes
    tilt_unit: int = 2
    register_map: str = "default"  # name of a register map in the `register_maps` section
    parity: str = field(default="N", metadata=check(lambda v: v in ("N", "E", "O"),
                                                    "must be N, E or O"))  # Modbus RTU
    data_bits: int = field(default=8, metadata=check(lambda v: 5 <= v <= 8, "must be 5..8"))
    stop_bits: int = field(default=1, metadata=check(lambda v: v in (1, 2), "must be 1 or 2"))
    response_timeout_ms: float = field(default=20.0, metadata=check(
        lambda v: 0 < v <= 60000, "must be in (0, 60000]"))  # wait for an answer
    retries: int = field(default=1, metadata=check(lambda v: 0 <= v <= 100,
                                                   "must be 0..100"))  # re-sends after a timeout


@dataclass
class CameraConfig:
    id: str = field(metadata=check(lambda v: bool(v.strip()), "must not be empty"))
    intrinsics: IntrinsicsConfig
    head: HeadConfig
    home_deg: list[float] = field(default_factory=lambda: [0.0, 45.0],
                                  metadata=length(2))  # (pan, tilt) at start
    driver: DriverConfig = field(default_factory=DriverConfig)
    # Where the images come from when --source is not given: sim (the simulated studio) or
    # genicam (the `genicam` block); every camera must say the same.
    source: str = field(default="sim", metadata=check(lambda v: v in ("sim", "genicam"),
                                                      "must be sim or genicam"))
    # The `genicam` block: the C++ ptm::camera::GenicamOptions itself (`ptmocap config show`).
    genicam: _core.GenicamOptions = field(default_factory=_core.GenicamOptions)

    @property
    def home(self) -> tuple[float, float]:
        """Home (pan, tilt) in radians."""
        return math.radians(self.home_deg[0]), math.radians(self.home_deg[1])

    def to_core(self) -> _core.Camera:
        cam = _core.Camera(self.id, self.intrinsics.to_core(), self.head.to_core())
        cam.set_angles(*self.home)
        return cam


@dataclass
class SimTruthConfig:
    """How the simulator's true cameras differ from the nominal ones (seeded)."""

    seed: int = field(default=2002, metadata=_seed)
    dh_sigma_mm: float = 1.5  # sigma of every DH / pose translation error
    dh_sigma_deg: float = 0.15  # sigma of every DH / pose angle error
    alpha_sigma_px: float = 4.0  # focal length error
    principal_point_sigma_px: float = 2.0
    k1: float = -0.12  # true radial distortion (the nominal lens model has none)
    k2: float = 0.03
    tangential_sigma: float = 2e-4


def _one_of(*names: str) -> dict:
    return check(lambda v: v in names, "must be one of " + ", ".join(names))


_nonneg = check(lambda v: v >= 0, "must be >= 0")


@dataclass
class SimGhostConfig:
    """A ghost reflection at a fixed image position."""

    camera: str = ""  # camera id; "" = every camera
    u: float = 0.0  # px
    v: float = 0.0  # px
    radius_px: float = field(default=2.0, metadata=_positive)
    peak_dn: float = field(default=150.0, metadata=_nonneg)


@dataclass
class SimRenderConfig:
    """Sensor and marker image model (``ptmocap._core.SimStudioOptions``)."""

    background_dn: float = field(default=6.0, metadata=check(lambda v: 0 <= v <= 255,
                                                             "must be in [0, 255]"))
    read_noise_dn: float = field(default=2.0, metadata=_nonneg)  # Gaussian sigma, DN
    marker_diameter_mm: float = field(default=14.0, metadata=_positive)
    peak_dn_at_reference: float = field(default=200.0, metadata=_positive)  # falls as 1/d^2
    reference_distance_mm: float = field(default=3000.0, metadata=_positive)
    edge_width_px: float = field(default=0.5, metadata=_nonneg)  # soft-edge ramp width
    edge_steps: int = field(default=3, metadata=check(lambda v: 1 <= v <= 16, "must be 1..16"))
    exposure_us: float = field(default=1000.0, metadata=_positive)
    motion_blur_samples: int = field(default=1, metadata=check(lambda v: 1 <= v <= 64,
                                                               "must be 1..64"))  # 1 = off
    marker_occlusion: bool = True  # hide markers behind nearer markers
    hot_pixel_fraction: float = field(default=0.0, metadata=check(lambda v: 0 <= v <= 0.01,
                                                                  "must be in [0, 0.01]"))
    hot_pixel_dn: float = 200.0
    random_ghosts_per_frame: float = field(default=0.0, metadata=_nonneg)  # per camera, Poisson
    ghost_radius_px: float = field(default=1.5, metadata=_positive)
    ghost_peak_dn: float = field(default=120.0, metadata=_nonneg)
    fixed_ghosts: list[SimGhostConfig] = field(default_factory=list)


@dataclass
class SimCapsuleConfig:
    """A body capsule for occlusion: ends are the means of the named markers."""

    a: list[str] = field(metadata=check(lambda v: len(v) > 0, "needs at least one marker"))
    b: list[str] = field(metadata=check(lambda v: len(v) > 0, "needs at least one marker"))
    radius_mm: float = field(metadata=_positive)


@dataclass
class SimMotionConfig:
    """The subject: a real take, resampled to the frame rate and placed on the floor."""

    take: str = ""  # C3D/TRC path (relative to this file); "" = the shipped walking take
    markers: Optional[list[str]] = None  # markers to render; absent = the take's physical set
    up_axis: str = field(default="z", metadata=_one_of("z", "y"))  # the take's vertical axis
    trim_empty: bool = True  # start at the first frame where any marker is present
    start_s: float = field(default=0.0, metadata=_nonneg)  # then skip this much of the take
    recentre: bool = True  # put the take's mean floor position at the floor centre
    yaw_deg: float = 0.0  # turn the take about the vertical through that centre
    offset_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0], metadata=length(3))
    placement: str = field(default="in_place", metadata=_one_of("in_place", "path"))
    path_mm: list[list[float]] = field(default_factory=list)  # [[x, y], ...] waypoints (path)
    path_speed_mm_s: float = field(default=1000.0, metadata=_positive)
    capsules: Optional[list[SimCapsuleConfig]] = None  # absent = default of the shipped take


@dataclass
class SimulationConfig:
    seed: int = field(default=1, metadata=_seed)  # renderer / noise / motion seed
    truth: SimTruthConfig = field(default_factory=SimTruthConfig)
    # Who aims the heads: follow (the simulator aims the nominal heads at the true markers'
    # centroid, an oracle tracker), home (heads stay at home), external (the caller commands).
    tracking: str = field(default="follow", metadata=_one_of("follow", "home", "external"))
    encoder_rate_hz: float = field(default=1000.0, metadata=_nonneg)  # encoder log, 0 = none
    # Direct-drive axes: the C++ ptm::sim::MotorAxisOptions itself (keys in ms, %, deg; `ptmocap
    # config show` lists them). The studio's defaults: 460 deg/s, 17000 deg/s^2, tilt imbalance.
    pan_motor: _core.MotorAxisOptions = field(default_factory=lambda: _core.MotorAxisOptions(
        max_velocity_deg_s=460.0, max_acceleration_deg_s2=17000.0))
    tilt_motor: _core.MotorAxisOptions = field(default_factory=lambda: _core.MotorAxisOptions(
        max_velocity_deg_s=460.0, max_acceleration_deg_s2=17000.0, load_torque_nm=0.3))
    render: SimRenderConfig = field(default_factory=SimRenderConfig)
    motion: SimMotionConfig = field(default_factory=SimMotionConfig)


def head_motors(sim: SimulationConfig, head: HeadConfig) -> tuple[Any, Any]:
    """The (pan, tilt) motor options of one head: the simulation's axes with their soft limits
    narrowed to the head's joint limits."""
    out = []
    for motor, (lo, hi) in ((sim.pan_motor, head.pan_limits_deg),
                            (sim.tilt_motor, head.tilt_limits_deg)):
        m = copy.copy(motor)
        m.min_angle_rad = max(m.min_angle_rad, math.radians(lo))
        m.max_angle_rad = min(m.max_angle_rad, math.radians(hi))
        out.append(m)
    return out[0], out[1]


@dataclass
class PipelineConfig:
    queue_depth: int = field(default=8, metadata=_positive)  # frames per bounded queue
    late_frame_ms: float = field(default=20.0, metadata=_positive)  # a camera later than this is left out
    every_frame: bool = False  # process every frame late instead of dropping at the input
    # Longest wait for a head-encoder sample after a frame's exposure, so that the head pose is
    # interpolated; 0 extrapolates from the samples so far (lowest latency; error <= |q''| dt^2 / 2).
    encoder_wait_ms: float = field(default=5.0, metadata=check(lambda v: 0 <= v <= 100, "must be in [0, 100]"))


@dataclass
class OutputsConfig:
    take_dir: str = "takes"  # where recordings go
    flush_every_frames: int = field(default=262, metadata=_positive)
    # On a write error (disk full, I/O error): stop the studio (keeps the take and makes the
    # failure impossible to miss), or continue streaming without recording.
    on_record_error: str = field(default="stop", metadata=check(
        lambda v: v in ("stop", "continue"), "must be stop or continue"))
    stream: bool = True  # serve the QTM real-time protocol (settings: the `stream` section)
    report_json: str = ""  # also write the end-of-run figures as JSON here ("" = no)


@dataclass
class SkeletonConfig:
    """The studio's live skeleton stage (docs/skeleton.md): joint angles and segment poses every
    frame from the labeled parts, served as the QTM RT Skeleton component."""
    # On when the body model has jointed links (a model without joints: the stage is off, said
    # at start); false: off.
    enabled: bool = True
    root: str = ""  # root part; "" = pelvis if there is one, else the part with the most links
    # Hinge bones (child part names), their axes fitted by SARA on the motion's take; null = by
    # name (knees and elbows: shank, forearm, ...), [] = none.
    hinges: Optional[list[str]] = None


@dataclass
class StudioInfo:
    name: str = "studio"
    frame_rate_hz: float = field(default=262.0, metadata=_positive)
    floor_size_mm: list[float] = field(default_factory=lambda: [5000.0, 5000.0],
                                       metadata=length(2))
    ceiling_height_mm: float = field(default=3000.0, metadata=_positive)


@dataclass
class StudioConfig:
    studio: StudioInfo
    cameras: list[CameraConfig]
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)
    # The stages' own options: each section is the C++ struct itself (its fields, docs, defaults
    # and check() live in C++ and its one binding; `ptmocap config show` lists them all).
    extract: _core.ExtractOptions = field(default_factory=_core.ExtractOptions)
    reconstruct: _core.ReconstructOptions = field(default_factory=_core.ReconstructOptions)
    # The studio labels with every core unless told (num_threads 0), the one default it changes.
    label: _core.LabelerOptions = field(default_factory=lambda: _core.LabelerOptions(num_threads=0))
    stream: _core.StreamServerOptions = field(default_factory=_core.StreamServerOptions)
    # The heads' tracking controller (real and Modbus-simulated heads; keys in deg, mm, s).
    tracking: _core.TrackingOptions = field(default_factory=_core.TrackingOptions)
    outputs: OutputsConfig = field(default_factory=OutputsConfig)
    skeleton: SkeletonConfig = field(default_factory=SkeletonConfig)
    register_maps: dict[str, Any] = field(default_factory=dict)
    # The file it was loaded from (set by the loader, not a key of the file).
    source: Optional[str] = field(default=None, compare=False, repr=False,
                                  metadata={"internal": True})

    def _validate(self, path: str, source: Any) -> None:
        if not self.cameras:
            raise ConfigError("cameras", "at least one camera is required", source)
        seen: set[str] = set()
        for i, cam in enumerate(self.cameras):
            if cam.id in seen:
                raise ConfigError(f"cameras[{i}].id", f"duplicate camera id '{cam.id}'", source)
            seen.add(cam.id)
            lo, hi = cam.head.pan_limits_deg
            if not lo <= cam.home_deg[0] <= hi:
                raise ConfigError(f"cameras[{i}].home_deg", f"pan {cam.home_deg[0]} is outside "
                                  f"pan_limits_deg {cam.head.pan_limits_deg}", source)
            lo, hi = cam.head.tilt_limits_deg
            if not lo <= cam.home_deg[1] <= hi:
                raise ConfigError(f"cameras[{i}].home_deg", f"tilt {cam.home_deg[1]} is outside "
                                  f"tilt_limits_deg {cam.head.tilt_limits_deg}", source)

    @property
    def frame_rate_hz(self) -> float:
        return self.studio.frame_rate_hz

    def camera(self, camera_id: str) -> CameraConfig:
        for c in self.cameras:
            if c.id == camera_id:
                return c
        raise KeyError(f"no camera '{camera_id}' (cameras: {[c.id for c in self.cameras]})")

    def nominal_cameras(self) -> list[_core.Camera]:
        """The cameras as configured, at their home angles."""
        return [c.to_core() for c in self.cameras]

    def true_cameras(self) -> list[CameraConfig]:
        """The simulator's truth: each camera's head and intrinsics perturbed by the seeded
        errors of ``simulation.truth`` (mm and tenths of a degree) and given real distortion."""
        t = self.simulation.truth
        rng = np.random.default_rng(t.seed)
        out = []
        for cam in self.cameras:
            c = copy.deepcopy(cam)
            h = c.head
            mm, dg = t.dh_sigma_mm, t.dh_sigma_deg
            for pose in (h.base, h.mount):
                pose.rotation_deg = [float(v) for v in np.asarray(pose.rotation_deg) + rng.normal(0, dg, 3)]
                pose.translation_mm = [float(v) for v in np.asarray(pose.translation_mm) + rng.normal(0, mm, 3)]
            for link in (h.pan, h.tilt):
                link.theta_offset_deg += float(rng.normal(0, dg))
                link.alpha_deg += float(rng.normal(0, dg))
                link.d_mm += float(rng.normal(0, mm))
                link.a_mm += float(rng.normal(0, mm))
            i = c.intrinsics
            i.alpha += float(rng.normal(0, t.alpha_sigma_px))
            i.cx += float(rng.normal(0, t.principal_point_sigma_px))
            i.cy += float(rng.normal(0, t.principal_point_sigma_px))
            i.k1, i.k2 = t.k1, t.k2
            i.p1, i.p2 = (float(v) for v in rng.normal(0, t.tangential_sigma, 2))
            out.append(c)
        return out

    def to_dict(self) -> dict:
        d = dump_dataclass(self)
        d.pop("source", None)
        return d


# The sections that are C++ options structs, by name (StudioConfig's fields of bound types).
BOUND_SECTIONS = ("extract", "reconstruct", "label", "stream", "tracking")
# ... and the bound structs inside other sections, by key path (config show documents them too).
BOUND_SUBSECTIONS = ("simulation.pan_motor", "simulation.tilt_motor")


def default_config_path() -> Path:
    """The packaged example ``studio.yaml`` (six ceiling pan-tilt cameras)."""
    return Path(str(resources.files("ptmocap") / "data" / "studio.yaml"))


def _apply_overrides(data: Any, overrides: Sequence[tuple[str, Any, str]], source: Any) -> Any:
    """Sets each ``(key.path, value, origin)`` in the file's data (a command-line value wins over
    the file's); the loader then checks it like any key."""
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ConfigError("(top level)", f"expected a mapping, got {data!r}", source)
    for key, value, origin in overrides:
        parts = key.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            sub = node.get(part)
            if sub is None:
                sub = node[part] = {}
            if not isinstance(sub, dict):
                raise ConfigError(".".join(parts[:i + 1]), f"is not a section, so {origin} cannot "
                                  f"set {key}", source)
            node = sub
        node[parts[-1]] = value
    return data


def load_studio_config(path: str | os.PathLike | None = None,
                       overrides: Sequence[tuple[str, Any, str]] = ()) -> StudioConfig:
    """Loads and validates a studio YAML; ``None`` loads the packaged default. ``overrides``:
    ``(key.path, value, origin)`` set over the file's values (the command line: ``origin`` is
    the option, named in the error if the value is bad)."""
    p = Path(path) if path is not None else default_config_path()
    if not p.is_file():
        raise ConfigError("(file)", "no such file", p)
    try:
        data = yaml.safe_load(p.read_bytes().decode("utf-8"))
    except OSError as e:
        raise ConfigError("(file)", f"cannot read ({e.strerror})", p) from None
    except UnicodeDecodeError as e:
        line = p.read_bytes()[:e.start].count(b"\n") + 1
        raise ConfigError(f"line {line}", f"not UTF-8 text (byte {e.start})", p) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "(file)"
        raise ConfigError(where, f"not valid YAML ({getattr(e, 'problem', e)})", p) from None
    except RecursionError:
        raise ConfigError("(file)", "not valid YAML (nested too deeply)", p) from None
    data = _apply_overrides(data, overrides, p)
    pipeline = data.get("pipeline")
    if isinstance(pipeline, dict) and "label_threads" in pipeline:  # files before the label section
        raise ConfigError("pipeline.label_threads", "moved: write label: {num_threads: N} "
                          "(0 = every core)", p)
    try:
        cfg = load_dataclass(StudioConfig, data, "", p)
    except ConfigError as e:
        origin = next((o for k, _, o in overrides if e.key_path == k or e.key_path.startswith(k + ".")
                       or k.startswith(e.key_path + ".")), None)
        if origin is None:
            raise
        if origin.startswith("--") and origin != "--set":  # an option of its own: name it
            field_name = e.key_path.rsplit(".", 1)[-1]
            sep = " " if e.reason.startswith("must") else ": "
            raise ConfigError(origin, f"{field_name}{sep}{e.reason}") from None
        raise ConfigError(e.key_path, f"{e.reason} (from {origin})", p) from None
    cfg.source = str(p)
    return cfg


def save_studio_config(cfg: StudioConfig, path: str | os.PathLike) -> None:
    """Writes the configuration as YAML atomically (never a half-written file)."""
    text = yaml.safe_dump(cfg.to_dict(), sort_keys=False, default_flow_style=None, width=100)
    with atomic_path(path) as tmp:
        tmp.write_text("# ptmocap studio configuration (written by ptmocap)\n" + text,
                       encoding="utf-8")
