"""Wand calibration (issue 27): recovered cameras against the truth on small scenes (synthetic
projections and rendered images), the bump check, files and the command's error paths."""

from __future__ import annotations

import json

import numpy as np
import ptmocap
import pytest
from ptmocap import _core
from ptmocap.calib import CalibrationError
from ptmocap.calib import wand as W
from ptmocap.calib import wand_sim as WS
from ptmocap.cli import EXIT_ERROR, main
from ptmocap.errors import FileFormatError


def _sightings(d) -> W.Sightings:
    K = d["wand"].num_markers
    ids = [c.id for c in d["initial"]]
    return W.Sightings(
        ids,
        np.asarray(d["frames"]),
        np.asarray(d["cameras"]),
        np.asarray(d["pixels"]).reshape(-1, K, 2),
    )


def _rot_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a @ b.T) - 1) / 2, -1, 1))))


class TestSynthetic:
    def test_recovers_cameras_in_the_floor_frame(self):
        d = _core.simulate_wand_scene(4, 300, 0.1, 3)
        cal = W.calibrate_wand(d["initial"], d["wand"], _sightings(d))
        W.set_world_from_floor(cal, d["floor_centroids"], d["floor_model"])
        for e, t in zip(cal.cameras, d["truth"]):
            assert np.linalg.norm(e.center - t.center) < 6.0, e.id
            assert _rot_deg(e.rotation, t.rotation) < 0.15, e.id
            assert abs(e.intrinsics.alpha - t.intrinsics.alpha) < 2.0, e.id
        assert all(q.rms_px < 0.12 for q in cal.summary.quality)
        assert cal.suspects() == []

    def test_save_load_round_trip(self, tmp_path):
        d = _core.simulate_wand_scene(3, 150, 0.1, 4)
        cal = W.calibrate_wand(d["initial"], d["wand"], _sightings(d))
        p = W.save_wand_calibration(cal, tmp_path / "cal.json")
        cams, wand = W.load_wand_calibration(p)
        assert list(wand.offsets_mm) == list(d["wand"].offsets_mm)
        for a, b in zip(cams, cal.cameras):
            assert a.id == b.id
            np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)
            np.testing.assert_allclose(a.translation, b.translation, atol=1e-9)
            assert a.intrinsics.k1 == b.intrinsics.k1

    def test_no_sightings_is_a_clear_error(self):
        d = _core.simulate_wand_scene(3, 50, 0.1, 4)
        s = W.Sightings(
            [c.id for c in d["initial"]],
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros((0, 5, 2)),
        )
        with pytest.raises(CalibrationError, match="not found in any camera"):
            W.calibrate_wand(d["initial"], d["wand"], s)

    def test_bad_sighting_array_shapes_are_named(self):
        d = _core.simulate_wand_scene(3, 50, 0.1, 4)
        with pytest.raises(ValueError, match="pixels has 7 rows"):
            _core.calibrate_wand(
                d["initial"], d["wand"], d["frames"], d["cameras"], np.zeros((7, 2))
            )


def test_wand_and_floor_frame_parsing_errors():
    with pytest.raises(ValueError, match="cannot be told apart"):
        W.parse_wand("0,250,500")
    with pytest.raises(ValueError, match="comma-separated"):
        W.parse_wand("0,a,500")
    with pytest.raises(ValueError, match="3 or 4 markers"):
        W.parse_floor_frame("0,0,0;1,0,0")
    assert W.parse_wand("0,60,200,300,500").length_mm == 500.0


def test_detect_wand_ignores_a_cloud_without_a_wand():
    rng = np.random.default_rng(1)
    wand = W.parse_wand(W.DEFAULT_WAND_MM)
    assert _core.detect_wand(rng.uniform(0, 512, (9, 2)), wand) is None


@pytest.fixture(scope="module")
def rendered():
    """A 12 s wave, every 6th frame, and the L-frame, rendered and extracted (~1 s)."""
    cfg = ptmocap.load_studio_config()
    wave = WS.film_wave(cfg, 12.0, 6)
    floor_frames, floor_true = WS.film_floor_frame(cfg, num_frames=4)
    ids = wave.camera_ids
    wand = W.parse_wand(W.DEFAULT_WAND_MM)
    s = W.find_sightings(wave.frames, ids, wand)
    cal = W.calibrate_wand(
        W.initial_cameras(ids, [c.intrinsics.to_core() for c in cfg.cameras]), wand, s
    )
    W.set_world_from_floor(cal, W.floor_centroids(floor_frames, ids), floor_true)
    return cfg, wave, wand, cal


