"""ptmocap.sim.motion: resampling a real take to 262 fps (gaps stay gaps), placement, scenes."""

from __future__ import annotations

import math

import numpy as np
import ptmocap
import pytest
from conftest import DATA
from ptmocap.config import SimCapsuleConfig
from ptmocap.errors import ConfigError
from ptmocap.sim import (
    WALKING2_PHYSICAL,
    PlacedMotion,
    Placement,
    PolyhedraScene,
    ResampledTake,
    SimulatedStudio,
    marker_runs,
    random_polyhedron,
    resample_take,
    to_z_up,
)

WALKING2 = DATA / "opensim-core_walking2.c3d"


@pytest.fixture(scope="module")
def walking2() -> ptmocap.Take:
    return ptmocap.read_take(WALKING2)


def test_marker_runs() -> None:
    assert marker_runs(np.array([0, 1, 1, 0, 1, 0, 0, 1, 1, 1], bool)) == [(1, 3), (4, 5), (7, 10)]
    assert marker_runs(np.zeros(4, bool)) == []
    assert marker_runs(np.ones(3, bool)) == [(0, 3)]


def test_gaps_in_a_real_take_stay_gaps(walking2: ptmocap.Take) -> None:
    r = ResampledTake(walking2, markers=WALKING2_PHYSICAL, trim_empty=True)
    t = np.arange(int(r.duration_s * 262) + 1) / 262.0
    pos = r.positions(t)
    present = np.isfinite(pos[..., 0])
    src = np.isfinite(r.samples[..., 0])  # (F, M) the take's own samples, trimmed
    j = t * r.rate
    lo = np.floor(j + 1e-9).astype(int)
    hi = np.minimum(np.ceil(j - 1e-9).astype(int), src.shape[0] - 1)
    # Present at t  <=>  both bracketing source samples are present and belong to a run of >= 2.
    runs_ok = np.zeros_like(src)
    for m in range(src.shape[1]):
        for a, b in marker_runs(src[:, m]):
            if b - a >= 2:
                runs_ok[a:b, m] = True
    expected = runs_ok[lo] & runs_ok[hi] & (src[lo] & src[hi])
    np.testing.assert_array_equal(present, expected)
    # The real take has gaps and they are kept: a marker missing for most of a second stays so.
    assert (~present).sum() > 0.2 * present.size
    gap_frac_src = 1 - src.mean()
    assert abs((1 - present.mean()) - gap_frac_src) < 0.02


def test_resampling_interpolates_the_samples(walking2: ptmocap.Take) -> None:
    r = ResampledTake(walking2, markers=["LASI", "RTH1"])
    k = np.arange(0, r.samples.shape[0])
    at_samples = r.positions(k / r.rate)
    ok = np.isfinite(at_samples[..., 0])
    np.testing.assert_allclose(at_samples[ok], r.samples[ok], atol=1e-9)


def test_spline_is_smooth_and_accurate() -> None:
    # A smooth synthetic trajectory at 250 Hz with one gap, resampled to 262 Hz.
    t = np.arange(500) / 250.0
    x = np.stack([300 * np.sin(2 * np.pi * 0.8 * t), 200 * np.cos(2 * np.pi * 0.5 * t),
                  1000 + 50 * t], axis=1)
    pts = x[:, None, :].copy()
    pts[200:230] = np.nan
    take = ptmocap.Take(points=pts, labels=["A"], rate=250.0)
    out = resample_take(take, 262.0)
    tt = np.arange(out.num_frames) / 262.0
    truth = np.stack([300 * np.sin(2 * np.pi * 0.8 * tt), 200 * np.cos(2 * np.pi * 0.5 * tt),
                      1000 + 50 * tt], axis=1)
    ok = np.isfinite(out.points[:, 0, 0])
    err = np.linalg.norm(out.points[ok, 0] - truth[ok], axis=1)
    assert err.max() < 0.01  # mm: cubic spline of a 0.8 Hz motion sampled at 250 Hz
    gap = (tt > 199 / 250.0) & (tt < 230 / 250.0)
    assert not ok[gap].any()
    assert ok[~gap].all()


