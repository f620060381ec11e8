"""The C++ tracking controller from Python, in closed loop through Modbus with lock-step
simulated drivers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ptmocap import _core
from ptmocap.config import load_studio_config
from ptmocap.hw import SimDrivers, open_head_links, shutdown_all


def _body(c: np.ndarray) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    return np.stack(
        [c[0] + 200 * np.cos(t), c[1] + 200 * np.sin(t), c[2] + np.linspace(-800, 800, 16)], axis=1
    )


def _axis_error(cam: _core.Camera, p: np.ndarray) -> float:
    v = p - np.asarray(cam.center)
    return math.acos(float(np.dot(v, cam.optical_axis) / np.linalg.norm(v)))


def test_update_checks_shapes():
    cfg = load_studio_config()
    cams = cfg.nominal_cameras()
    ctl = _core.TrackingController([c.head for c in cams], np.array([c.home for c in cfg.cameras]))
    with pytest.raises(ValueError, match=r"measured must be \(6, 2\)"):
        ctl.update(_body(np.zeros(3)), 0, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="start angles"):
        _core.TrackingController([c.head for c in cams], np.zeros((2, 2)))


def test_closed_loop_through_modbus_keeps_every_camera_on_the_subject():
    cfg = load_studio_config()
    for cam in cfg.cameras:  # no timeout on a loaded test machine
        cam.driver.response_timeout_ms = 1000.0
    cams = cfg.nominal_cameras()
    home = np.array([c.home for c in cfg.cameras])
    rate = cfg.frame_rate_hz
    opts = _core.TrackingOptions()
    opts.latency_s = 1.0 / rate
    ctl = _core.TrackingController([c.head for c in cams], home, opts)
    with SimDrivers(cfg, realtime=False) as sims:
        links = open_head_links(cfg, sims, stamp_with_poll_time=True)
        worst = 0.0
        for k in range(int(2.5 * rate)):
            t_ns = round(k * 1e9 / rate)
            sims.advance_to(t_ns)
            measured = np.full((len(links), 2), np.nan)
            for i, link in enumerate(links):
                assert link.poll(t_ns) == _core.HeadState.OK, link.last_error
                s = link.latest_sample()
                measured[i] = (s.pan_rad, s.tilt_rad)
            # Walk at 1.2 m/s from (-1.5, -1.5) towards +x.
            c = np.array([-1500 + 1200 * k / rate, -1500.0, 1000.0])
            if k > rate:
                for cam, cid in zip(cams, (c.id for c in cfg.cameras)):
                    srv = sims.servers[cid]
                    cam.set_angles(
                        srv.true_angle_rad(_core.Axis.PAN), srv.true_angle_rad(_core.Axis.TILT)
                    )
                    worst = max(worst, _axis_error(cam, c))
            cmds = ctl.update(_body(c), t_ns, measured)
            for link, cmd in zip(links, cmds):
                link.command(cmd.pan_rad, cmd.tilt_rad)
        assert all(s.ok for s in shutdown_all(links))
    assert worst < 0.05  # rad; half the field of view is 0.40
    log = ctl.log()
    assert log["commanded_rad"].shape == (6 * int(2.5 * rate), 2)
    assert np.isfinite(log["measured_rad"]).all()
    assert set(np.unique(log["mode"])) == {int(_core.TrackMode.TRACKING)}


def test_an_unavailable_head_gets_no_command_until_available_again():
    cfg = load_studio_config()
    cams = cfg.nominal_cameras()
    home = np.array([c.home for c in cfg.cameras])
    ctl = _core.TrackingController([c.head for c in cams], home)
    rate = cfg.frame_rate_hz
    k = 0

    def step(centre: np.ndarray, n: int) -> list:
        nonlocal k
        cmds = []
        for _ in range(n):
            cmds = ctl.update(_body(centre), round(k * 1e9 / rate))
            k += 1
        return cmds

    step(np.array([-1000.0, 500.0, 1000.0]), int(rate))
    assert ctl.num_covering == 6
    ctl.set_available(2, False)
    # Plain floats: the commands' entries are views of the controller's own state.
    frozen = (ctl.commands[2].pan_rad, ctl.commands[2].tilt_rad)
    before0 = ctl.commands[0].pan_rad
    ctl.clear_log()
    cmds = step(np.array([1500.0, -1000.0, 1000.0]), int(rate))
    assert not cmds[2].available and all(c.available for i, c in enumerate(cmds) if i != 2)
    assert (cmds[2].pan_rad, cmds[2].tilt_rad) == frozen
    assert abs(cmds[0].pan_rad - before0) > 0.1  # the others follow the subject
    assert ctl.num_covering == 5 and not ctl.available(2)
    log = ctl.log()
    assert not log["available"][log["camera"] == 2].any()
    assert log["available"][log["camera"] != 2].all()
    ctl.set_available(2, True)
    cmds = step(np.array([1500.0, -1000.0, 1000.0]), int(rate))
    assert cmds[2].available and ctl.num_covering == 6
    assert cmds[2].pan_rad != frozen[0]
    with pytest.raises(ValueError, match="camera 6 out of range"):
        ctl.set_available(6, False)
