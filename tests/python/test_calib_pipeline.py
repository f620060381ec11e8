"""The calibration pipeline on the simulated studio: sweep planning, association robust to extra
blobs, iterative association + solve, robustness to mis-associations, the YAML written only on
success, sanity checks, the CLI, plots."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from ptmocap import _core, load_studio_config
from ptmocap.calib import (
    CalibrationError,
    CalibrationFrameData,
    associate_view,
    calibrate_camera,
    calibrate_from_blobs,
    calibrate_studio,
    default_frame,
    format_report,
    inject_mis_associations,
    plan_sweep,
    pointing_errors,
    read_observations,
    sanity_checks,
    tracking_3d_error,
    write_calibrated_config,
    write_observations,
)
from ptmocap.calib.simulate import simulate_session, volume_points
from ptmocap.cli import main as cli_main

S = _core.CalibStatus


@pytest.fixture(scope="module")
def setup():
    cfg = load_studio_config()
    frame = default_frame(tuple(cfg.studio.floor_size_mm))
    nominal = {c.id: c for c in cfg.nominal_cameras()}
    truth = {c.id: c.to_core() for c in cfg.true_cameras()}
    return cfg, frame, nominal, truth


@pytest.fixture(scope="module")
def session(setup):
    """Two cameras, 40 orientations each, one extra blob per view on average."""
    cfg, frame, nominal, truth = setup
    views = {}
    obs = simulate_session(cfg, frame, ["cam0", "cam3"], num_orientations=40,
                           extra_blobs_per_view=1.0, seed=2, views_out=views)
    return obs, views


def test_plan_covers_image_and_joint_range(setup):
    cfg, frame, nominal, truth = setup
    plan = plan_sweep(nominal["cam1"], frame, 40)
    assert len(plan) == 40
    assert plan.expected_visible.min() >= 8
    assert np.ptp(plan.pan) > 0.5 and np.ptp(plan.tilt) > 0.4
    cam = _core.Camera("c", nominal["cam1"].intrinsics, nominal["cam1"].head)
    cells = set()
    for p, t in zip(plan.pan, plan.tilt):
        cam.set_angles(p, t)
        px, valid, inside = cam.project(frame.points)
        for u, v in px[valid & inside]:
            cells.add((int(np.clip(u, 0, 511) // 128), int(np.clip(v, 0, 511) // 128)))
    assert len(cells) == 16  # every 128 px cell of the 512 x 512 image is covered


def test_association_with_extra_blobs_is_correct(setup, session):
    cfg, frame, nominal, truth = setup
    obs, views = session
    wrong = total = 0
    for v in views["cam0"]:
        ids, idx = associate_view(nominal["cam0"], v, frame)
        total += len(ids)
        wrong += int(np.sum(v.true_marker_ids[idx] != ids))
    assert total > 0.8 * sum(int(np.sum(v.true_marker_ids >= 0)) for v in views["cam0"])
    # With the nominal camera (tens of px off at the edges) a few slip through; the solver's
    # robust loss takes them, and re-association with the calibrated camera removes them.
    assert wrong <= 0.01 * total
    cal = calibrate_camera(nominal["cam0"], obs, frame)
    assert cal.ok
    wrong = total = 0
    for v in views["cam0"]:
        ids, idx = associate_view(cal.camera, v, frame, gate_px=3.0, remove_median_shift=False)
        total += len(ids)
        wrong += int(np.sum(v.true_marker_ids[idx] != ids))
    assert wrong == 0
    assert total >= sum(int(np.sum(v.true_marker_ids >= 0)) for v in views["cam0"]) - 5


def test_iterative_association_then_solve_reaches_the_goals(setup, session):
    cfg, frame, nominal, truth = setup
    obs, views = session
    cal = calibrate_from_blobs(nominal["cam0"], views["cam0"], frame)
    assert cal.ok, cal.summary.message
    s = cal.summary
    assert abs(s.rms_px / 0.1 - 1) < 0.05
    pan = np.array([v.pan for v in views["cam0"]])
    tilt = np.array([v.tilt for v in views["cam0"]])
    assert pointing_errors(cal.camera, truth["cam0"], pan, tilt).max() < 0.5
    # The second association (calibrated model, 3 px gate) finds more markers than the first.
    assert s.num_observations > len(obs.for_camera("cam0"))


def test_five_percent_mis_associations_within_ten_percent(setup, session):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    mine = obs.for_camera("cam3")
    dirty, bad = inject_mis_associations(mine, frame, 0.05, seed=9)
    ref = calibrate_camera(nominal["cam3"], mine.select(~bad), frame)
    clean = calibrate_camera(nominal["cam3"], mine, frame)
    d = calibrate_camera(nominal["cam3"], dirty, frame)
    assert d.ok, d.summary.message
    assert d.summary.num_observations - d.summary.num_inliers == int(bad.sum())
    assert abs(d.summary.rms_px / clean.summary.rms_px - 1) < 0.10
    for pr, pd in zip(ref.summary.parameters, d.summary.parameters):
        if not pr.fixed:
            assert abs(pd.value - pr.value) < 0.1 * pr.sigma, pr.name
    plain = calibrate_camera(nominal["cam3"], dirty, frame,
                             _core_options(robust_loss=_core.RobustLoss.NONE,
                                           max_outlier_fraction=0.99))
    pan, tilt = mine.pan, mine.tilt
    assert (pointing_errors(plain.camera, truth["cam3"], pan, tilt).max()
            > 3 * pointing_errors(d.camera, truth["cam3"], pan, tilt).max())


def _core_options(**kw):
    o = _core.PanTiltCalibrationOptions()
    for k, v in kw.items():
        setattr(o, k, v)
    return o


def test_studio_calibration_lowers_3d_error_and_writes_yaml(setup, session, tmp_path):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    run = calibrate_studio(cfg, obs, frame, ["cam0", "cam3"], joint=True)
    assert run.ok, run.failures()
    assert run.joint is not None and run.joint.status == S.SUCCESS
    out = tmp_path / "cal.yaml"
    write_calibrated_config(cfg, run, out)
    back = {c.id: c for c in load_studio_config(out).nominal_cameras()}
    pts = volume_points(cfg, 60)
    ids = ["cam0", "cam3"]
    e_nom = tracking_3d_error([nominal[i] for i in ids], [truth[i] for i in ids], pts, seed=1)
    e_cal = tracking_3d_error([back[i] for i in ids], [truth[i] for i in ids], pts, seed=1)
    ok = np.isfinite(e_nom) & np.isfinite(e_cal)
    assert ok.sum() > 30
    assert np.median(e_cal[ok]) < 0.2 * np.median(e_nom[ok])
    # Untouched cameras keep their nominal blocks; limits and home survive.
    new = load_studio_config(out)
    assert new.camera("cam1").head == cfg.camera("cam1").head
    assert new.camera("cam0").head.tilt_limits_deg == cfg.camera("cam0").head.tilt_limits_deg


def test_failed_calibration_writes_nothing(setup, session, tmp_path):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    few = obs.for_camera("cam0").select(np.arange(len(obs.for_camera("cam0"))) < 20)
    run = calibrate_studio(cfg, few, frame, ["cam0"])
    assert not run.ok
    out = tmp_path / "existing.yaml"
    out.write_text("previous calibration\n")
    with pytest.raises(CalibrationError, match="nothing written.*cam0: TOO_FEW_OBSERVATIONS"):
        write_calibrated_config(cfg, run, out)
    assert out.read_text() == "previous calibration\n"
    assert list(tmp_path.iterdir()) == [out]  # no temporary left behind


def test_sanity_checks_catch_a_wrong_frame_scale(setup, session, tmp_path):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    mine = obs.for_camera("cam0")
    # Frame coordinates in the wrong unit (x 1.25): fits, but the camera moves and alpha changes.
    scaled = copy.deepcopy(mine)
    scaled.points = scaled.points * 1.25
    f2 = CalibrationFrameData(frame.marker_ids, frame.points * 1.25)
    cal = calibrate_camera(nominal["cam0"], scaled, f2)
    # A scaled world fits exactly (projection is scale-free): only the sanity checks catch it,
    # and they keep it from being written.
    assert cal.ok, cal.summary.message
    issues = sanity_checks(cal, floor_z_mm=0.0)
    assert "moved" in {i.check for i in issues}, issues
    from ptmocap.calib import CalibrationRun

    run = CalibrationRun([cal], f2)
    out = tmp_path / "cal.yaml"
    with pytest.raises(CalibrationError, match="sanity checks failed.*moved"):
        write_calibrated_config(cfg, run, out)
    assert not out.exists()
    write_calibrated_config(cfg, run, out, force=True)
    assert out.exists()


def test_sanity_checks_catch_a_mirrored_world(setup, session):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    mine = obs.for_camera("cam0")
    # The frame's z flipped (floor markers below the floor): the fit must not pass silently.
    flipped = copy.deepcopy(mine)
    flipped.points = flipped.points * np.array([1.0, 1.0, -1.0])
    f2 = CalibrationFrameData(frame.marker_ids, frame.points * np.array([1.0, 1.0, -1.0]))
    cal = calibrate_camera(nominal["cam0"], flipped, f2)
    # No proper rotation maps a mirrored frame onto the images: the solve fails loudly.
    assert cal.summary.status == S.TOO_MANY_OUTLIERS, cal.summary.message


def test_report_lists_parameters_and_gauge(setup, session):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    run = calibrate_studio(cfg, obs, frame, ["cam0"], joint=False)
    text = format_report(run, 0.0, cfg.studio.ceiling_height_mm)
    assert "head.tilt.a" in text and "+-" in text
    assert "gauge" in text and "(fixed)" in text
    assert "worst residuals" in text
    assert "sanity checks: ok" in text


def test_cli_pantilt_writes_yaml_report_and_plots(setup, session, tmp_path):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    p = tmp_path / "obs.csv"
    write_observations(p, obs)
    assert len(read_observations(p)) == len(obs)
    out = tmp_path / "cal.yaml"
    rc = cli_main(["calibrate", "pantilt", "--observations", str(p), "--camera", "cam0", "-o",
                   str(out), "--plots", str(tmp_path / "plots"), "--report",
                   str(tmp_path / "r.txt")])
    assert rc == 0
    assert load_studio_config(out).camera("cam0").intrinsics.k1 < -0.05  # distortion found
    assert (tmp_path / "plots" / "convergence.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "residuals_cam0.png").stat().st_size > 1000
    assert "cam0" in (tmp_path / "r.txt").read_text()


def test_cli_failure_keeps_existing_file(setup, session, tmp_path, capsys):
    cfg, frame, nominal, truth = setup
    obs, _ = session
    p = tmp_path / "obs.csv"
    write_observations(p, obs.for_camera("cam0").select(np.arange(len(obs.for_camera("cam0")))
                                                        < 30))
    out = tmp_path / "cal.yaml"
    out.write_text("keep me\n")
    rc = cli_main(["calibrate", "pantilt", "--observations", str(p), "--camera", "cam0", "-o",
                   str(out)])
    assert rc == 1
    assert out.read_text() == "keep me\n"
    assert "TOO_FEW_OBSERVATIONS" in capsys.readouterr().err


def test_cli_unknown_camera(setup, session, tmp_path, capsys):
    obs, _ = session
    p = tmp_path / "obs.csv"
    write_observations(p, obs)
    rc = cli_main(["calibrate", "pantilt", "--observations", str(p), "--camera", "camX", "-o",
                   str(tmp_path / "o.yaml")])
    assert rc == 1
    assert "camX" in capsys.readouterr().err


def test_reconstruction_uses_the_written_yaml_with_lower_3d_error(setup, session, tmp_path):
    """Issue 4's reconstruction with the calibrated YAML vs the nominal configuration."""
    rec = pytest.importorskip("ptmocap.reconstruct")
    if not hasattr(_core, "Reconstructor"):
        pytest.skip("this build has no reconstruct stage")
    del rec
    from ptmocap.calib.evaluate import reconstruction_3d_error, volume_clusters

    cfg, frame, nominal, truth = setup
    obs, _ = session
    run = calibrate_studio(cfg, obs, frame, ["cam0", "cam3"], joint=True)
    out = tmp_path / "cal.yaml"
    write_calibrated_config(cfg, run, out)
    back = {c.id: c for c in load_studio_config(out).nominal_cameras()}
    ids = ["cam0", "cam3"]
    clusters = volume_clusters(15, tuple(cfg.studio.floor_size_mm), markers=6)
    e_nom, _ = reconstruction_3d_error([nominal[i] for i in ids], [truth[i] for i in ids],
                                       clusters, seed=2)
    e_cal, missed = reconstruction_3d_error([back[i] for i in ids], [truth[i] for i in ids],
                                            clusters, seed=2)
    assert len(e_cal) >= 0.8 * sum(len(c) for c in clusters)
    assert np.median(e_cal) < 0.2 * np.median(e_nom)


