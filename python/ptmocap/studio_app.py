"""Set-up of the realtime studio (``ptmocap-studio``), done in Python before any hardware is
touched: parse the command line, load and validate the studio YAML, the motion and the body
model, and hand the C++ binary plain data and engine objects. The realtime pipeline itself is
C++ (``cpp/ptm/studio``, ``cpp/apps/studio/main.cc``); nothing here runs per frame.

The default (no arguments) is the simulated studio: the packaged six-camera configuration, the
bundled real walking take (the subject walks across the floor), for 20 s.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import datetime as _dt
import errno
import json
import math
import os
import shutil
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from . import _core
from ._schema import check, load_dataclass
from .config import OutputsConfig, PipelineConfig, StudioConfig, head_motors, load_studio_config
from .errors import ConfigError, PtmocapError

__all__ = ["build_parser", "prepare", "DEFAULT_SECONDS"]

DEFAULT_SECONDS = 20.0
DEFAULT_STREAM_PORT = 22223  # QTM's little-endian command port, the one qtm_rt.connect() uses
# Share of the available memory --source replay may fill with pre-rendered images.
REPLAY_MEMORY_FRACTION = 0.75


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ptmocap-studio",
        description="The realtime motion-capture studio. With no arguments: the simulated studio "
        "(six pan-tilt cameras, the bundled real walking take) for 20 s, then a report.")
    p.add_argument("--config", help="studio YAML (default: the packaged six-camera studio)")
    p.add_argument("--calibration", help="studio YAML whose camera blocks reconstruction and "
                   "tracking use (written by `ptmocap calibrate` or calib/run_simulated.py); "
                   "default: with the packaged studio its packaged calibration, otherwise the "
                   "--config cameras")
    p.add_argument("--nominal", action="store_true",
                   help="use the nominal (uncalibrated) cameras of the config")
    p.add_argument("--motion", help="C3D/TRC take the simulated subject performs "
                   "(default: simulation.motion in the config, i.e. the bundled walking take)")
    p.add_argument("--model", help="body model YAML for labeling (default: fitted from the "
                   "bundled take with its segments file)")
    p.add_argument("--source", choices=["sim", "replay", "v4l2", "genicam"], default=None,
                   help="sim: render live (default); replay: pre-render --replay-frames frames "
                   "into memory, then replay them; v4l2: live cameras (--devices); genicam: "
                   "GigE Vision / USB3 Vision cameras through Aravis (cameras[i].genicam); "
                   "default: the cameras' `source` in the config")
    p.add_argument("--devices", nargs="*", default=[], help="V4L2 devices for --source v4l2")
    p.add_argument("--replay-frames", type=int, default=262,
                   help="frames held in memory for --source replay (looped)")
    p.add_argument("--seconds", type=float, default=DEFAULT_SECONDS,
                   help=f"run time (default {DEFAULT_SECONDS:g} s; 0 = until Ctrl-C)")
    p.add_argument("--unpaced", action="store_true",
                   help="run as fast as possible instead of at the frame rate")
    p.add_argument("--every-frame", action="store_true",
                   help="process every frame, late if need be (recording sessions) instead of "
                   "dropping frames at the input when behind (sets pipeline.every_frame)")
    p.add_argument("--take-dir", help="where to record (default: outputs.take_dir/<timestamp>)")
    p.add_argument("--no-record", action="store_true", help="do not record a take")
    p.add_argument("--force", action="store_true", help="overwrite an existing take directory")
    p.add_argument("--no-tracking", action="store_true", help="fixed cameras at their home pose")
    p.add_argument("--heads", choices=["modbus", "inprocess"], default="modbus",
                   help="simulated heads: behind real Modbus TCP servers on 127.0.0.1, polled by "
                   "the hardware thread (default), or the motor models in process (always so "
                   "with --unpaced, since the drivers run in real time)")
    p.add_argument("--no-prior", action="store_true", help="label without the temporal prior")
    p.add_argument("--label-threads", type=int, help="labeler threads (sets label.num_threads; "
                   "0 = cores)")
    p.add_argument("--label-option", action="append", default=[], metavar="KEY=VALUE", type=_label_option,
                   help="a labeler option (repeatable; sets label.KEY), as ptmocap label --option: "
                        "e.g. continuity=0, ambiguity_margin=0.5 (docs/labeling.md)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", type=_set_option,
                   dest="set_values",
                   help="set any key of the studio YAML (repeatable; VALUE is YAML), e.g. "
                        "extract.threshold_dn=60, reconstruct.gate_mm=4, stream.max_clients=4; "
                        "wins over the file and over the options below")
    p.add_argument("--encoder-wait-ms", type=float,
                   help="longest wait for an encoder sample after the exposure (sets pipeline."
                        "encoder_wait_ms, default 5); 0 extrapolates the head pose: lower latency")
    p.add_argument("--extract-threads", type=int, default=2)
    p.add_argument("--queue-depth", type=int, help="input queue capacity (sets pipeline."
                   "queue_depth)")
    p.add_argument("--flush-every", type=int, help="flush the take every N frames (sets outputs."
                   "flush_every_frames)")
    p.add_argument("--no-stream", action="store_true",
                   help="do not serve the QTM real-time protocol (sets outputs.stream: false; "
                   "default: on 127.0.0.1:22223, the port qtm_rt.connect() uses; discovery on UDP "
                   "22226)")
    p.add_argument("--stream-port", type=int,
                   help=f"QTM RT command port (sets stream.command_port, default "
                   f"{DEFAULT_STREAM_PORT}; 0 = any free port, and then discovery too)")
    p.add_argument("--stream-bind",
                   help="interface the stream listens on (sets stream.bind_address; 0.0.0.0 = all: "
                   "opt in)")
    p.add_argument("--status-interval", type=float, default=1.0, help="status line period, s")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.add_argument("--report-json", help="also write the end-of-run figures as JSON here (sets "
                   "outputs.report_json)")
    # Fault injection (tests, demos).
    p.add_argument("--fault-stop-camera", help="camera id that stops delivering images")
    p.add_argument("--fault-stop-after", type=int, default=0, help="... after this many frames")
    p.add_argument("--fault-late-camera", help="camera id whose images come late (replay)")
    p.add_argument("--fault-late-ms", type=float, default=0.0)
    p.add_argument("--fault-late-every", type=int, default=0)
    p.add_argument("--slow-stage-us", type=int, default=0,
                   help="testing: extra busy time in the processing stage per frame")
    _add_health_options(p)
    return p


# --- H2 (issue 21): per-head health, recording faults, lock step. Options and spec entries only.
_DRIVER_FAULT_KINDS = ("silent", "disconnect", "reset", "disable", "alarm", "exception")


def _add_health_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--on-record-error", choices=["stop", "continue"],
                   help="a take write error (disk full, I/O error) stops the studio (stop, the "
                   "default; sets outputs.on_record_error) or only the recording (continue: capture "
                   "and the stream go on); either way it is reported at once and the exit "
                   "status is 1")
    p.add_argument("--fault-driver", action="append", default=[],
                   metavar="CAM:KIND:START_S:DURATION_S",
                   help="simulated Modbus heads: the driver of camera CAM turns KIND ("
                   + ", ".join(_DRIVER_FAULT_KINDS) + ") START_S seconds into the run for "
                   "DURATION_S seconds (repeatable)")
    p.add_argument("--no-head-latch", action="store_true",
                   help="take the head poses from the polled encoder samples even where the "
                   "driver latches them at the exposure (the comparison in docs/studio.md)")
    p.add_argument("--lockstep-frames", type=int, default=0,
                   help="testing: the source delivers exactly this many frames per frame "
                   "processed (a stage that many frame periods slow, whatever the machine's "
                   "load); 0 = off")


def _health_options(args: argparse.Namespace, cfg: StudioConfig, options: dict[str, Any]) -> None:
    """Adds the options' entries to ``options``, checked."""
    if args.lockstep_frames < 0:
        raise ConfigError("--lockstep-frames", f"must be >= 0, got {args.lockstep_frames}")
    if options["every_frame"] and args.lockstep_frames > 1:
        raise ConfigError("--lockstep-frames", f"with --every-frame 0 or 1 (nothing is dropped), "
                          f"got {args.lockstep_frames}")
    options["lockstep_frames"] = int(args.lockstep_frames)
    options["head_latch"] = not args.no_head_latch
    options["on_record_error"] = cfg.outputs.on_record_error  # --on-record-error: an override


