"""The C++ solver through the bindings: recovery within 3 sigma on the default studio, and
bad input reported as a status with a message, never as a silently wrong camera."""

from __future__ import annotations

import numpy as np
import pytest
from ptmocap import _core, load_studio_config
from ptmocap.calib import (
    associate,
    calibrate_camera,
    default_frame,
    make_options,
    plan_sweep,
    pointing_errors,
    simulate_blobs,
)

S = _core.CalibStatus


@pytest.fixture(scope="module")
def studio():
    cfg = load_studio_config()
    frame = default_frame(tuple(cfg.studio.floor_size_mm))
    nominal = cfg.nominal_cameras()[0]
    truth = cfg.true_cameras()[0].to_core()
    plan = plan_sweep(nominal, frame, 50)
    views = simulate_blobs(truth, plan, frame, noise_px=0.1, seed=4)
    obs = associate(nominal, views, frame)
    return cfg, frame, nominal, truth, plan, obs


def _true_params(truth):
    return np.concatenate([truth.intrinsics.to_params(),
                           _core.canonical_head(truth.head).to_params()])


def test_recovers_truth_within_three_sigma(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    cal = calibrate_camera(nominal, obs, frame)
    s = cal.summary
    assert s.status == S.SUCCESS, s.message
    t = _true_params(truth)
    free = [p for p in s.parameters if not p.fixed]
    assert len(free) == 21
    for i, p in enumerate(s.parameters):
        if p.fixed:
            continue
        assert np.isfinite(p.sigma) and p.sigma > 0, p.name
        assert abs(p.value - t[i]) < 3 * p.sigma, f"{p.name}: {p.value} +- {p.sigma} vs {t[i]}"
    cov = np.asarray(s.covariance)
    assert cov.shape == (27, 27)
    np.testing.assert_allclose(np.sqrt(np.diag(cov)), [p.sigma for p in s.parameters], rtol=1e-9)
    floor = 0.1 * np.sqrt(1 - 21 / (2 * s.num_observations))
    assert abs(s.rms_px / floor - 1) < 0.05
    pe = pointing_errors(cal.camera, truth, plan.pan, plan.tilt)
    assert pe.max() < 0.5
    assert pointing_errors(nominal, truth, plan.pan, plan.tilt).min() > 5.0


def test_all_at_once_beats_sequential(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    a = calibrate_camera(nominal, obs, frame)
    q = calibrate_camera(nominal, obs, frame, sequential=True)
    assert a.summary.rms_px < q.summary.rms_px
    assert (pointing_errors(a.camera, truth, plan.pan, plan.tilt).max()
            < pointing_errors(q.camera, truth, plan.pan, plan.tilt).max())


def test_array_length_mismatch_is_value_error(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    arr = obs.core_arrays()
    arr["tilt"] = arr["tilt"][:-1]
    with pytest.raises(ValueError, match="tilt has"):
        _core.calibrate_pan_tilt(nominal, frame.to_core(), **arr)


def test_unknown_marker_is_named(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    arr = obs.core_arrays()
    arr["marker_ids"] = arr["marker_ids"].copy()
    arr["marker_ids"][3] = 4242
    s = _core.calibrate_pan_tilt(nominal, frame.to_core(), **arr)
    assert s.status == S.INVALID_INPUT
    assert "observation 3" in s.message and "4242" in s.message
    assert not s.is_valid()[0]


def test_one_axis_sweep_is_unobservable(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    arr = obs.core_arrays()
    arr["tilt"] = np.full_like(arr["tilt"], arr["tilt"][0])
    s = _core.calibrate_pan_tilt(nominal, frame.to_core(), **arr)
    assert s.status == S.UNOBSERVABLE
    assert "tilt joint" in s.message


def test_too_few_observations(studio):
    cfg, frame, nominal, truth, plan, obs = studio
    arr = {k: v[:25] for k, v in obs.core_arrays().items()}
    s = _core.calibrate_pan_tilt(nominal, frame.to_core(), **arr)
    assert s.status == S.TOO_FEW_OBSERVATIONS
    assert "25 observations" in s.message


def test_options_are_checked():
    with pytest.raises(ValueError, match="loss_scale_px"):
        make_options(loss_scale_px=-1.0)
    with pytest.raises(ValueError, match="unknown calibration option 'nope'"):
        make_options(nope=1)


def test_all_markers_at_one_depth_is_unobservable(studio):
    """Markers on a sphere around the head: focal length and camera distance trade off."""
    cfg, frame, nominal, truth, plan, obs = studio
    rng = np.random.default_rng(0)
    d = rng.normal(size=(40, 3))
    d[:, 2] = -np.abs(d[:, 2]) - 0.8
    d /= np.linalg.norm(d, axis=1)[:, None]
    pts = nominal.center + 3500.0 * d
    pts = pts[pts[:, 2] > 0]
    from ptmocap.calib import CalibrationFrameData

    sphere = CalibrationFrameData(np.arange(len(pts)), pts)
    p = plan_sweep(nominal, sphere, 50)
    o = associate(nominal, simulate_blobs(truth, p, sphere, 0.1, seed=1), sphere)
    s = calibrate_camera(nominal, o, sphere).summary
    assert s.status == S.UNOBSERVABLE
    assert "intrinsics.alpha" in s.message
    assert any("alpha" in u for u in s.unobservable)
