"""The calibration report: per camera the RMS and worst residuals, value +- sigma per parameter,
the parameters the data could not determine, and sanity checks that catch a calibration that fits
but is wrong (camera below the floor, mirrored / upside-down world, focal length far off)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _core
from .pipeline import CalibrationRun, CameraCalibration

__all__ = ["SanityIssue", "sanity_checks", "format_camera_report", "format_report"]


@dataclass
class SanityIssue:
    camera_id: str
    check: str
    message: str


def sanity_checks(cal: CameraCalibration, floor_z_mm: float = 0.0,
                  ceiling_z_mm: float | None = None, max_alpha_change: float = 0.10,
                  max_centre_shift_mm: float = 250.0,
                  max_axis_turn_deg: float = 10.0) -> list[SanityIssue]:
    """Checks against the initial (nominal) camera and the studio's floor/ceiling."""
    out: list[SanityIssue] = []
    if not cal.ok:
        return out
    est, ini = cal.camera, cal.initial
    cid = cal.camera_id
    R_e, c_e = est.head.world_from_cam(0.0, 0.0)
    R_i, c_i = ini.head.world_from_cam(0.0, 0.0)
    if c_e[2] < floor_z_mm:
        out.append(SanityIssue(cid, "below floor", f"optical centre at z = {c_e[2]:.0f} mm is "
                               f"below the floor (z = {floor_z_mm:.0f} mm): the world is upside "
                               "down or the frame's z is flipped"))
    if ceiling_z_mm is not None and c_e[2] > ceiling_z_mm + 500.0:
        out.append(SanityIssue(cid, "above ceiling", f"optical centre at z = {c_e[2]:.0f} mm is "
                               f"above the ceiling ({ceiling_z_mm:.0f} mm)"))
    if np.linalg.det(R_e) < 0:
        out.append(SanityIssue(cid, "mirrored", "camera rotation has determinant < 0"))
    pan_axis_e = _pan_axis(est.head)
    pan_axis_i = _pan_axis(ini.head)
    turn = math.degrees(math.acos(float(np.clip(pan_axis_e @ pan_axis_i, -1, 1))))
    if turn > max_axis_turn_deg:
        out.append(SanityIssue(cid, "mirrored world", f"the pan axis turned {turn:.1f} deg from "
                               "the nominal configuration: mirrored or upside-down frame "
                               "coordinates?"))
    shift = float(np.linalg.norm(c_e - c_i))
    if shift > max_centre_shift_mm:
        out.append(SanityIssue(cid, "moved", f"optical centre moved {shift:.0f} mm from the "
                               "nominal position (wrong frame units or origin?)"))
    a_e, a_i = est.intrinsics.alpha, ini.intrinsics.alpha
    if abs(a_e / a_i - 1.0) > max_alpha_change:
        out.append(SanityIssue(cid, "focal length", f"alpha = {a_e:.1f} px is "
                               f"{100 * (a_e / a_i - 1):+.0f}% from the nominal {a_i:.1f} px "
                               "(frame in the wrong units, or wrong lens in the config?)"))
    return out


def _pan_axis(head: _core.PanTiltHead) -> np.ndarray:
    """World direction of the pan axis (z of O_0 after the pan link's fixed part)."""
    ch = _core.canonical_head(head)
    th = float(np.linalg.norm(ch.base_rotation))
    if th < 1e-12:
        return np.array([0.0, 0.0, 1.0])
    k = np.asarray(ch.base_rotation) / th
    z = np.array([0.0, 0.0, 1.0])
    # Rodrigues applied to z.
    return z * math.cos(th) + np.cross(k, z) * math.sin(th) + k * (k @ z) * (1 - math.cos(th))


def _fmt_param(p: _core.ParameterEstimate) -> tuple[str, str, str]:
    if p.unit == "rad":
        v, s, u = math.degrees(p.value), math.degrees(p.sigma), "deg"
    else:
        v, s, u = p.value, p.sigma, p.unit
    if p.fixed:
        return f"{v:14.6f}", "       (fixed)", u
    return f"{v:14.6f}", (f"+- {s:10.6f}" if math.isfinite(s) else "+-        n/a"), u