def _driver_faults(args: argparse.Namespace, ids: Sequence[str]) -> list[dict[str, Any]]:
    """--fault-driver values, checked (ConfigError naming --fault-driver)."""
    modbus_heads = args.heads == "modbus" and args.source == "sim" and not args.unpaced
    faults = []
    for text in args.fault_driver:
        parts = text.split(":")
        if len(parts) != 4:
            raise ConfigError("--fault-driver", f"{text!r}: expected CAM:KIND:START_S:DURATION_S")
        cam, kind, start, duration = parts
        if cam not in ids:
            raise ConfigError("--fault-driver", f"{text!r}: no camera '{cam}' (cameras: {list(ids)})")
        if kind not in _DRIVER_FAULT_KINDS:
            raise ConfigError("--fault-driver", f"{text!r}: kind must be one of "
                              f"{', '.join(_DRIVER_FAULT_KINDS)}")
        try:
            start_s, duration_s = float(start), float(duration)
        except ValueError:
            raise ConfigError("--fault-driver", f"{text!r}: START_S and DURATION_S must be "
                              "numbers") from None
        if not (math.isfinite(start_s) and start_s >= 0 and math.isfinite(duration_s)
                and duration_s > 0):
            raise ConfigError("--fault-driver", f"{text!r}: START_S must be >= 0 and DURATION_S "
                              "> 0")
        if not modbus_heads:
            raise ConfigError("--fault-driver", "needs the simulated Modbus heads (--source sim, "
                              "--heads modbus, paced)")
        faults.append({"camera": list(ids).index(cam), "kind": kind, "start_s": start_s,
                       "duration_s": duration_s})
    return faults