def test_sanity_check_logic(setup, session):
    """Each check fires on its own condition (floor above the camera, focal length far from the
    initial one, pan axis turned) and stays quiet on the good calibration."""
    from ptmocap.calib import CameraCalibration

    cfg, frame, nominal, truth = setup
    obs, _ = session
    cal = calibrate_camera(nominal["cam0"], obs, frame)
    assert cal.ok
    assert sanity_checks(cal, 0.0, cfg.studio.ceiling_height_mm) == []
    assert [i.check for i in sanity_checks(cal, floor_z_mm=5000.0)] == ["below floor"]
    intr = nominal["cam0"].intrinsics
    intr.alpha *= 1.5
    other = CameraCalibration("cam0", cal.summary, cal.observations,
                              _core.Camera("cam0", intr, nominal["cam0"].head))
    assert [i.check for i in sanity_checks(other)] == ["focal length"]
    flipped = _core.PanTiltHead.ceiling_mounted(nominal["cam0"].center, 0.0)
    flipped.base_rotation = np.zeros(3)  # pan axis up instead of down
    other = CameraCalibration("cam0", cal.summary, cal.observations,
                              _core.Camera("cam0", nominal["cam0"].intrinsics, flipped))
    assert "mirrored world" in [i.check for i in sanity_checks(other)]