class TestFromImages:
    def test_reaches_the_extraction_noise_floor(self, rendered):
        _, wave, _, cal = rendered
        for q in cal.summary.quality:
            assert q.rms_px <= 1.1 * wave.noise_floor_px[q.id], q.id
        assert cal.summary.length_error_mean_mm < 0.4

    def test_cameras_match_the_simulator_truth(self, rendered):
        _, wave, _, cal = rendered
        for c, T in zip(cal.cameras, wave.true_cam_from_world):
            centre = -T[:3, :3].T @ T[:3, 3]
            assert np.linalg.norm(c.center - centre) < 3.0, c.id
            assert _rot_deg(c.rotation, T[:3, :3]) < 0.1, c.id  # 0.015 deg on the 60 s wave

    def test_bump_check_names_the_moved_camera_only(self, rendered):
        cfg, _, wand, cal = rendered
        ids = [c.id for c in cal.cameras]
        knocked = WS.moved_config(cfg, "cam3", (2.0, 0.0, 0.0), (0.0, 0.0, 0.1))
        b = W.check_bump(
            cal.cameras,
            wand,
            W.find_sightings(WS.film_wave(knocked, 5.0, 6, seed=5).frames, ids, wand),
        )
        assert b.moved == ["cam3"]
        still = W.check_bump(
            cal.cameras, wand, W.find_sightings(WS.film_wave(cfg, 5.0, 6, seed=5).frames, ids, wand)
        )
        assert still.moved == []
        assert all(c.judged for c in still.cameras)

    def test_report_names_every_camera(self, rendered):
        _, wave, _, cal = rendered
        text = W.format_wand_report(cal, wave.noise_floor_px)
        for cid in wave.camera_ids:
            assert cid in text
        assert "p95" in text and "suspect cameras: none" in text


class TestCommand:
    def test_bad_wand_is_one_line(self, tmp_path, capsys):
        rc = main(
            [
                "calibrate",
                "wand",
                "--simulate",
                "--wand",
                "0,250,500",
                "-o",
                str(tmp_path / "c.json"),
            ]
        )
        err = capsys.readouterr().err
        assert rc == EXIT_ERROR and "--wand 0,250,500" in err and "Traceback" not in err

    def test_wave_without_floor_is_refused(self, tmp_path, capsys):
        (tmp_path / "w.jsonl").write_text("")
        rc = main(
            [
                "calibrate",
                "wand",
                "--wave",
                str(tmp_path / "w.jsonl"),
                "-o",
                str(tmp_path / "c.json"),
            ]
        )
        assert rc == EXIT_ERROR and "--floor" in capsys.readouterr().err

    def test_malformed_calibration_file_is_named(self, tmp_path, capsys):
        p = tmp_path / "cal.json"
        p.write_text(
            json.dumps(
                {
                    "format": W.FORMAT_NAME,
                    "version": 1,
                    "wand_mm": [0, 60, 200, 300, 500],
                    "cameras": [{"id": "cam0"}],
                }
            )
        )
        with pytest.raises(FileFormatError, match=r"cameras\[0\]: missing 'intrinsics'"):
            W.load_wand_calibration(p)
        rc = main(["calibrate", "bump-check", "--calibration", str(p), "--simulate"])
        err = capsys.readouterr().err
        assert rc == EXIT_ERROR and "cal.json" in err and "Traceback" not in err

    def test_simulated_run_writes_and_bump_checks(self, tmp_path, capsys):
        out = tmp_path / "cal.json"
        rc = main(
            [
                "calibrate",
                "wand",
                "--simulate",
                "--wave-s",
                "8",
                "--every",
                "6",
                "--no-progress",
                "-o",
                str(out),
                "--plots",
                str(tmp_path / "plots"),
            ]
        )
        assert rc == 0
        assert (tmp_path / "plots" / "coverage.png").stat().st_size > 0
        assert (tmp_path / "plots" / "convergence.png").stat().st_size > 0
        assert (
            main(
                [
                    "calibrate",
                    "bump-check",
                    "--calibration",
                    str(out),
                    "--simulate",
                    "--wave-s",
                    "4",
                    "--every",
                    "6",
                    "--move",
                    "cam1",
                ]
            )
            == 3
        )
        assert "cam1" in capsys.readouterr().out.split("moved (image shift")[1]


