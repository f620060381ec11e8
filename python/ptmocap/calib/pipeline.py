"""Calibration runs: one camera, all cameras + joint refinement, and writing the calibrated
studio YAML (only after every solve succeeded; atomic temp file + rename).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from ..config import CameraConfig, HeadConfig, IntrinsicsConfig, StudioConfig, save_studio_config
from ..errors import PtmocapError
from .associate import associate
from .observations import CalibrationFrameData, Observations
from .sweep import Blobs

__all__ = [
    "CalibrationError",
    "CameraCalibration",
    "CalibrationRun",
    "make_options",
    "calibrate_camera",
    "calibrate_studio",
    "calibrate_from_blobs",
    "calibrate_studio_from_blobs",
    "apply_calibration",
    "calibrated_cameras",
    "write_calibrated_config",
]


class CalibrationError(PtmocapError):
    """A calibration did not succeed; the message says which camera and why."""


@dataclass
class CameraCalibration:
    """One camera's result: the C++ summary plus the observations it was fitted to."""

    camera_id: str
    summary: _core.PanTiltCalibrationSummary
    observations: Observations
    initial: _core.Camera
    method: str = "all-at-once"  # or "sequential", "joint"

    @property
    def ok(self) -> bool:
        return self.summary.status == _core.CalibStatus.SUCCESS

    @property
    def camera(self) -> _core.Camera:
        return self.summary.to_camera()


@dataclass
class CalibrationRun:
    cameras: list[CameraCalibration]
    frame: CalibrationFrameData
    joint: _core.JointCalibrationSummary | None = None
    refined_frame: CalibrationFrameData | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        single_ok = all(c.ok for c in self.cameras)
        return single_ok and (self.joint is None or
                              self.joint.status == _core.CalibStatus.SUCCESS)

    def failures(self) -> list[str]:
        out = [f"{c.camera_id}: {c.summary.status.name}: {c.summary.message}"
               for c in self.cameras if not c.ok]
        if self.joint is not None and self.joint.status != _core.CalibStatus.SUCCESS:
            out.append(f"joint refinement: {self.joint.status.name}: {self.joint.message}")
        return out


def make_options(loss: str = "cauchy", loss_scale_px: float = 1.0,
                 outlier_threshold_px: float = 2.0,
                 **kw: object) -> _core.PanTiltCalibrationOptions:
    """PanTiltCalibrationOptions from keyword arguments (names as in the C++ Options)."""
    o = _core.PanTiltCalibrationOptions()
    o.robust_loss = {"none": _core.RobustLoss.NONE, "huber": _core.RobustLoss.HUBER,
                     "cauchy": _core.RobustLoss.CAUCHY}[loss.lower()]
    o.loss_scale_px = loss_scale_px
    o.outlier_threshold_px = outlier_threshold_px
    for k, v in kw.items():
        if not hasattr(o, k):
            raise ValueError(f"unknown calibration option '{k}'")
        setattr(o, k, v)
    ok, why = o.check()
    if not ok:
        raise ValueError(f"calibration options: {why}")
    return o


def calibrate_camera(initial: _core.Camera, obs: Observations, frame: CalibrationFrameData,
                     options: _core.PanTiltCalibrationOptions | None = None,
                     sequential: bool = False) -> CameraCalibration:
    """Calibrates one camera from its observations (rows of other cameras are ignored)."""
    mine = obs.for_camera(initial.id)
    opts = options or make_options()
    fn = _core.calibrate_pan_tilt_sequential if sequential else _core.calibrate_pan_tilt
    s = fn(initial, frame.to_core(), options=opts, **mine.core_arrays())
    return CameraCalibration(initial.id, s, mine, initial,
                             "sequential" if sequential else "all-at-once")


def calibrate_studio(cfg: StudioConfig, obs: Observations, frame: CalibrationFrameData,
                     camera_ids: list[str] | None = None,
                     options: _core.PanTiltCalibrationOptions | None = None,
                     joint: bool = True, marker_prior_sigma_mm: float = 1.0,
                     sequential: bool = False) -> CalibrationRun:
    """Calibrates the cameras ``camera_ids`` (default: every camera with observations) from
    their nominal configuration, then (``joint``) refines all of them together with the marker
    positions (prior sigma ``marker_prior_sigma_mm``; <= 0 holds the frame fixed)."""
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    ids = camera_ids or [c for c in obs.camera_ids]
    unknown = [c for c in ids if c not in nominal]
    if unknown:
        raise CalibrationError(f"camera(s) {unknown} are not in the studio configuration "
                               f"(cameras: {list(nominal)})")
    missing = [c for c in ids if c not in obs.camera_ids]
    if missing:
        raise CalibrationError(f"no observations of camera(s) {missing} in "
                               f"{obs.source or 'the observations'}")
    opts = options or make_options()
    run = CalibrationRun([calibrate_camera(nominal[c], obs, frame, opts, sequential) for c in ids],
                         frame)
    if joint and len(ids) >= 1 and all(c.ok for c in run.cameras) and not sequential:
        jo = _core.JointCalibrationOptions()
        jo.camera = opts
        jo.marker_prior_sigma_mm = marker_prior_sigma_mm
        cams = [c.camera for c in run.cameras]
        per = [c.observations.core_arrays() for c in run.cameras]
        run.joint = _core.calibrate_joint(cams, frame.to_core(), per, jo)
        if run.joint.status == _core.CalibStatus.SUCCESS:
            rf = run.joint.refined_frame
            run.refined_frame = CalibrationFrameData(np.array(rf.marker_ids), rf.points_in_world)
    return run