# --- end H2


# The studio sets these itself (--label-threads, --no-prior) or they are offline-only.
_LABEL_OWN = {"num_threads", "method", "use_prior", "bidirectional", "prior_chunk"}


def _label_option(text: str):
    from .label import parse_labeler_option

    try:
        return parse_labeler_option(text, exclude=_LABEL_OWN)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _set_option(text: str) -> tuple[str, Any]:
    """--set SECTION.KEY=VALUE: the key path and the YAML value (checked by the loader)."""
    import yaml

    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key or any(not part.isidentifier() for part in key.split(".")):
        raise argparse.ArgumentTypeError(f"expected SECTION.KEY=VALUE, got {text!r}")
    try:
        return key, yaml.safe_load(value)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f"{key}: {value!r} is not a YAML value") from None


def _overrides(args: argparse.Namespace) -> list[tuple[str, Any, str]]:
    """The command line as (studio YAML key, value, option): each option below overrides the
    key it names (docs/studio.md, configuration); --set comes last and wins."""
    out: list[tuple[str, Any, str]] = []

    def put(key: str, value: Any, option: str) -> None:
        if value is not None:
            out.append((key, value, option))

    put("pipeline.queue_depth", args.queue_depth, "--queue-depth")
    put("pipeline.encoder_wait_ms", args.encoder_wait_ms, "--encoder-wait-ms")
    put("pipeline.every_frame", True if args.every_frame else None, "--every-frame")
    put("label.num_threads", args.label_threads, "--label-threads")
    for key, value in args.label_option:
        put(f"label.{key}", value, "--label-option")
    put("outputs.flush_every_frames", args.flush_every, "--flush-every")
    put("outputs.on_record_error", args.on_record_error, "--on-record-error")
    put("outputs.stream", False if args.no_stream else None, "--no-stream")
    put("outputs.report_json", args.report_json, "--report-json")
    put("stream.bind_address", args.stream_bind, "--stream-bind")
    put("stream.command_port", args.stream_port, "--stream-port")
    if args.stream_port == 0:  # any free port: discovery too (a second studio beside the first)
        put("stream.discovery_port", 0, "--stream-port")
    for key, value in args.set_values:
        put(key, value, "--set")
    return out


