"""ptmocap.sim.SimulatedStudio and `ptmocap simulate` on the shipped take."""

from __future__ import annotations

import copy

import numpy as np
import ptmocap
import pytest
from ptmocap import _core, sim
from ptmocap.cli import main
from ptmocap.sim.files import read_encoders, read_images, read_truth


def _cfg(**render) -> ptmocap.StudioConfig:
    cfg = ptmocap.load_studio_config()
    for k, v in render.items():
        setattr(cfg.simulation.render, k, v)
    return cfg


@pytest.fixture(scope="module")
def walk_frames() -> list[sim.SimFrame]:
    """Every 9th frame of the shipped walk (the motors run forward through the skipped ones)."""
    st = sim.SimulatedStudio(_cfg())
    return [st.render(k) for k in range(0, st.num_frames, 9)]


def test_frame_api_shapes(walk_frames: list[sim.SimFrame]) -> None:
    f = walk_frames[40]
    c, m = 6, 30
    assert len(f.images) == c and f.images[0].shape == (512, 512) and f.images[0].dtype == np.uint8
    assert f.image_stack.shape == (c, 512, 512)
    assert f.truth.points.shape == (m, 3) and len(f.truth.labels) == m
    assert f.truth.pixels.shape == (c, m, 2)
    assert f.truth.drawn.shape == (c, m) and f.truth.drawn.dtype == bool
    assert f.truth.pan_tilt.shape == (c, 2)
    assert f.truth.cam_from_world.shape == (c, 4, 4)
    assert f.encoder_counts.shape == (c, 2) and f.encoder_counts.dtype == np.int64
    assert f.timestamp_ns == round(f.index * 1e9 / 262)
    assert "RVHJC" not in f.truth.labels and "LHJC" not in f.truth.labels  # no virtual markers
    assert f.truth.drawn.sum() > 100  # the subject is seen


def test_truth_is_the_true_cameras_projection(walk_frames: list[sim.SimFrame]) -> None:
    cfg = _cfg()
    true = cfg.true_cameras()
    f = walk_frames[50]
    for c, cc in enumerate(true):
        cam = cc.to_core()
        cam.set_angles(*f.truth.pan_tilt[c])
        ok = np.isfinite(f.truth.points[:, 0])
        px, valid, _ = cam.project(np.ascontiguousarray(f.truth.points[ok]))
        np.testing.assert_allclose(px[valid], f.truth.pixels[c][ok][valid], atol=1e-9)
        R, t = cam.cam_from_world()
        np.testing.assert_allclose(f.truth.cam_from_world[c, :3, :3], R, atol=1e-12)
        np.testing.assert_allclose(f.truth.cam_from_world[c, :3, 3], t, atol=1e-9)
    # The truth differs from the nominal cameras (that is what calibration recovers).
    nominal = cfg.cameras[0].to_core()
    nominal.set_angles(*f.truth.pan_tilt[0])
    ok = f.truth.drawn[0]
    pn, _, _ = nominal.project(np.ascontiguousarray(f.truth.points[ok]))
    assert np.abs(pn - f.truth.pixels[0][ok]).max() > 0.5


def test_gaps_are_never_drawn(walk_frames: list[sim.SimFrame]) -> None:
    n_missing = 0
    for f in walk_frames:
        gap = ~np.isfinite(f.truth.points[:, 0])
        n_missing += gap.sum()
        assert not f.truth.drawn[:, gap].any()
        assert f.truth.missing[:, gap].all()
    assert n_missing > 100  # the walk enters and leaves the original capture volume


def test_occluded_markers_are_not_drawn(walk_frames: list[sim.SimFrame]) -> None:
    bg, sigma = 6.0, 2.0
    checked = 0
    for f in walk_frames:
        for c in range(6):
            occ = np.flatnonzero(f.truth.occluded[c])
            drawn = f.truth.pixels[c][f.truth.drawn[c]]
            for i in occ:
                p = f.truth.pixels[c, i]
                if len(drawn) and np.linalg.norm(drawn - p, axis=1).min() < 6:
                    continue  # a drawn neighbour's light is there
                u, v = np.round(p).astype(int)
                if not (2 <= u < 510 and 2 <= v < 510):
                    continue
                win = f.images[c][v - 1:v + 2, u - 1:u + 2]
                assert win.max() <= bg + 5.5 * sigma, (f.index, c, f.truth.labels[i])
                checked += 1
    assert checked > 50  # the body hides markers in the walk