def _pan_tilt_scene(noise_px: float, num_frames: int = 300, seed: int = 0):
    """Wand poses in the volume; every head aimed near the wand (nominal aim + 0.02 rad jitter),
    the true cameras project it."""
    cfg = ptmocap.load_studio_config()
    true = [c.to_core() for c in cfg.true_cameras()]
    nominal = cfg.nominal_cameras()
    wand = W.parse_wand(W.DEFAULT_WAND_MM)
    rng = np.random.default_rng(seed)
    off = np.asarray(wand.offsets_mm) - 250.0
    fr, cm, px, pt = [], [], [], []
    for f in range(num_frames):
        mid = np.array([0.0, 0.0, 1000.0]) + rng.uniform(-800, 800, 3) * [1, 1, 0.8]
        d = rng.normal(size=3)
        X = mid + off[:, None] * (d / np.linalg.norm(d))
        for c, (t, n) in enumerate(zip(true, nominal)):
            aim = n.head.aim_at(mid, 0.0, 0.5, 1e-9)
            p, tl = aim.pan + rng.normal(0, 0.02), aim.tilt + rng.normal(0, 0.02)
            t.set_angles(p, tl)
            uv, valid, inside = t.project(X)
            if np.all(valid) and np.all(inside):
                fr.append(f)
                cm.append(c)
                px.append(np.asarray(uv) + rng.normal(0, noise_px, (5, 2)))
                pt.append((p, tl))
    s = W.Sightings(
        [c.id for c in nominal],
        np.array(fr),
        np.array(cm),
        np.array(px),
        num_frames,
        {},
        np.array(pt),
    )
    return cfg, true, nominal, wand, s


def _rigid_fit_rms_mm(cams, true) -> float:
    """RMS after the best rigid fit of camera centres and points 1 m along the optical axes over
    a grid of head angles (the calibration's own world is free)."""
    A, B = [], []
    for e, t in zip(cams, true):
        for p in np.linspace(-0.3, 0.3, 4):
            for tl in np.linspace(0.35, 0.8, 3):
                for cam, out in ((e, A), (t, B)):
                    R, tr = (np.asarray(v) for v in cam.head.cam_from_world(p, tl))
                    c = -R.T @ tr
                    out += [c, c + 1000.0 * R[2]]
    A, B = np.array(A), np.array(B)
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.diag([1, 1, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return float(np.sqrt(np.mean(np.sum(((A - ca) @ R.T + cb - B) ** 2, axis=1))))


class TestPanTilt:
    def test_exact_without_noise(self):
        _, true, nominal, wand, s = _pan_tilt_scene(0.0)
        cal = W.calibrate_wand_pan_tilt(nominal, wand, s)
        assert cal.summary.rms_px < 1e-5
        assert _rigid_fit_rms_mm(cal.cameras, true) < 0.01
        # The nominal heads are millimetres off: the test can fail.
        assert _rigid_fit_rms_mm(nominal, true) > 1.0

    def test_missing_angles_are_refused(self):
        _, _, nominal, wand, s = _pan_tilt_scene(0.0, 60)
        s.pan_tilt[3, 0] = np.nan
        with pytest.raises(CalibrationError, match="1 sightings have no head angles"):
            W.calibrate_wand_pan_tilt(nominal, wand, s)

    def test_rendered_home_and_following_waves(self, rendered, tmp_path):
        cfg, wave, wand, _ = rendered
        ids = wave.camera_ids
        follow = WS.film_wave(cfg, 12.0, 6, seed=3, tracking="follow")
        s = W.pool_sightings(
            [W.find_sightings(wave.frames, ids, wand), W.find_sightings(follow.frames, ids, wand)]
        )
        cal = W.calibrate_wand_pan_tilt(cfg.nominal_cameras(), wand, s)
        for q in cal.summary.quality:  # the floor of the two waves' images
            floor = max(wave.noise_floor_px[q.id], follow.noise_floor_px[q.id])
            assert q.rms_px <= 1.1 * floor, q.id
        floor_frames, floor_true = WS.film_floor_frame(cfg, num_frames=4)
        angles = np.array([[ob.pan_rad, ob.tilt_rad] for ob in floor_frames[0].cameras])
        W.set_world_from_floor_heads(cal, W.floor_centroids(floor_frames, ids), angles, floor_true)
        assert cal.floor.rms_mm < 0.5
        true = [c.to_core() for c in cfg.true_cameras()]
        for e, t in zip(cal.cameras, true):
            assert _core.centre_error_mm(e, t, 0.0, 0.55) < 3.0, e.id
        p = W.write_pan_tilt_config(cfg, cal, tmp_path / "pt.yaml")
        back = ptmocap.load_studio_config(p)
        assert back.camera("cam2").intrinsics.k1 == pytest.approx(cal.cameras[2].intrinsics.k1)

    def test_pooling_waves_of_other_cameras_is_refused(self):
        a = W.Sightings(
            ["cam0", "cam1"], np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 5, 2))
        )
        b = W.Sightings(
            ["cam0", "cam2"], np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 5, 2))
        )
        with pytest.raises(CalibrationError, match="cameras differ"):
            W.pool_sightings([a, b])


def test_several_waves_need_pan_tilt(tmp_path, capsys):
    rc = main(["calibrate", "wand", "--wave", "a.jsonl", "--wave", "b.jsonl", "--no-floor", "-o",
               str(tmp_path / "c.json")])
    assert rc == EXIT_ERROR and "need --pan-tilt" in capsys.readouterr().err