def _recorded_label_options(cfg: StudioConfig) -> dict[str, float]:
    """The labeler options that differ from the defaults, as numbers (command.json, read back by
    `ptmocap reprocess` as --label-option values)."""
    default = _core.LabelerOptions().todict()
    return {k: float(v) for k, v in cfg.label.todict().items()
            if k not in _LABEL_OWN and v != default[k]}


def _config_check(cls: type, name: str) -> dict:
    """The check of a studio YAML key, for the command-line value that overrides it."""
    return dict(next(f for f in dataclasses.fields(cls) if f.name == name).metadata)


_at_least_1 = check(lambda v: v >= 1, "must be >= 1")
_non_negative = check(lambda v: v >= 0, "must be >= 0")


@dataclass
class _CommandLineValues:
    """The numeric command-line values, checked by the loader the studio YAML goes through (the
    same types, finiteness and messages); a value that overrides a YAML key has that key's check.
    Field names are the options' (``queue_depth`` is ``--queue-depth``)."""

    seconds: Optional[float] = field(default=None, metadata=_non_negative)
    replay_frames: Optional[int] = field(default=None, metadata=_at_least_1)
    queue_depth: Optional[int] = field(default=None,
                                       metadata=_config_check(PipelineConfig, "queue_depth"))
    flush_every: Optional[int] = field(default=None,
                                       metadata=_config_check(OutputsConfig, "flush_every_frames"))
    label_threads: Optional[int] = field(default=None, metadata=_non_negative)
    encoder_wait_ms: Optional[float] = field(
        default=None, metadata=_config_check(PipelineConfig, "encoder_wait_ms"))
    extract_threads: Optional[int] = field(default=None, metadata=_at_least_1)
    status_interval: Optional[float] = field(default=None,
                                             metadata=check(lambda v: v > 0, "must be > 0"))
    stream_port: Optional[int] = field(default=None, metadata=check(
        lambda v: 0 <= v <= 65535, "must be 0..65535 (0 = any free port)"))
    fault_stop_after: Optional[int] = field(default=None, metadata=_non_negative)
    fault_late_ms: Optional[float] = field(default=None, metadata=_non_negative)
    fault_late_every: Optional[int] = field(default=None, metadata=_non_negative)
    slow_stage_us: Optional[int] = field(default=None, metadata=_non_negative)


def _check_values(args: argparse.Namespace) -> None:
    """ConfigError naming the option (``--queue-depth: must be > 0 (got 0)``) for the first
    numeric value out of its range."""
    names = [f.name for f in dataclasses.fields(_CommandLineValues)]
    try:
        load_dataclass(_CommandLineValues, {n: getattr(args, n) for n in names
                                            if getattr(args, n) is not None})
    except ConfigError as e:
        raise ConfigError("--" + e.key_path.replace("_", "-"), e.reason) from None