def calibrate_from_blobs(initial: _core.Camera, views: list[Blobs], frame: CalibrationFrameData,
                         options: _core.PanTiltCalibrationOptions | None = None,
                         coarse_gate_px: float = 25.0, fine_gate_px: float = 3.0,
                         rounds: int = 2) -> CameraCalibration:
    """Associate with the current estimate, calibrate, re-associate with the result (tight gate),
    calibrate again. Returns the last calibration (its observations are the last association)."""
    cam = initial
    result: CameraCalibration | None = None
    for r in range(rounds):
        gate = coarse_gate_px if r == 0 else fine_gate_px
        obs = associate(cam, views, frame, gate_px=gate, remove_median_shift=(r == 0))
        result = calibrate_camera(initial, obs, frame, options)
        if not result.ok:
            return result
        cam = result.camera
    assert result is not None
    return result


def calibrate_studio_from_blobs(cfg: StudioConfig, views: dict[str, list[Blobs]],
                                frame: CalibrationFrameData,
                                options: _core.PanTiltCalibrationOptions | None = None,
                                joint: bool = True,
                                marker_prior_sigma_mm: float = 1.0) -> CalibrationRun:
    """Associates and calibrates every camera in ``views`` (camera id -> its views) from the
    nominal configuration (:func:`calibrate_from_blobs`), then the joint refinement."""
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    opts = options or make_options()
    cams = [calibrate_from_blobs(nominal[cid], v, frame, opts) for cid, v in views.items()]
    run = CalibrationRun(cams, frame)
    if joint and all(c.ok for c in cams):
        jo = _core.JointCalibrationOptions()
        jo.camera = opts
        jo.marker_prior_sigma_mm = marker_prior_sigma_mm
        run.joint = _core.calibrate_joint([c.camera for c in cams], frame.to_core(),
                                          [c.observations.core_arrays() for c in cams], jo)
        if run.joint.status == _core.CalibStatus.SUCCESS:
            rf = run.joint.refined_frame
            run.refined_frame = CalibrationFrameData(np.array(rf.marker_ids), rf.points_in_world)
    return run


def apply_calibration(cfg: StudioConfig, cameras: list[tuple[str, _core.Camera]]) -> StudioConfig:
    """A copy of ``cfg`` with the intrinsics and head blocks of the given cameras replaced (joint
    limits, home and driver kept)."""
    out = copy.deepcopy(cfg)
    for cam_id, cam in cameras:
        cc: CameraConfig = out.camera(cam_id)
        head = HeadConfig.from_core(cam.head)
        head.pan_limits_deg = cc.head.pan_limits_deg
        head.tilt_limits_deg = cc.head.tilt_limits_deg
        cc.head = head
        intr = IntrinsicsConfig.from_core(cam.intrinsics)
        cc.intrinsics = intr
    return out


def calibrated_cameras(run: CalibrationRun) -> list[tuple[str, _core.Camera]]:
    """The final camera of every calibrated camera (the joint refinement's when it ran)."""
    if run.joint is not None and run.joint.status == _core.CalibStatus.SUCCESS:
        return [(s.camera_id, s.to_camera()) for s in run.joint.cameras]
    return [(c.camera_id, c.camera) for c in run.cameras]


def write_calibrated_config(cfg: StudioConfig, run: CalibrationRun,
                            path: str | os.PathLike, force: bool = False) -> StudioConfig:
    """Writes ``cfg`` with the calibrated camera blocks to ``path`` -- only if every solve
    succeeded and passed the sanity checks (camera below the floor, mirrored world, focal length
    or position far from nominal; ``force`` skips the sanity checks, never a failed solve);
    otherwise raises CalibrationError and leaves ``path`` untouched. Atomic write."""
    if not run.ok:
        raise CalibrationError("calibration failed, nothing written to "
                               f"{os.fspath(path)}: " + "; ".join(run.failures()))
    if not force:
        from .report import sanity_checks

        issues = [i for c in run.cameras
                  for i in sanity_checks(c, 0.0, cfg.studio.ceiling_height_mm)]
        if issues:
            raise CalibrationError(
                f"sanity checks failed, nothing written to {os.fspath(path)} (use --force to "
                "write anyway): " + "; ".join(f"{i.camera_id}: {i.check}: {i.message}"
                                              for i in issues))
    new = apply_calibration(cfg, calibrated_cameras(run))
    save_studio_config(new, path)
    return new