def test_blob_centroids_agree_with_the_projection() -> None:
    # Without noise, an isolated unsaturated marker's intensity centroid is its true projection
    # (within 0.02 px for blobs of >= 1.2 px radius and >= 100 DN; smaller, dimmer blobs are
    # limited by the 8-bit rounding of their few edge pixels, see docs/simulation.md).
    cfg = _cfg(read_noise_dn=0.0)
    st = sim.SimulatedStudio(cfg)
    errs = []
    for k in range(200, 900, 25):
        f = st.render(k)
        for c in range(6):
            im = f.images[c].astype(float) - 6.0
            d = np.flatnonzero(f.truth.drawn[c])
            px = f.truth.pixels[c]
            for i in d:
                p = px[i]
                others = px[[j for j in d if j != i]]
                if len(others) and np.linalg.norm(others - p, axis=1).min() < 9:
                    continue
                u, v = np.round(p).astype(int)
                if not (5 <= u < 507 and 5 <= v < 507) or f.truth.radius_px[c, i] < 1.2:
                    continue
                w = im[v - 4:v + 5, u - 4:u + 5]
                if not (100 <= w.max() < 249):
                    continue
                ys, xs = np.mgrid[v - 4:v + 5, u - 4:u + 5]
                cen = np.array([(w * xs).sum(), (w * ys).sum()]) / w.sum()
                errs.append(np.linalg.norm(cen - p))
    errs = np.array(errs)
    assert len(errs) > 100
    assert errs.max() < 0.02, f"worst {errs.max():.4f} px over {len(errs)} blobs"


def test_background_noise_has_the_configured_mean_and_sigma() -> None:
    for mean, sigma in ((6.0, 2.0), (12.0, 3.0)):
        o = _core.RenderOptions()
        o.background_dn, o.read_noise_dn = mean, sigma
        img = _core.render_disks(512, 512, np.zeros((0, 7)), o, 7, 1).astype(float)
        assert abs(img.mean() - mean) < 0.02
        # Rounding to whole DN adds 1/12 DN^2 (Sheppard's correction).
        assert abs(img.std() - np.sqrt(sigma**2 + 1 / 12)) < 0.01 * sigma
    # In the studio: pixels far from every marker.
    st = sim.SimulatedStudio(_cfg(read_noise_dn=2.5, background_dn=9.0), tracking="home")
    f = st.render(0)
    dark = f.image_stack[:, :100, :100].astype(float)
    assert abs(dark.mean() - 9.0) < 0.05
    assert abs(dark.std() - np.sqrt(2.5**2 + 1 / 12)) < 0.04


def test_two_runs_with_one_seed_are_byte_identical() -> None:
    def run(seed: int) -> tuple[bytes, np.ndarray]:
        cfg = _cfg(random_ghosts_per_frame=1.0, hot_pixel_fraction=1e-4, motion_blur_samples=4)
        cfg.simulation.seed = seed
        st = sim.SimulatedStudio(cfg)
        frames = [st.render(k) for k in range(300, 312)]
        return (b"".join(f.image_stack.tobytes() for f in frames),
                np.concatenate([f.encoder_samples.counts for f in frames]))

    a, ea = run(5)
    b, eb = run(5)
    c, _ = run(6)
    assert a == b
    np.testing.assert_array_equal(ea, eb)
    assert a != c


def test_ghosts_hot_pixels_and_motion_blur_are_drawn() -> None:
    cfg = _cfg(read_noise_dn=0.0, random_ghosts_per_frame=3.0, hot_pixel_fraction=1e-3,
               hot_pixel_dn=222.0, motion_blur_samples=8, exposure_us=3000.0)
    cfg.simulation.render.fixed_ghosts = [ptmocap.config.SimGhostConfig(
        camera="cam2", u=40.0, v=50.0, radius_px=3.0, peak_dn=150.0)]
    st = sim.SimulatedStudio(cfg)
    f = st.render(400)
    assert sum(len(g) for g in f.truth.ghosts) >= 1
    assert len(f.truth.ghosts[2]) >= 1 and tuple(f.truth.ghosts[2][0][:2]) == (40.0, 50.0)
    assert f.images[2][50, 40] == 156
    assert (f.image_stack == 222).sum() >= 6 * 200  # ~262 hot pixels per camera
    hp = st.hot_pixels(1)
    assert 240 <= len(hp) <= 262
    assert (f.images[1][hp[:, 1], hp[:, 0]] >= 222).all()


def test_encoder_log_and_latched_encoders(walk_frames: list[sim.SimFrame]) -> None:
    st = sim.SimulatedStudio(_cfg())
    frames = list(st.frames(30))
    ts = np.concatenate([f.encoder_samples.timestamp_ns for f in frames])
    cams = np.concatenate([f.encoder_samples.camera for f in frames])
    for c in range(6):
        tc = ts[cams == c]
        np.testing.assert_array_equal(tc, np.arange(tc.size) * 1_000_000)  # 1 kHz
    last = frames[-1]
    assert ts.max() <= last.timestamp_ns
    res = 2 * np.pi / 131072
    assert np.abs(last.encoder_angles - last.truth.pan_tilt).max() <= 0.5 * res + 1e-12
    np.testing.assert_allclose(last.encoder_angles, last.encoder_counts * res)


