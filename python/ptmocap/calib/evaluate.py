"""Accuracy of a calibration against the simulator's truth: optical-axis pointing error at 4 m,
and the 3D error of markers triangulated by the studio with the calibrated model.

The 3D error uses a simple linear (midpoint least-squares) triangulation of the rays through
the observed pixels -- not issue 4's reconstruction, which was not available when this was
written. Every camera tracks the test point as in the real system: it aims at it with its own
*model* (``AimAt`` on the estimated head), the *true* head executes those angles, the truth
produces the pixels (0.1 px noise), and the model unprojects them.
"""

from __future__ import annotations

import numpy as np

from .. import _core

__all__ = ["triangulate_rays", "tracking_3d_error", "pointing_errors", "reconstruction_3d_error",
           "volume_clusters"]


def triangulate_rays(centres: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Least-squares point nearest to K rays (centres (K, 3) mm, unit directions (K, 3))."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for c, d in zip(centres, directions):
        P = np.eye(3) - np.outer(d, d)
        A += P
        b += P @ c
    return np.linalg.solve(A, b)


def tracking_3d_error(models: list[_core.Camera], truths: list[_core.Camera],
                      points: np.ndarray, noise_px: float = 0.1, seed: int = 0) -> np.ndarray:
    """3D error (mm) per test point (N, 3) triangulated with ``models`` while ``truths`` (same
    order and ids) produce the pixels; NaN where fewer than two cameras see the point."""
    rng = np.random.default_rng(seed)
    err = np.full(len(points), np.nan)
    for n, X in enumerate(np.asarray(points, dtype=float)):
        cs, ds = [], []
        for model, truth in zip(models, truths):
            aim = model.head.aim_at(X, model.pan, model.tilt)
            if not aim.ok:
                continue
            t = _core.Camera(truth.id, truth.intrinsics, truth.head)
            t.set_angles(aim.pan, aim.tilt)
            px, valid, in_image = t.project(X[None, :])
            if not (valid[0] and in_image[0]):
                continue
            px = px + rng.normal(0.0, noise_px, px.shape)
            m = _core.Camera(model.id, model.intrinsics, model.head)
            m.set_angles(aim.pan, aim.tilt)
            d = m.unproject(px)[0]
            if np.all(np.isfinite(d)):
                cs.append(m.center)
                ds.append(d)
        if len(cs) >= 2:
            err[n] = np.linalg.norm(triangulate_rays(np.array(cs), np.array(ds)) - X)
    return err


def pointing_errors(model: _core.Camera, truth: _core.Camera, pan: np.ndarray,
                    tilt: np.ndarray, distance_mm: float = 4000.0) -> np.ndarray:
    """Lateral miss (mm) of the model's optical axis from the point the true axis reaches at
    ``distance_mm``, at each (pan, tilt)."""
    return np.array([_core.pointing_error_mm(model, truth, float(p), float(t), distance_mm)
                     for p, t in zip(pan, tilt)])


def reconstruction_3d_error(models: list[_core.Camera], truths: list[_core.Camera],
                            clusters: list[np.ndarray], noise_px: float = 0.1, seed: int = 0,
                            match_mm: float = 100.0) -> tuple[np.ndarray, int]:
    """3D error (mm) of issue 4's reconstruction (``ptmocap.reconstruct.Reconstructor``) run
    with ``models``, one frame per cluster of markers (M_k, 3): every camera aims at the cluster's
    centroid with its model, the true head executes the angles, the truth makes the centroids
    (``noise_px`` noise), the reconstruction (correspondence + triangulation) gets the model.
    Returns (errors of the reconstructed points matched to a true marker within ``match_mm``,
    number of true markers not reconstructed). Raises ImportError when ``ptmocap.reconstruct``
    is not available in this build."""
    from ..reconstruct import CameraObservation, Reconstructor

    rng = np.random.default_rng(seed)
    rec = Reconstructor(models)
    errors: list[float] = []
    missed = 0
    for k, pts in enumerate(clusters):
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        target = pts.mean(axis=0)
        obs = []
        for model, truth in zip(models, truths):
            aim = model.head.aim_at(target, model.pan, model.tilt)
            if not aim.ok:
                continue
            t = _core.Camera(truth.id, truth.intrinsics, truth.head)
            t.set_angles(aim.pan, aim.tilt)
            px, valid, inside = t.project(np.ascontiguousarray(pts))
            px = px[valid & inside] + rng.normal(0.0, noise_px, (int((valid & inside).sum()), 2))
            obs.append(CameraObservation(model.id, px[rng.permutation(len(px))], aim.pan,
                                         aim.tilt))
        fp = rec.reconstruct_frame(k, k * 10_000_000, obs)
        got = np.asarray(fp.positions_mm).reshape(-1, 3)
        for X in pts:
            if len(got) == 0:
                missed += 1
                continue
            d = np.linalg.norm(got - X, axis=1)
            if d.min() <= match_mm:
                errors.append(float(d.min()))
            else:
                missed += 1
    return np.array(errors), missed


def volume_clusters(num: int, floor_size_mm: tuple[float, float], markers: int = 8,
                    radius_mm: float = 400.0, seed: int = 7) -> list[np.ndarray]:
    """``num`` clusters of ``markers`` markers (a body-sized blob) in the capture volume."""
    rng = np.random.default_rng(seed)
    fx, fy = floor_size_mm
    out = []
    for _ in range(num):
        c = np.array([rng.uniform(-0.3 * fx, 0.3 * fx), rng.uniform(-0.3 * fy, 0.3 * fy),
                      rng.uniform(600.0, 1300.0)])
        out.append(c + rng.uniform(-radius_mm, radius_mm, (markers, 3)))
    return out