def _available_memory_bytes() -> Optional[int]:
    """MemAvailable of /proc/meminfo (what can be allocated without swapping), else None."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


def _check_replay_memory(frames: int, cameras: Sequence[_core.Camera],
                         available_bytes: Optional[int]) -> None:
    """--source replay holds frames x cameras images of width x height bytes in memory: a
    ConfigError with both figures when that exceeds REPLAY_MEMORY_FRACTION of the memory
    available."""
    need = frames * sum(int(c.intrinsics.width) * int(c.intrinsics.height) for c in cameras)
    if available_bytes is None or need <= REPLAY_MEMORY_FRACTION * available_bytes:
        return
    c0 = cameras[0].intrinsics
    raise ConfigError("--replay-frames", f"{frames} frames x {len(cameras)} cameras x "
                      f"{int(c0.width)} x {int(c0.height)} px need {need / 1e9:.3g} GB of memory, "
                      f"more than {100 * REPLAY_MEMORY_FRACTION:.0f} % of the "
                      f"{available_bytes / 1e9:.3g} GB available")


def _check_ipv4(bind: str, key: str) -> None:
    try:
        socket.inet_pton(socket.AF_INET, bind)
    except OSError:
        raise ConfigError(key, f"'{bind}' is not an IPv4 address "
                          "(e.g. 127.0.0.1, or 0.0.0.0 for all interfaces)") from None


def _check_stream_socket(bind: str, port: int, port_given: bool) -> None:
    """Test-binds the stream's command port (TCP, as the server binds it) before anything
    starts: an address that is not IPv4 or not this machine's, or a port that cannot be bound,
    is a ConfigError. A busy default port is left to the binary, which then runs without the
    stream and says so (e.g. a second studio beside the first)."""
    _check_ipv4(bind, "--stream-bind")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((bind, port))
        except OSError as e:
            if e.errno == errno.EADDRINUSE and not port_given:
                return
            key = "--stream-port" if e.errno in (errno.EADDRINUSE, errno.EACCES) else "--stream-bind"
            raise ConfigError(key, f"cannot listen on {bind}:{port}: {e.strerror}"
                              + (" (another studio running? use --stream-port 0 or --no-stream)"
                                 if e.errno == errno.EADDRINUSE else "")) from None


def _check_output_file(path: Optional[str], key: str) -> None:
    """A file the run writes at its end: its folder must exist now."""
    if path:
        folder = Path(path).parent
        if not folder.is_dir():
            raise ConfigError(key, f"the folder {folder} of {path} does not exist")


def _model_for(args: argparse.Namespace, cfg: StudioConfig, take, labels: Sequence[str]):
    from .label import BodyModel
    from .model_fit import fit_model, load_segments

    if args.model:
        return BodyModel.load(args.model)
    seg = load_segments(Path(__file__).parent / "data" / "walking2_segments.yaml")
    missing = [m for m in seg.markers if m not in take.labels]
    if missing:
        raise ConfigError("--model", f"the motion's take has no markers {missing[:5]}: give a "
                          "body model for it with --model (see `ptmocap model fit`)")
    model, _ = fit_model(seg, take.points, take.labels)
    return model


def _skeleton_for(cfg: StudioConfig, model, take) -> Any:
    """The live skeleton stage's skeleton (``_core.SkeletonData``) from the body model and the
    ``skeleton`` section, or None when the stage is off. Hinge axes by SARA on the motion's take
    (the one the default model is fitted on); a take without the model's markers gives none
    (knees and elbows are then ball joints)."""
    import sys

    from .skeleton import Skeleton, part_poses

    sc = cfg.skeleton
    if not sc.enabled:
        return None
    if not any(lk.joints for lk in model.links):
        print("ptmocap-studio: the body model has no joints: no skeleton stage "
              "(`ptmocap model fit` solves them)", file=sys.stderr)
        return None
    rot = found = None
    try:
        pts = np.array(take.points, dtype=np.float64)
        pts[~take.visible()] = np.nan
        rot, _, found = part_poses(model, pts, take.labels)
    except ConfigError:
        pass
    keys = {"--root": "skeleton.root", "--hinge": "skeleton.hinges"}
    try:
        sk = Skeleton.build(model, rot, found, root=sc.root or None, hinges=sc.hinges)
    except ConfigError as e:
        raise ConfigError(keys.get(e.key_path, e.key_path), e.reason, cfg.source) from None
    return sk.core


def _take_dir(args: argparse.Namespace, cfg: StudioConfig) -> Optional[Path]:
    if args.no_record:
        return None
    if args.take_dir:
        d = Path(args.take_dir)
    else:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        d = Path(cfg.outputs.take_dir) / f"take-{stamp}"
    if d.exists():
        if not args.force:
            raise ConfigError("--take-dir", f"{d} exists; refusing to overwrite a take "
                              "(use --force, or another --take-dir)")
        shutil.rmtree(d)
    return d


def prepare(argv: Sequence[str]) -> dict[str, Any]:
    """Everything the binary needs, validated. Raises PtmocapError (config, files) or SystemExit
    (usage). Creates the take directory last, so a bad configuration touches nothing."""
    args = build_parser().parse_args(list(argv))
    _check_values(args)
    if args.stream_bind is not None:
        _check_ipv4(args.stream_bind, "--stream-bind")
    cfg = load_studio_config(args.config, _overrides(args))
    _check_output_file(cfg.outputs.report_json,
                       "--report-json" if args.report_json else "outputs.report_json")
    if args.source is None:  # the cameras' own `source` (sim unless the config says genicam)
        kinds = sorted({c.source for c in cfg.cameras})
        if len(kinds) > 1:
            raise ConfigError("cameras[].source", f"the cameras mix sources {kinds}; "
                              "give them all the same one, or --source")
        args.source = kinds[0] if kinds else "sim"
    # Cameras without a pan-tilt head (driver protocol none): fixed at their home pose.
    fixed = [c.driver.protocol == "none" for c in cfg.cameras]
    if args.source in ("sim", "replay") and any(fixed):
        i = fixed.index(True)
        raise ConfigError(f"cameras[{i}].driver.protocol", "none (a fixed camera) is for live "
                          f"cameras; --source {args.source} simulates every camera's head",
                          cfg.source)
    if args.source == "replay":
        _check_replay_memory(args.replay_frames, cfg.nominal_cameras(), _available_memory_bytes())
    if cfg.outputs.stream:
        _check_stream_socket(cfg.stream.bind_address, cfg.stream.command_port,
                             args.stream_port is not None
                             or cfg.stream.command_port != DEFAULT_STREAM_PORT)
    from .sim import studio as simstudio

    out: dict[str, Any] = {"args": vars(args).copy(), "frame_rate_hz": cfg.frame_rate_hz,
                           "fixed": fixed}
    rate = cfg.frame_rate_hz
    ids = [c.id for c in cfg.cameras]
    driver_faults = _driver_faults(args, ids)  # H2: checked before the motion and model load

    def cam_index(name: Optional[str], key: str) -> int:
        if name is None:
            return -1
        if name not in ids:
            raise ConfigError(key, f"no camera '{name}' (cameras: {ids})")
        return ids.index(name)

    out["faults"] = {
        "stop_camera": cam_index(args.fault_stop_camera, "--fault-stop-camera"),
        "stop_after_frames": int(args.fault_stop_after),
        "late_camera": cam_index(args.fault_late_camera, "--fault-late-camera"),
        "late_ms": float(args.fault_late_ms),
        "late_every": int(args.fault_late_every),
    }
    calibration = args.calibration
    if calibration is None and args.config is None and not args.nominal:
        calibration = str(Path(__file__).parent / "data" / "studio_calibrated.yaml")
    recon_cfg = load_studio_config(calibration) if calibration else cfg
    if [c.id for c in recon_cfg.cameras] != ids:
        raise ConfigError("--calibration", f"cameras {[c.id for c in recon_cfg.cameras]} differ "
                          f"from the studio's {ids}")
    out["cameras"] = recon_cfg.nominal_cameras()  # _core.Camera, cast by the binary
    out["calibration"] = calibration or str(cfg.source)
    out["home"] = [list(c.home) for c in cfg.cameras]

    motion, caps = simstudio.load_motion(cfg, args.motion)
    labels = list(motion.labels)
    n = max(2, int(math.floor(motion.duration_s * rate + 1e-9)) + 1)
    times = np.arange(n) / rate
    pos = np.ascontiguousarray(motion.positions(times), dtype=np.float64)
    out["motion"] = pos
    out["marker_names"] = labels

    from .io import read_take

    take_path = args.motion or (simstudio._resolve(cfg.simulation.motion.take, cfg)
                                if cfg.simulation.motion.take else
                                simstudio.default_take_path())
    take = read_take(take_path)
    model = _model_for(args, cfg, take, labels)
    model_names = list(model.marker_names)
    out["model"] = model.to_core()
    out["model_dict"] = model.to_dict()
    out["truth_to_model"] = [model_names.index(m) if m in model_names else -1 for m in labels]
    out["skeleton"] = _skeleton_for(cfg, model, take)

    from . import hw

    # Each camera's register map as its driver block names it, for the simulated and the real
    # drivers alike (validated here, so a bad map is a one-line error before anything starts).
    out["register_maps"] = [
        hw.load_register_map(cfg, c.driver.register_map, f"cameras[{i}].driver.register_map")
        for i, c in enumerate(cfg.cameras)
    ]
    if args.source in ("sim", "replay"):
        true_cams = cfg.true_cameras()
        out["true_cameras"] = [c.to_core() for c in true_cams]
        out["sim_options"] = simstudio._studio_options(cfg)
        motors = []
        for c in cfg.cameras:
            h = c.head
            motors.append(head_motors(cfg.simulation, h))
        out["motors"] = motors
        out["capsules"] = [([labels.index(x) for x in a], [labels.index(x) for x in b], float(r))
                           for a, b, r in caps]
    else:
        # The moving heads' drivers as the C++ struct itself (hw::DriverOptions, checked).
        out["drivers"] = [hw.driver_options(c, index=i) for i, c in enumerate(cfg.cameras)
                          if c.driver.protocol != "none"]
    if args.source == "genicam":
        out["genicam"] = []
        for i, c in enumerate(cfg.cameras):
            if not c.genicam.id.strip():
                raise ConfigError(f"cameras[{i}].genicam.id", "--source genicam needs each "
                                  "camera's Aravis device id (arv-tool-0.8 lists them)", cfg.source)
            out["genicam"].append(c.genicam)  # the C++ struct itself (GenicamOptions)
    if args.source == "v4l2" and not args.devices:
        raise ConfigError("--devices", "--source v4l2 needs the camera devices, e.g. "
                          "--devices /dev/video0 /dev/video1")
    elif args.source == "v4l2" and len(args.devices) != len(ids):
        raise ConfigError("--devices", f"{len(args.devices)} devices for {len(ids)} cameras")

    # The stages' options as the C++ structs themselves (the binary casts them, no key reading).
    out["extract"] = cfg.extract
    out["reconstruct"] = cfg.reconstruct
    out["label"] = cfg.label
    out["stream"] = cfg.stream
    out["tracking"] = cfg.tracking
    p = cfg.pipeline
    out["options"] = {
        "seconds": float(args.seconds),
        "paced": not args.unpaced,
        "every_frame": bool(p.every_frame),
        "queue_depth": int(p.queue_depth),
        "late_frame_ms": float(p.late_frame_ms),
        "encoder_wait_ms": float(p.encoder_wait_ms),
        "extract_threads": int(args.extract_threads),
        "use_prior": not args.no_prior,
        "tracking": not args.no_tracking and args.source in ("sim", "v4l2", "genicam"),
        "modbus_heads": args.heads == "modbus" and args.source == "sim" and not args.unpaced,
        "flush_every_frames": int(cfg.outputs.flush_every_frames),
        "slow_stage_us": int(args.slow_stage_us),
        "status_interval_s": float(args.status_interval),
        "quiet": bool(args.quiet),
        "stream": bool(cfg.outputs.stream),
        "replay_frames": int(args.replay_frames),
        "report_json": cfg.outputs.report_json,
    }
    _health_options(args, cfg, out["options"])  # H2
    out["driver_faults"] = driver_faults
    d = _take_dir(args, cfg)
    out["take_dir"] = ""
    if d is not None:
        try:
            d.mkdir(parents=True)
        except OSError as e:
            raise ConfigError("--take-dir", f"cannot create {d}: {e.strerror or e}") from None
        from .config import save_studio_config

        # The cameras the pipeline used (the calibration), so the take re-processes as recorded.
        used = copy.deepcopy(cfg)
        used.cameras = copy.deepcopy(recon_cfg.cameras)
        save_studio_config(used, d / "studio.yaml")
        model.save(d / "body.yaml")
        # The labeler options too, so that `ptmocap reprocess` labels the take as it was.
        (d / "command.json").write_text(json.dumps({"argv": list(argv),
                                                    "label_options": _recorded_label_options(cfg)}, indent=1))
        out["take_dir"] = str(d)
        out["take_path"] = str(d / "take.ptmt")
    out["metadata_json"] = json.dumps({
        "config": cfg.source, "calibration": out["calibration"], "motion": str(take_path), "created": _dt.datetime.now().isoformat(),
        "source": args.source})
    return out


def format_error(e: BaseException) -> str:
    if isinstance(e, PtmocapError):
        return str(e)
    return f"{type(e).__name__}: {e}"