def test_follow_tracking_keeps_the_walk_in_view() -> None:
    # The subject walks ~6.7 m, out of the fixed cameras' common field of view; tracking heads
    # keep it. Metric: fraction of the present markers in view, over cameras and frames.
    def seen(tracking: str) -> float:
        st = sim.SimulatedStudio(_cfg(), tracking=tracking)
        fr = []
        for k in range(0, st.num_frames, 20):
            f = st.render(k)
            present = np.isfinite(f.truth.points[:, 0])
            if present.any():
                fr.append(f.truth.in_view[:, present].mean())
        return float(np.mean(fr))

    follow, home = seen("follow"), seen("home")
    assert follow > 0.95
    assert home < 0.8


def test_motor_meets_the_configured_step_response() -> None:
    cfg = _cfg()
    m = cfg.simulation.pan_motor.todict()  # the file's units: ms, %
    o = copy.copy(cfg.simulation.pan_motor)
    o.max_velocity_rad_s = 0.0
    o.max_acceleration_rad_s2 = 0.0
    axis = _core.MotorAxis(o, 0.0)
    axis.set_target(0.01)
    q = []
    for _ in range(40000):
        axis.step(1e-5)
        q.append(axis.angle_rad)
    q = np.array(q) / 0.01
    t = np.arange(1, q.size + 1) * 1e-5
    rise = t[np.argmax(q >= 0.9)] - t[np.argmax(q >= 0.1)]
    assert abs(rise - m["rise_time_ms"] * 1e-3) < 0.1 * m["rise_time_ms"] * 1e-3
    assert abs((q.max() - 1) * 100 - m["overshoot_pct"]) < 1.5


def test_simulate_command_on_the_shipped_take(tmp_path) -> None:
    out = tmp_path / "sim"
    assert main(["simulate", "--frames", "40", "--out", str(out), "--quiet"]) == 0
    imgs = read_images(out)
    assert sorted(imgs) == [f"cam{i}" for i in range(6)]
    assert imgs["cam0"].shape == (40, 512, 512)
    truth = read_truth(out)
    assert truth["points"].shape == (40, 30, 3)
    assert truth["pixels"].shape == (40, 6, 30, 2)
    np.testing.assert_array_equal(truth["frame_index"], np.arange(40))
    assert truth["true_head_params"].shape == (6, 20)
    enc = read_encoders(out)
    assert set(enc["camera_id"]) == {f"cam{i}" for i in range(6)}
    assert np.all(np.diff(enc["timestamp_ns"][enc["camera_id"] == "cam3"]) == 1_000_000)
    # The files hold what the studio streams.
    st = sim.SimulatedStudio(ptmocap.load_studio_config())
    frames = list(st.frames(40))
    assert np.array_equal(np.asarray(imgs["cam4"][39]), frames[39].images[4])
    np.testing.assert_array_equal(truth["flags"][17], frames[17].truth.flags)
    assert ptmocap.load_studio_config(out / "studio_true.yaml").cameras[0].intrinsics.k1 == -0.12


def test_simulate_command_png(tmp_path) -> None:
    out = tmp_path / "png"
    assert main(["simulate", "--frames", "3", "--format", "png", "--out", str(out),
                 "--quiet"]) == 0
    imgs = read_images(out)
    assert imgs["cam1"].shape == (3, 512, 512) and imgs["cam1"].dtype == np.uint8


def test_scene_can_be_filmed() -> None:
    scene = sim.PolyhedraScene(num_bodies=6, num_distractors=4, seed=2, duration_s=1.0,
                               volume_mm=((-800, 800), (-800, 800), (400, 1600)))
    st = sim.SimulatedStudio(_cfg(), scene, tracking="home")
    frames = list(st.frames(5))
    assert len(frames) == 5
    assert frames[-1].truth.drawn.sum() > 0.6 * 6 * len(scene.labels)


def test_y_up_treadmill_take_carried_along_a_path(data_dir) -> None:
    # A Y-up TRC run on a treadmill (in place), carried diagonally across the floor.
    take = ptmocap.read_take(data_dir / "opensim-core_constraintTest.trc")
    cfg = _cfg()
    m = cfg.simulation.motion
    m.up_axis = "y"
    m.markers = [n for n in take.labels if not n.endswith("_HJC")]  # the 2 virtual joint centres
    m.placement = "path"
    m.path_mm = [[-2000.0, -2000.0], [2000.0, 2000.0]]
    m.path_speed_mm_s = 1500.0
    st = sim.SimulatedStudio(cfg, take)
    assert st.num_frames > 2000  # 10.5 s at 262 fps
    frames = [st.render(k) for k in range(0, 262 * 4 + 1, 131)]  # to t = 4 s, past the end
    centre = np.array([np.nanmean(f.truth.points, axis=0) for f in frames])
    assert np.all(np.nanmin([f.truth.points[:, 2] for f in frames]) > -50)  # feet on the floor
    assert centre[0, 0] < -1700 and centre[-1, 0] > 1700  # carried across
    assert np.diff(centre[:-1, 0]).min() > 0
    seen = np.mean([f.truth.in_view.mean() for f in frames])
    assert seen > 0.9  # followed
