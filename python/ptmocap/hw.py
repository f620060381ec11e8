"""Pan-tilt motor drivers over Modbus: register maps from the studio YAML, driver links
(:class:`ptmocap._core.HeadLink`) and simulated drivers (:class:`ptmocap._core.SimDriverServer`,
the simulated studio's motor model behind a real Modbus TCP server on 127.0.0.1).

The register map is configuration: the studio YAML's ``register_maps.<name>`` (layout
documented in ``python/ptmocap/data/register_map.yaml``, which also provides ``default``).
Every error names its key path, e.g. ``register_maps.default.actual_position.address: expected
an integer, got 'x'``.

Typical use (the simulated studio)::

    cfg = load_studio_config()
    with SimDrivers(cfg) as sims:                 # one Modbus TCP server per camera
        links = open_head_links(cfg, sims)        # one HeadLink per camera, same code as real
        for link in links:
            link.poll(_core.steady_now_ns())
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import yaml

from . import _core
from .config import CameraConfig, StudioConfig
from .errors import ConfigError

__all__ = [
    "default_register_map_path",
    "register_map_from_dict",
    "load_register_map",
    "driver_options",
    "head_link_options",
    "SimDrivers",
    "open_head_links",
    "shutdown_all",
    "drive_status",
]

_TYPES = {"int16": (1, True), "uint16": (1, False), "int32": (2, True), "uint32": (2, False)}
_FIELDS = {
    # name: (kind, required)
    "target_position": ("position", True),
    "target_velocity": ("velocity", False),
    "actual_position": ("position", True),
    "actual_velocity": ("velocity", False),
    "status": ("raw", False),
    "alarm": ("raw", False),
    "control": ("raw", True),
    "timestamp": ("clock", False),
    "mode": ("raw", False),
    "trigger": ("raw", False),
    "latch_control": ("raw", False),
    "latch_status": ("raw", False),
    "latch_position": ("position", False),
    "latch_count": ("raw", False),
}
_SCALE_KEYS = {
    "position": ("counts_per_rev", "deg_per_count", "offset_deg"),
    "velocity": ("deg_s_per_count", "offset_deg_s"),
    "clock": ("ns_per_count",),
    "raw": (),
}
_TOP_KEYS = set(_FIELDS) | {"profile", "control_values", "status_bits", "position_range_deg"}
_PROFILES = {
    "command_value": _core.DriveProfile.COMMAND_VALUE,
    "oriental_az": _core.DriveProfile.ORIENTAL_AZ,
    "cia402": _core.DriveProfile.CIA402,
}


def default_register_map_path() -> Path:
    """The packaged, documented example map (``python/ptmocap/data/register_map.yaml``)."""
    return Path(str(resources.files("ptmocap") / "data" / "register_map.yaml"))


def _number(v: Any, path: str, source: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(path, f"expected a finite number, got {v!r}", source)
    return float(v)


def _integer(v: Any, path: str, source: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ConfigError(path, f"expected an integer, got {v!r}", source)
    return int(v)


def _mapping(v: Any, path: str, source: Any, allowed: Iterable[str]) -> dict:
    if not isinstance(v, dict):
        raise ConfigError(path, f"expected a mapping, got {v!r}", source)
    allowed = set(allowed)
    for k in v:
        if k not in allowed:
            raise ConfigError(
                f"{path}.{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})", source
            )
    return v


def _field(data: Any, kind: str, path: str, source: Any) -> _core.RegisterField:
    keys = {"address", "type", "word_order", "table", *_SCALE_KEYS[kind]}
    d = _mapping(data, path, source, keys)
    f = _core.RegisterField()
    if "address" not in d:
        raise ConfigError(f"{path}.address", "required", source)
    if "type" not in d:
        raise ConfigError(f"{path}.type", f"required ({' | '.join(_TYPES)})", source)
    address = _integer(d["address"], f"{path}.address", source)
    if not isinstance(d["type"], str) or d["type"] not in _TYPES:
        raise ConfigError(
            f"{path}.type", f"must be one of {', '.join(_TYPES)}, got {d['type']!r}", source
        )
    f.num_words, f.is_signed = _TYPES[d["type"]]
    if not 0 <= address <= 65536 - f.num_words:
        raise ConfigError(
            f"{path}.address", f"must be 0..{65536 - f.num_words}, got {address}", source
        )
    f.address = address
    order = d.get("word_order", "high_first")
    if not isinstance(order, str) or order not in ("high_first", "low_first"):
        raise ConfigError(
            f"{path}.word_order", f"must be high_first or low_first, got {order!r}", source
        )
    f.word_order = (
        _core.WordOrder.HIGH_FIRST if order == "high_first" else _core.WordOrder.LOW_FIRST
    )
    table = d.get("table", "holding")
    if not isinstance(table, str) or table not in ("holding", "input"):
        raise ConfigError(f"{path}.table", f"must be holding or input, got {table!r}", source)
    f.table = _core.RegisterTable.HOLDING if table == "holding" else _core.RegisterTable.INPUT

    def positive(key: str) -> float:
        v = _number(d[key], f"{path}.{key}", source)
        if v <= 0:
            raise ConfigError(f"{path}.{key}", f"must be > 0, got {v}", source)
        return v

    if kind == "position":
        if ("counts_per_rev" in d) == ("deg_per_count" in d):
            raise ConfigError(path, "give exactly one of counts_per_rev, deg_per_count", source)
        f.scale = (
            2 * math.pi / positive("counts_per_rev")
            if "counts_per_rev" in d
            else math.radians(positive("deg_per_count"))
        )
        f.offset = math.radians(_number(d.get("offset_deg", 0.0), f"{path}.offset_deg", source))
    elif kind == "velocity":
        if "deg_s_per_count" not in d:
            raise ConfigError(f"{path}.deg_s_per_count", "required", source)
        f.scale = math.radians(positive("deg_s_per_count"))
        f.offset = math.radians(_number(d.get("offset_deg_s", 0.0), f"{path}.offset_deg_s", source))
    elif kind == "clock":
        if "ns_per_count" not in d:
            raise ConfigError(f"{path}.ns_per_count", "required", source)
        f.scale = positive("ns_per_count")
    return f


def register_map_from_dict(
    data: Any, path: str = "register_maps.default", source: Any = None
) -> _core.RegisterMap:
    """Validates one register map (the layout of ``register_map.yaml``) and returns the C++ map.

    Raises :class:`ConfigError` naming the key path of the first problem."""
    d = _mapping(data, path, source, _TOP_KEYS)
    m = _core.RegisterMap()
    profile = d.get("profile", "command_value")
    if not isinstance(profile, str) or profile not in _PROFILES:
        raise ConfigError(
            f"{path}.profile", f"must be one of {', '.join(_PROFILES)}, got {profile!r}", source
        )
    m.profile = _PROFILES[profile]
    for name, (kind, required) in _FIELDS.items():
        if name in d:
            setattr(m, name, _field(d[name], kind, f"{path}.{name}", source))
        elif required:
            raise ConfigError(f"{path}.{name}", "required", source)
        else:
            setattr(m, name, _core.RegisterField())  # absent
    if "control_values" in d:
        keys = ("disable", "enable", "home", "reset")
        cv = _mapping(d["control_values"], f"{path}.control_values", source, keys)
        for k in keys:
            if k in cv:
                setattr(m, f"control_{k}", _integer(cv[k], f"{path}.control_values.{k}", source))
    bits = {"enabled": -1, "homed": -1, "moving": -1, "alarm": -1}
    if "status_bits" in d:
        sb = _mapping(d["status_bits"], f"{path}.status_bits", source, bits)
        for k, v in sb.items():
            b = _integer(v, f"{path}.status_bits.{k}", source)
            if not 0 <= b <= 15:
                raise ConfigError(f"{path}.status_bits.{k}", f"must be 0..15, got {b}", source)
            bits[k] = b
    elif "status" in d:
        bits = {"enabled": 0, "homed": 1, "moving": 2, "alarm": 3}
    for k, b in bits.items():
        setattr(m, f"status_{k}_bit", b)
    if "position_range_deg" in d:
        r = d["position_range_deg"]
        p = f"{path}.position_range_deg"
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise ConfigError(p, f"expected [min, max], got {r!r}", source)
        lo, hi = _number(r[0], f"{p}[0]", source), _number(r[1], f"{p}[1]", source)
        if not lo < hi:
            raise ConfigError(p, f"need min < max, got [{lo}, {hi}]", source)
        m.min_position_rad, m.max_position_rad = math.radians(lo), math.radians(hi)
    try:
        m.check()
    except ValueError as e:
        why = str(e)
        key, _, message = why.partition(": ")
        if message and " " not in key:
            raise ConfigError(f"{path}.{_YAML_KEYS.get(key, key)}", message, source) from None
        raise ConfigError(path, why, source) from None
    return m


# C++ RegisterMap member names -> the YAML keys they come from (for error key paths).
_YAML_KEYS = {
    "control_disable": "control_values.disable",
    "control_enable": "control_values.enable",
    "control_home": "control_values.home",
    "control_reset": "control_values.reset",
    "status_enabled_bit": "status_bits.enabled",
    "status_homed_bit": "status_bits.homed",
    "status_moving_bit": "status_bits.moving",
    "status_alarm_bit": "status_bits.alarm",
    "min_position_rad": "position_range_deg",
}


def _packaged_maps() -> dict:
    p = default_register_map_path()
    return yaml.safe_load(p.read_text(encoding="utf-8"))["register_maps"]


def load_register_map(
    cfg: StudioConfig, name: str, key_path: str = "register_map"
) -> _core.RegisterMap:
    """The register map `name` from ``cfg.register_maps``; a name the studio YAML does not define
    falls back to the packaged maps (``default``, ``oriental_az``, ``cia402_lexium32``). `key_path` names the reference in errors (e.g. ``cameras[2].driver.register_map``)."""
    maps = cfg.register_maps or {}
    if not isinstance(maps, Mapping):
        raise ConfigError(
            "register_maps", f"expected a mapping of names to maps, got {maps!r}", cfg.source
        )
    if name in maps:
        return register_map_from_dict(maps[name], f"register_maps.{name}", cfg.source)
    packaged = _packaged_maps()
    if name in packaged:
        return register_map_from_dict(
            packaged[name], f"register_maps.{name}", default_register_map_path()
        )
    have = sorted(maps) + [f"{n} (packaged)" for n in sorted(packaged)]
    raise ConfigError(
        key_path, f"no register map '{name}' (register_maps has: {', '.join(have)})", cfg.source
    )


def driver_options(
    cam: CameraConfig, port: int | None = None, index: int | None = None
) -> _core.DriverOptions:
    """The C++ driver options of a camera's ``driver`` section. `port` overrides the TCP port
    (the simulated drivers' ports are picked at start). Protocol ``sim`` is Modbus TCP to a
    simulated driver on 127.0.0.1."""
    d = cam.driver
    o = _core.DriverOptions()
    o.name = cam.id
    if d.protocol == "rtu":
        o.protocol = _core.ModbusProtocol.RTU
        o.serial_device = d.serial_device
        o.baud = d.baud
        o.parity = d.parity
        o.data_bits = d.data_bits
        o.stop_bits = d.stop_bits
    else:
        o.protocol = _core.ModbusProtocol.TCP
        o.host = "127.0.0.1" if d.protocol == "sim" else d.host
        o.port = d.port if port is None else port
    o.pan_unit, o.tilt_unit = d.pan_unit, d.tilt_unit
    o.response_timeout_ms = d.response_timeout_ms
    o.retries = d.retries
    try:
        o.check()
    except ValueError as e:
        where = f"cameras[{index}].driver" if index is not None else f"camera '{cam.id}' driver"
        raise ConfigError(where, str(e)) from None
    return o


def head_link_options(cam: CameraConfig, **overrides: Any) -> _core.HeadLinkOptions:
    """HeadLink options with the camera's joint limits (readings outside make the pose unknown;
    a small margin covers the servo's overshoot at a limit)."""
    o = _core.HeadLinkOptions()
    margin = math.radians(2.0)
    lo, hi = (math.radians(v) for v in cam.head.pan_limits_deg)
    o.min_pan_rad, o.max_pan_rad = lo - margin, hi + margin
    lo, hi = (math.radians(v) for v in cam.head.tilt_limits_deg)
    o.min_tilt_rad, o.max_tilt_rad = lo - margin, hi + margin
    for k, v in overrides.items():
        if not hasattr(o, k):
            raise TypeError(f"head_link_options: unknown option {k!r}")
        setattr(o, k, v)
    try:
        o.check()
    except ValueError as e:
        raise ValueError(f"head_link_options (camera '{cam.id}'): {e}") from None
    return o


class SimDrivers:
    """One simulated motor driver per camera: the motor model behind a real Modbus TCP server on
    127.0.0.1 (free ports picked at start), each head starting at rest at its home angles.

    ``realtime=False`` runs the motors in lock-step: they advance only through
    :meth:`advance_to`, so a closed loop through Modbus is deterministic and faster than real
    time. Use as a context manager (servers stop on exit)."""

    def __init__(
        self,
        cfg: StudioConfig,
        realtime: bool = True,
        motor: Any | None = None,
        start_enabled: bool = False,
    ) -> None:
        self.cfg = cfg
        self.servers: dict[str, _core.SimDriverServer] = {}
        self._realtime = realtime
        self._motor = motor
        self._start_enabled = start_enabled

    def start(self) -> SimDrivers:
        for i, cam in enumerate(self.cfg.cameras):
            m = load_register_map(
                self.cfg, cam.driver.register_map, f"cameras[{i}].driver.register_map"
            )
            o = _core.SimDriverServerOptions()
            o.port = 0
            o.pan_unit, o.tilt_unit = cam.driver.pan_unit, cam.driver.tilt_unit
            o.initial_pan_rad, o.initial_tilt_rad = cam.home
            o.home_pan_rad, o.home_tilt_rad = cam.home
            o.realtime = self._realtime
            o.start_enabled = self._start_enabled
            if self._motor is not None:
                o.pan_motor = self._motor
                o.tilt_motor = self._motor
            server = _core.SimDriverServer(o, m)
            status = server.start()
            if not status.ok:
                self.stop()
                raise RuntimeError(
                    f"cameras[{i}] ({cam.id}): cannot start the simulated driver: {status.message}"
                )
            self.servers[cam.id] = server
        return self

    def port(self, camera_id: str) -> int:
        return self.servers[camera_id].port

    def advance_to(self, t_ns: int) -> None:
        for s in self.servers.values():
            s.advance_to(int(t_ns))

    def stop(self) -> None:
        for s in self.servers.values():
            s.stop()

    def __enter__(self) -> SimDrivers:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def open_head_links(
    cfg: StudioConfig,
    sims: SimDrivers | None = None,
    log: Callable[[str], None] | None = None,
    **options: Any,
) -> list[_core.HeadLink]:
    """One :class:`_core.HeadLink` per camera, to the real drivers of the configuration or, with
    `sims`, to the simulated ones (same code path: Modbus TCP). Nothing is sent until ``poll``."""
    links = []
    for i, cam in enumerate(cfg.cameras):
        m = load_register_map(cfg, cam.driver.register_map, f"cameras[{i}].driver.register_map")
        port = sims.port(cam.id) if sims is not None else None
        d = driver_options(cam, port, i)
        if sims is not None:
            d.host = "127.0.0.1"
            d.protocol = _core.ModbusProtocol.TCP
        links.append(_core.HeadLink(cam.id, d, m, head_link_options(cam, **options), log))
    return links


def drive_status(link: _core.HeadLink) -> str:
    """What the head's driver reports, for a status line: ``'ok'``, or the drive state and what
    is wrong, e.g. ``'alarm: tilt alarm 0x0031'``, ``'disabled: pan servo off'``."""
    if link.drive == _core.DriveState.OK:
        return "ok"
    return f"{_core.drive_state_name(link.drive)}: {link.drive_detail}"


def shutdown_all(links: Sequence[_core.HeadLink]) -> list[_core.HwStatus]:
    """Holds every head where it is, then disables it (each link logs what it did)."""
    return [link.shutdown() for link in links]
