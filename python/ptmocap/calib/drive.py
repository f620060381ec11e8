"""Driving the heads through a sweep over the hardware layer (issue: Modbus drivers):
``ptmocap.hw`` head links talking Modbus TCP to the simulated motor drivers
(``_core.SimDriverServer``: PID-controlled direct-drive model with a quantising encoder), in
lock-step simulated time. At each planned orientation the head is commanded, the link polls until
the axes have settled, the *encoder-reported* angles are recorded, and the frame is projected
through the true camera at the motors' *true* angles -- so the observations carry the encoder's
quantisation and the servo's residual error, as with real heads. Real drivers use the same code
(``open_head_links(cfg)`` without simulated servers) once a camera source exists.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..config import StudioConfig
from .observations import CalibrationFrameData
from .sweep import Blobs, SweepPlan

__all__ = ["drive_sweeps_modbus"]


def drive_sweeps_modbus(cfg: StudioConfig, plans: list[SweepPlan], frame: CalibrationFrameData,
                        noise_px: float = 0.1, extra_blobs_per_view: float = 0.0,
                        seed: int = 0, poll_period_ns: int = 2_000_000,
                        settle_tolerance_rad: float = 2e-4, settle_polls: int = 10,
                        timeout_s: float = 5.0) -> dict[str, list[Blobs]]:
    """Blobs per camera id for ``plans`` (see module docstring). A head has settled when its
    encoder reading is within ``settle_tolerance_rad`` of the target (a count of the 131072-count
    encoder is 4.8e-5 rad) and unchanged for ``settle_polls`` polls. Raises RuntimeError naming the
    camera and orientation when a head does not settle within ``timeout_s`` (simulated time) or
    the link reports a fault."""
    from .. import hw

    truth = {c.id: c.to_core() for c in cfg.true_cameras()}
    rng = np.random.default_rng(seed)
    out: dict[str, list[Blobs]] = {}
    ids = {c.id for c in cfg.cameras}
    for p in plans:
        if p.camera_id not in ids:
            raise RuntimeError(f"sweep plan for camera '{p.camera_id}', which is not in the studio")
    with hw.SimDrivers(cfg, realtime=False, start_enabled=True) as sims:
        links = {link.camera_id: link for link in hw.open_head_links(cfg, sims)}
        t = 0
        try:
            for plan in plans:
                link = links[plan.camera_id]
                server = sims.servers[plan.camera_id]
                views = []
                for k, (pan, tilt) in enumerate(zip(plan.pan, plan.tilt)):
                    link.command(float(pan), float(tilt))
                    still, deadline = 0, t + int(timeout_s * 1e9)
                    sample = None
                    last = (np.nan, np.nan)
                    while still < settle_polls:
                        t += poll_period_ns
                        if t > deadline:
                            raise RuntimeError(
                                f"camera '{plan.camera_id}': head did not settle at orientation "
                                f"{k} (pan {pan:.4f}, tilt {tilt:.4f} rad) within {timeout_s} s; "
                                f"link: {link.last_error or link.state}")
                        sims.advance_to(t)
                        link.poll(t)
                        sample = link.latest_sample()
                        if sample is None:
                            still = 0
                            continue
                        near = (abs(sample.pan_rad - pan) < settle_tolerance_rad and
                                abs(sample.tilt_rad - tilt) < settle_tolerance_rad)
                        steady = (sample.pan_rad, sample.tilt_rad) == last
                        last = (sample.pan_rad, sample.tilt_rad)
                        still = still + 1 if (near and steady) else 0
                    assert sample is not None
                    true_pan = server.true_angle_rad(_core.Axis.PAN)
                    true_tilt = server.true_angle_rad(_core.Axis.TILT)
                    cam = _core.Camera(plan.camera_id, truth[plan.camera_id].intrinsics,
                                       truth[plan.camera_id].head)
                    cam.set_angles(true_pan, true_tilt)
                    px, valid, inside = cam.project(np.ascontiguousarray(frame.points))
                    sel = np.flatnonzero(valid & inside)
                    pix = px[sel] + rng.normal(0.0, noise_px, (len(sel), 2))
                    mids = frame.marker_ids[sel]
                    n_extra = rng.poisson(extra_blobs_per_view) if extra_blobs_per_view > 0 else 0
                    if n_extra:
                        w, h = cam.intrinsics.width, cam.intrinsics.height
                        pix = np.vstack([pix, rng.uniform([0, 0], [w - 1, h - 1], (n_extra, 2))])
                        mids = np.concatenate([mids, -np.ones(n_extra, dtype=np.int64)])
                    order = rng.permutation(len(pix))
                    views.append(Blobs(plan.camera_id, float(sample.pan_rad),
                                       float(sample.tilt_rad), int(sample.timestamp_ns),
                                       pix[order], mids[order]))
                out[plan.camera_id] = views
        finally:
            hw.shutdown_all(list(links.values()))
    return out
