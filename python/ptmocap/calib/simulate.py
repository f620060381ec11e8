"""A simulated calibration session in the simulated studio: plan the sweep with the nominal
camera, drive the true head through it (projection through ``cfg.true_cameras()`` with
``_core.Camera``; ``ptmocap.sim`` is not used), associate the blobs with the nominal camera and
return the labelled observations, optionally with injected mis-associations."""

from __future__ import annotations

import numpy as np

from ..config import StudioConfig
from .associate import associate
from .observations import CalibrationFrameData, Observations
from .sweep import Blobs, plan_sweep, simulate_blobs

__all__ = ["simulate_session", "inject_mis_associations", "volume_points",
           "run_simulated_calibration"]


def inject_mis_associations(obs: Observations, frame: CalibrationFrameData, fraction: float,
                            seed: int = 0) -> tuple[Observations, np.ndarray]:
    """Gives ``fraction`` of the rows a wrong (random other) marker id and its position.
    Returns (new observations, mask of corrupted rows)."""
    rng = np.random.default_rng(seed)
    out = obs.select(np.ones(len(obs), dtype=bool))
    bad = rng.random(len(obs)) < fraction
    for i in np.flatnonzero(bad):
        choices = frame.marker_ids[frame.marker_ids != out.marker_id[i]]
        new = int(rng.choice(choices))
        out.marker_id[i] = new
        out.points[i] = frame.position(new)
    return out, bad


def simulate_session(cfg: StudioConfig, frame: CalibrationFrameData,
                     camera_ids: list[str] | None = None, num_orientations: int = 50,
                     noise_px: float = 0.1, extra_blobs_per_view: float = 0.0,
                     mis_association_fraction: float = 0.0, seed: int = 0,
                     views_out: dict[str, list[Blobs]] | None = None) -> Observations:
    """Observations of ``frame`` by every camera in ``camera_ids`` (default all)."""
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    truth = {c.id: c.to_core() for c in cfg.true_cameras()}
    ids = camera_ids or list(nominal)
    parts = []
    for k, cid in enumerate(ids):
        plan = plan_sweep(nominal[cid], frame, num_orientations)
        views = simulate_blobs(truth[cid], plan, frame, noise_px, extra_blobs_per_view,
                               cfg.frame_rate_hz, seed=seed + 17 * k)
        if views_out is not None:
            views_out[cid] = views
        parts.append(associate(nominal[cid], views, frame))
    obs = Observations.concatenate(parts)
    if mis_association_fraction > 0:
        obs, _ = inject_mis_associations(obs, frame, mis_association_fraction, seed + 1)
    return obs


def volume_points(cfg: StudioConfig, num: int = 200, seed: int = 5) -> np.ndarray:
    """Random marker positions in the capture volume (central 70% of the floor, 0.1-1.8 m up)."""
    rng = np.random.default_rng(seed)
    fx, fy = cfg.studio.floor_size_mm
    return np.column_stack([rng.uniform(-0.35 * fx, 0.35 * fx, num),
                            rng.uniform(-0.35 * fy, 0.35 * fy, num),
                            rng.uniform(100.0, 1800.0, num)])


def run_simulated_calibration(cfg: StudioConfig, frame: CalibrationFrameData,
                              num_orientations: int = 50, noise_px: float = 0.1,
                              extra_blobs_per_view: float = 1.0, seed: int = 0,
                              camera_ids: list[str] | None = None,
                              marker_prior_sigma_mm: float = 1.0, driver: str = "ideal"):
    """The whole simulated session: plan, drive the true heads, associate (iteratively),
    calibrate all-at-once + joint refinement, and the sequential baseline on the same
    observations. ``driver``: "ideal" (heads exactly at the planned angles) or "modbus" (through
    ptmocap.hw and the simulated motor drivers, :mod:`ptmocap.calib.drive`).
    Returns (run, sequential_run, views, truths)."""
    from .pipeline import (
        CalibrationRun,
        calibrate_camera,
        calibrate_studio_from_blobs,
        make_options,
    )

    nominal = {c.id: c for c in cfg.nominal_cameras()}
    truth = {c.id: c.to_core() for c in cfg.true_cameras()}
    ids = camera_ids or list(nominal)
    views: dict[str, list[Blobs]] = {}
    plans = [plan_sweep(nominal[cid], frame, num_orientations) for cid in ids]
    if driver == "modbus":
        from .drive import drive_sweeps_modbus

        views = drive_sweeps_modbus(cfg, plans, frame, noise_px, extra_blobs_per_view, seed)
    elif driver == "ideal":
        for k, (cid, plan) in enumerate(zip(ids, plans)):
            views[cid] = simulate_blobs(truth[cid], plan, frame, noise_px, extra_blobs_per_view,
                                        cfg.frame_rate_hz, seed=seed + 17 * k)
    else:
        raise ValueError(f"driver must be 'ideal' or 'modbus', got {driver!r}")
    opts = make_options()
    run = calibrate_studio_from_blobs(cfg, views, frame, opts, joint=True,
                                      marker_prior_sigma_mm=marker_prior_sigma_mm)
    seq = CalibrationRun([calibrate_camera(nominal[c.camera_id], c.observations, frame, opts,
                                           sequential=True) for c in run.cameras], frame)
    return run, seq, views, truth
