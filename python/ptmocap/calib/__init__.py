"""Pan-tilt camera calibration (issue 6): observation I/O, sweep planning, association, the
all-at-once solver (C++ / Ceres via ``ptmocap._core``), reports and plots. See
docs/calibration.md."""

from __future__ import annotations

from .associate import associate, associate_view
from .evaluate import pointing_errors, tracking_3d_error, triangulate_rays
from .observations import (
    OBSERVATION_COLUMNS,
    CalibrationFrameData,
    Observations,
    default_frame,
    read_frame,
    read_observations,
    write_frame,
    write_observations,
)
from .pipeline import (
    CalibrationError,
    CalibrationRun,
    CameraCalibration,
    apply_calibration,
    calibrate_camera,
    calibrate_from_blobs,
    calibrate_studio,
    calibrate_studio_from_blobs,
    calibrated_cameras,
    make_options,
    write_calibrated_config,
)
from .report import format_report, sanity_checks
from .simulate import inject_mis_associations, simulate_session
from .sweep import Blobs, SweepPlan, plan_sweep, simulate_blobs

__all__ = [
    "OBSERVATION_COLUMNS",
    "Blobs",
    "CalibrationError",
    "CalibrationFrameData",
    "CalibrationRun",
    "CameraCalibration",
    "Observations",
    "SweepPlan",
    "apply_calibration",
    "associate",
    "associate_view",
    "calibrate_camera",
    "calibrate_from_blobs",
    "calibrate_studio",
    "calibrate_studio_from_blobs",
    "calibrated_cameras",
    "default_frame",
    "format_report",
    "inject_mis_associations",
    "make_options",
    "plan_sweep",
    "pointing_errors",
    "read_frame",
    "read_observations",
    "sanity_checks",
    "simulate_blobs",
    "simulate_session",
    "tracking_3d_error",
    "triangulate_rays",
    "write_calibrated_config",
    "write_frame",
    "write_observations",
]