def format_camera_report(cal: CameraCalibration, worst: int = 5,
                         sanity: list[SanityIssue] | None = None) -> str:
    s = cal.summary
    lines = [f"camera {cal.camera_id} ({cal.method}): {s.status.name} - {s.message}"]
    lines.append(f"  observations {s.num_observations} at {s.num_orientations} orientations of "
                 f"{s.num_markers} markers; inliers {s.num_inliers} "
                 f"({s.num_observations - s.num_inliers} outliers)")
    lines.append(f"  RMS {s.initial_rms_px:.4f} px (initial) -> {s.rms_px:.4f} px per coordinate "
                 f"(inliers); worst inlier {s.max_residual_px:.4f} px; sigma0 {s.sigma0_px:.4f} px")
    lines.append(f"  {s.iterations} LM iterations, {s.solve_time_s * 1e3:.1f} ms")
    res = np.asarray(s.residuals_px)
    if len(res):
        norm = np.linalg.norm(res, axis=1)
        order = np.argsort(-np.nan_to_num(norm, nan=np.inf))[:worst]
        o = cal.observations
        lines.append("  worst residuals:")
        for i in order:
            lines.append(f"    marker {int(o.marker_id[i]):4d} pan {math.degrees(o.pan[i]):8.3f} "
                         f"tilt {math.degrees(o.tilt[i]):8.3f} deg  |r| {norm[i]:8.3f} px"
                         f"{'' if s.inlier[i] else '  (outlier)'}")
    if s.parameters:
        lines.append("  parameters (value +- sigma; angles deg, lengths mm):")
        for p in s.parameters:
            v, sg, u = _fmt_param(p)
            note = f"  [{p.note}]" if p.note else ""
            lines.append(f"    {p.name:24s} {v} {sg} {u:3s}{note}")
    if s.unobservable:
        lines.append("  unobservable / weakly observable:")
        lines.extend(f"    {u}" for u in s.unobservable)
    if s.warnings:
        lines.append("  warnings:")
        lines.extend(f"    {w}" for w in s.warnings)
    if sanity:
        lines.append("  SANITY CHECKS FAILED:")
        lines.extend(f"    {i.check}: {i.message}" for i in sanity)
    elif cal.ok:
        lines.append("  sanity checks: ok (above floor, pan axis as nominal, focal length within "
                     "10%, centre within 250 mm of nominal)")
    return "\n".join(lines)


def format_report(run: CalibrationRun, floor_z_mm: float = 0.0,
                  ceiling_z_mm: float | None = None) -> str:
    parts = ["ptmocap pan-tilt calibration report", "=" * 36]
    parts.append("gauge: head.pan.* and head.tilt.{theta_offset,d} are fixed (absorbed exactly by "
                 "the base O_0 and the mount; see docs/calibration.md)")
    for cal in run.cameras:
        issues = sanity_checks(cal, floor_z_mm, ceiling_z_mm)
        parts.append("")
        parts.append(format_camera_report(cal, sanity=issues))
    if run.joint is not None:
        j = run.joint
        parts.append("")
        parts.append(f"joint refinement: {j.status.name} - {j.message}; {j.iterations} iterations, "
                     f"{j.solve_time_s * 1e3:.0f} ms, RMS {j.rms_px:.4f} px over all cameras")
        shift = np.asarray(j.marker_shift_mm)
        if len(shift):
            parts.append(f"  marker positions moved: median {np.median(shift):.3f} mm, max "
                         f"{shift.max():.3f} mm")
        for s in j.cameras:
            parts.append(f"  {s.camera_id}: RMS {s.rms_px:.4f} px, inliers {s.num_inliers}/"
                         f"{s.num_observations}")
    for n in run.notes:
        parts.append(n)
    if not run.ok:
        parts.append("")
        parts.append("CALIBRATION FAILED: " + "; ".join(run.failures()))
    return "\n".join(parts) + "\n"
