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
from typing import Any, Optional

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
    "PipelineConfig",
    "OutputsConfig",
    "load_studio_config",
    "save_studio_config",
    "default_config_path",
]

_positive = check(lambda v: v > 0, "must be > 0")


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
    protocol: str = field(default="tcp", metadata=check(lambda v: v in ("tcp", "rtu", "sim"),
                                                         "must be tcp, rtu or sim"))
    host: str = "127.0.0.1"  # Modbus TCP
    port: int = field(default=5020, metadata=check(lambda v: 0 < v < 65536, "must be 1..65535"))
    serial_device: str = ""  # Modbus RTU, e.g. /dev/ttyUSB0
    baud: int = 115200
    pan_unit: int = 1  # Modbus unit ids of the two axes
    tilt_unit: int = 2
    register_map: str = "default"  # name of a register map in the `register_maps` section


@dataclass
class CameraConfig:
    id: str = field(metadata=check(lambda v: bool(v.strip()), "must not be empty"))
    intrinsics: IntrinsicsConfig
    head: HeadConfig
    home_deg: list[float] = field(default_factory=lambda: [0.0, 45.0],
                                  metadata=length(2))  # (pan, tilt) at start
    driver: DriverConfig = field(default_factory=DriverConfig)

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

    seed: int = 2002
    dh_sigma_mm: float = 1.5  # sigma of every DH / pose translation error
    dh_sigma_deg: float = 0.15  # sigma of every DH / pose angle error
    alpha_sigma_px: float = 4.0  # focal length error
    principal_point_sigma_px: float = 2.0
    k1: float = -0.12  # true radial distortion (the nominal lens model has none)
    k2: float = 0.03
    tangential_sigma: float = 2e-4


@dataclass
class SimulationConfig:
    seed: int = 1  # renderer / noise / motion seed
    truth: SimTruthConfig = field(default_factory=SimTruthConfig)


@dataclass
class PipelineConfig:
    label_threads: int = field(default=0, metadata=check(lambda v: v >= 0, "must be >= 0"))  # 0 = cores
    queue_depth: int = field(default=8, metadata=_positive)  # frames per bounded queue
    late_frame_ms: float = field(default=20.0, metadata=_positive)  # a camera later than this is left out
    every_frame: bool = False  # process every frame late instead of dropping at the input


@dataclass
class OutputsConfig:
    take_dir: str = "takes"  # where recordings go
    flush_every_frames: int = field(default=262, metadata=_positive)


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
    outputs: OutputsConfig = field(default_factory=OutputsConfig)
    register_maps: dict[str, Any] = field(default_factory=dict)
    source: Optional[str] = field(default=None, compare=False, repr=False)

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


def default_config_path() -> Path:
    """The packaged example ``studio.yaml`` (six ceiling pan-tilt cameras)."""
    return Path(str(resources.files("ptmocap") / "data" / "studio.yaml"))


def load_studio_config(path: str | os.PathLike | None = None) -> StudioConfig:
    """Loads and validates a studio YAML; ``None`` loads the packaged default."""
    p = Path(path) if path is not None else default_config_path()
    if not p.is_file():
        raise ConfigError("(file)", "no such file", p)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "(file)"
        raise ConfigError(where, f"not valid YAML ({getattr(e, 'problem', e)})", p) from None
    cfg = load_dataclass(StudioConfig, data, "", p)
    cfg.source = str(p)
    return cfg


def save_studio_config(cfg: StudioConfig, path: str | os.PathLike) -> None:
    """Writes the configuration as YAML atomically (never a half-written file)."""
    text = yaml.safe_dump(cfg.to_dict(), sort_keys=False, default_flow_style=None, width=100)
    with atomic_path(path) as tmp:
        tmp.write_text("# ptmocap studio configuration (written by ptmocap)\n" + text,
                       encoding="utf-8")