def test_y_up_is_rotated_to_z_up() -> None:
    p = np.array([[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(to_z_up(p, "y"), [[1.0, -3.0, 2.0]])
    np.testing.assert_array_equal(to_z_up(p, "z"), p)
    with pytest.raises(ValueError, match="up_axis"):
        to_z_up(p, "x")


def test_unknown_marker_is_named(walking2: ptmocap.Take) -> None:
    with pytest.raises(ValueError, match="NOPE"):
        ResampledTake(walking2, markers=["LASI", "NOPE"])


def test_placement_recentres_and_carries_along_a_path(walking2: ptmocap.Take) -> None:
    src = ResampledTake(walking2, markers=WALKING2_PHYSICAL)
    placed = PlacedMotion(src, Placement(recentre=True))
    p = placed.positions(np.linspace(0, src.duration_s, 300))
    floor = np.nanmean(p.reshape(-1, 3), axis=0)
    assert abs(floor[0]) < 300 and abs(floor[1]) < 50  # sampled mean ~ the centre
    assert np.nanmin(p[..., 2]) > 0  # the floor is not moved vertically
    # Carried: a fixed in-place take plus a path translation.
    path = np.array([[-2000.0, 0.0], [2000.0, 0.0], [2000.0, 1000.0]])
    carried = PlacedMotion(src, Placement(recentre=True, path_mm=path, path_speed_mm_s=1000.0))
    t = np.array([0.0, 1.0, 4.0, 4.5, 100.0])
    d = carried.positions(t) - placed.positions(t)
    ok = np.isfinite(d[..., 0])
    moved = np.array([np.nanmean(d[i, ok[i]], axis=0) if ok[i].any() else [np.nan] * 3
                      for i in range(len(t))])
    expected = np.array([[-2000, 0, 0], [-1000, 0, 0], [2000, 0, 0], [2000, 500, 0],
                         [2000, 1000, 0]], float)
    fin = np.isfinite(moved[:, 0])
    np.testing.assert_allclose(moved[fin], expected[fin], atol=1e-6)


def test_path_placement_needs_waypoints() -> None:
    cfg = ptmocap.load_studio_config()
    cfg.simulation.motion.placement = "path"
    cfg.simulation.motion.path_mm = [[0.0, 0.0]]
    with pytest.raises(ConfigError, match="path_mm"):
        SimulatedStudio(cfg)


def test_capsule_with_unknown_marker_is_a_config_error() -> None:
    cfg = ptmocap.load_studio_config()
    cfg.simulation.motion.capsules = [SimCapsuleConfig(a=["LASI"], b=["ELBOW"], radius_mm=50.0)]
    with pytest.raises(ConfigError, match="ELBOW"):
        SimulatedStudio(cfg)


def test_random_polyhedron_is_asymmetric() -> None:
    p = random_polyhedron(3, 5, size_mm=250.0, min_separation_mm=40.0, min_distance_gap_mm=5.0)
    d = np.sort(np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(5, 1)])
    assert d[0] >= 40.0
    assert np.diff(d).min() >= 5.0
    np.testing.assert_allclose(p.mean(axis=0), 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="no asymmetric"):
        random_polyhedron(1, 6, size_mm=100.0, min_separation_mm=300.0, max_tries=20)


def test_polyhedra_scene_is_rigid_smooth_and_inside_the_volume() -> None:
    vol = ((-1000, 1000), (-800, 800), (300, 1700))
    s = PolyhedraScene(num_bodies=5, num_distractors=3, volume_mm=vol, seed=11, duration_s=20)
    t = np.linspace(0, 20, 2001)
    p = s.positions(t)
    assert p.shape == (t.size, len(s.labels), 3)
    assert np.isfinite(p).all()
    for b in range(5):
        idx = np.flatnonzero(s.body_of_marker == b)
        d = np.linalg.norm(p[:, idx, None] - p[:, None, idx], axis=3)
        np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-9)  # rigid
    centres = [c for _, c in s.world_from_body(t)]
    for c in centres:
        for k in range(3):
            assert vol[k][0] <= c[:, k].min() and c[:, k].max() <= vol[k][1]
    v = np.diff(p, axis=0) / (t[1] - t[0])
    assert np.abs(v).max() < 5000.0  # mm/s: smooth, human-like speeds
    again = PolyhedraScene(num_bodies=5, num_distractors=3, volume_mm=vol, seed=11, duration_s=20)
    np.testing.assert_array_equal(again.positions(t[:10]), p[:10])
    take = s.to_take(262.0, num_frames=50)
    assert take.points.shape == (50, len(s.labels), 3)
    assert math.isclose(take.rate, 262.0)