def test_sweep_driven_over_modbus_calibrates_to_the_goals(setup):
    """Heads commanded over Modbus TCP (ptmocap.hw) to the simulated motor drivers: the
    observations carry encoder-reported angles (quantised, servo residual) and still calibrate."""
    if not hasattr(_core, "SimDriverServer"):
        pytest.skip("this build has no hw stage")
    from ptmocap.calib.drive import drive_sweeps_modbus

    cfg, frame, nominal, truth = setup
    plan = plan_sweep(nominal["cam2"], frame, 30)
    views = drive_sweeps_modbus(cfg, [plan], frame, noise_px=0.1, seed=3)["cam2"]
    assert len(views) == 30
    # Reported angles are the encoder's, near (not at) the planned ones.
    dp = np.array([v.pan for v in views]) - plan.pan
    assert np.abs(dp).max() < 2e-4 and np.abs(dp).max() > 0
    cal = calibrate_from_blobs(nominal["cam2"], views, frame)
    assert cal.ok, cal.summary.message
    assert abs(cal.summary.rms_px / 0.1 - 1) < 0.05
    pan = np.array([v.pan for v in views])
    tilt = np.array([v.tilt for v in views])
    assert pointing_errors(cal.camera, truth["cam2"], pan, tilt).max() < 0.5
