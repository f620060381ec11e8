"""The noise model and pose priors learned by the model fit, stored in the model file, and seen
by the C++ scoring (issue 22): synthetic takes with known noise, visibility and pose spread."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ptmocap import ConfigError, _core
from ptmocap.io import Take, write_take
from ptmocap.label import BodyModel
from ptmocap.model_fit import MAX_KAPPA, fit_model, kabsch_batch, load_segments, parse_segments

REPO = Path(__file__).resolve().parents[2]

# Two rigid parts in their own frames, mm: a 4-marker trunk and a 3-marker arm.
TRUNK = np.array([[0.0, 0.0, 0.0], [120.0, 0.0, 10.0], [20.0, 90.0, -15.0], [60.0, 40.0, 110.0]])
ARM = np.array([[0.0, 0.0, 0.0], [90.0, 15.0, 0.0], [30.0, 70.0, 5.0]])
SEGMENTS = {"parts": {"trunk": ["T1", "T2", "T3", "T4"], "arm": ["A1", "A2", "A3"]}, "links": [["trunk", "arm"]]}
NAMES = ["T1", "T2", "T3", "T4", "A1", "A2", "A3"]


def _small_rotations(rng, n, sigma_rad):
    """(n, 3, 3) rotations whose rotation vectors are Gaussian, sigma_rad per axis."""
    return Rotation.from_rotvec(rng.normal(0.0, sigma_rad, (n, 3))).as_matrix()


def _take(n=3000, tilt_rad=0.2, rel_rad=0.2, noise=(1.0, 1.0, 1.0, 1.0, 1.5, 1.5, 1.5), hide_t3=0.25, seed=1):
    """Points (n, 7, 3): the trunk about upright (+z) turned freely about the vertical and tilted by
    tilt_rad per axis; the arm at a fixed mean rotation from the trunk, spread rel_rad per axis;
    (rel_rad None: uniformly random); isotropic Gaussian noise per marker; T3 hidden in a fraction
    hide_t3 of the frames."""
    rng = np.random.default_rng(seed)
    yaw = Rotation.from_euler("z", rng.uniform(0, 2 * np.pi, (n, 1))).as_matrix()
    r_trunk = yaw @ _small_rotations(rng, n, tilt_rad)
    mean_rel = Rotation.from_euler("xyz", [0.3, -0.5, 1.0]).as_matrix()
    spread = Rotation.random(n, random_state=seed).as_matrix() if rel_rad is None else _small_rotations(rng, n, rel_rad)
    r_arm = r_trunk @ mean_rel @ spread
    t = rng.normal(0.0, 300.0, (n, 3))
    pts = np.concatenate([np.einsum("fij,mj->fmi", r_trunk, TRUNK),
                          np.einsum("fij,mj->fmi", r_arm, ARM) + np.array([200.0, 0, 0])], axis=1) + t[:, None]
    pts += rng.normal(0.0, 1.0, pts.shape) * np.asarray(noise)[None, :, None]
    pts[rng.random(n) < hide_t3, 2] = np.nan
    return pts, mean_rel


@pytest.fixture(scope="module")
def fitted():
    pts, mean_rel = _take()
    model, report = fit_model(parse_segments(SEGMENTS), pts, NAMES, max_kappa=100.0)  # above the truth
    return model, report, mean_rel


def test_marker_sigma_is_the_noise_per_axis(fitted):
    model, _, _ = fitted
    # Without the leverage correction a 3-marker part's sigma would read ~0.58 of the truth.
    np.testing.assert_allclose(model.parts["arm"].marker_sigma_mm, 1.5, rtol=0.08)
    np.testing.assert_allclose(model.parts["trunk"].marker_sigma_mm, 1.0, rtol=0.08)


def test_marker_seen_is_the_visibility(fitted):
    model, _, _ = fitted
    np.testing.assert_allclose(model.parts["trunk"].marker_seen, [1.0, 1.0, 0.75, 1.0], atol=0.02)
    np.testing.assert_array_equal(model.parts["arm"].marker_seen, 1.0)


def test_up_prior_is_the_tilt_spread(fitted):
    model, _, _ = fitted
    trunk = model.parts["trunk"]
    # Tilt sigma 0.2 rad per axis: a vMF with kappa ~ 1 / 0.2^2 = 25.
    assert 20.0 < trunk.up_kappa < 30.0
    # up_local is in the fitted part frame (principal axes): the lab's up seen from the part in
    # fresh frames of the same motion lies about it, 0.2 rad per axis (mean angle ~ 0.25 rad).
    pts, _ = _take(n=400, hide_t3=0.0, seed=5)
    r, _, _ = kabsch_batch(trunk.local_mm, pts[:, :4])
    angles = np.arccos(np.clip(np.einsum("fji,j->fi", r, [0.0, 0.0, 1.0]) @ trunk.up_local, -1.0, 1.0))
    assert 0.2 < angles.mean() < 0.3


def test_relative_rotation_prior_is_the_link_spread(fitted):
    model, _, mean_rel = fitted
    link = model.links[0]
    # Small-angle matrix Fisher: per-axis variance 1 / kappa, here 0.2^2.
    assert 20.0 < link.rel_kappa < 30.0
    w, x, y, z = link.rel_rotation
    assert abs(np.linalg.norm(link.rel_rotation) - 1.0) < 1e-9
    # rel_rotation is between the fitted part frames; map the true mean into them.
    ra, _, _ = kabsch_batch(model.parts["trunk"].local_mm, TRUNK[None])
    rb, _, _ = kabsch_batch(model.parts["arm"].local_mm, ARM[None])
    truth = ra[0].T @ mean_rel @ rb[0]
    learned = Rotation.from_quat([x, y, z, w]).as_matrix()
    angle = np.degrees(Rotation.from_matrix(learned.T @ truth).magnitude())
    assert angle < 2.0


def test_kappas_are_capped_and_vanish_for_free_rotation():
    pts, _ = _take(n=600, tilt_rad=0.0, rel_rad=None, seed=2)
    model, _ = fit_model(parse_segments(SEGMENTS), pts, NAMES, max_kappa=40.0)
    assert model.parts["trunk"].up_kappa == 40.0  # always upright: the cap
    assert model.links[0].rel_kappa < 1.0  # the arm turns every way
    with pytest.raises(ConfigError, match="max_kappa"):
        fit_model(parse_segments(SEGMENTS), pts, NAMES, max_kappa=-1.0)


def test_joint_sigma_is_learned():
    pts, _ = _take(n=600, rel_rad=0.3)
    model, report = fit_model(parse_segments(SEGMENTS), pts, NAMES)
    joint = model.links[0].joints[0]
    assert 0.0 < joint.sigma_mm < joint.tolerance_mm
    noisy, _ = fit_model(parse_segments(SEGMENTS), pts, NAMES, noise_mm=5.0)
    assert noisy.links[0].joints[0].sigma_mm == pytest.approx(np.hypot(joint.sigma_mm, 5.0), rel=1e-6)
    assert np.all(noisy.parts["arm"].marker_sigma_mm > 5.0)


def test_up_from_segments_and_argument():
    pts, _ = _take(n=300)
    pts_y = pts[..., [1, 2, 0]]  # the same motion in a Y-up lab (x, y, z) <- (y, z, x)
    z_model, _ = fit_model(parse_segments(SEGMENTS), pts, NAMES, max_kappa=100.0)
    y_model, _ = fit_model(parse_segments({**SEGMENTS, "up": "y"}), pts_y, NAMES, max_kappa=100.0)
    np.testing.assert_array_equal(y_model.up, [0.0, 1.0, 0.0])
    assert y_model.parts["trunk"].up_kappa == pytest.approx(z_model.parts["trunk"].up_kappa, rel=1e-6)
    wrong, _ = fit_model(parse_segments({**SEGMENTS, "up": "y"}), pts_y, NAMES, up="z")  # argument wins
    np.testing.assert_array_equal(wrong.up, [0.0, 0.0, 1.0])
    assert wrong.parts["trunk"].up_kappa < 1.0  # the vertical of this lab is not z
    with pytest.raises(ConfigError, match=r"^up: expected one of x, y, z"):
        parse_segments({**SEGMENTS, "up": "w"})
    with pytest.raises(ConfigError, match=r"^up: expected one of"):
        parse_segments({**SEGMENTS, "up": [0, 1, 0]})
    assert parse_segments({**SEGMENTS, "up": "-y"}).up == "-y"
    assert parse_segments(SEGMENTS).up is None


def test_load_segments_reads_up(tmp_path):
    path = tmp_path / "seg.yaml"
    path.write_text("up: -x\nparts:\n  p: [A, B, C]\n", encoding="utf-8")
    assert load_segments(path).up == "-x"
    path.write_text("up: sideways\nparts:\n  p: [A, B, C]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"seg.yaml: up: expected one of"):
        load_segments(path)


def test_model_file_round_trip(fitted, tmp_path):
    model, _, _ = fitted
    model.up = np.array([0.0, -1.0, 0.0])
    path = tmp_path / "body.yaml"
    model.save(path)
    text = path.read_text(encoding="utf-8")
    assert "up: -y" in text and "marker_sigma_mm" in text and "rel_kappa" in text
    back = BodyModel.load(path)
    np.testing.assert_array_equal(back.up, [0.0, -1.0, 0.0])
    for name, p in model.parts.items():
        q = back.parts[name]
        np.testing.assert_allclose(q.marker_sigma_mm, p.marker_sigma_mm, atol=5e-4)
        np.testing.assert_allclose(q.marker_seen, p.marker_seen, atol=5e-5)
        np.testing.assert_allclose(q.up_local, p.up_local, atol=1e-6)
        assert q.up_kappa == pytest.approx(p.up_kappa, abs=5e-4)
    lk, lb = model.links[0], back.links[0]
    np.testing.assert_allclose(lb.rel_rotation, lk.rel_rotation, atol=1e-6)
    assert lb.rel_kappa == pytest.approx(lk.rel_kappa, abs=5e-4)
    assert lb.joints[0].sigma_mm == pytest.approx(lk.joints[0].sigma_mm, abs=5e-4)
    # The C++ model gets them, and its priors score them.
    core = back.to_core()
    np.testing.assert_allclose(core.parts[0].marker_sigma_mm, back.parts["trunk"].marker_sigma_mm)
    np.testing.assert_allclose(np.ravel(core.up), [0.0, -1.0, 0.0])
    assert core.links[0].rel_kappa == back.links[0].rel_kappa
    again = BodyModel.from_core(core)
    assert again.to_dict() == back.to_dict()


def test_old_model_files_load_without_priors():
    d = {"format": "ptmocap-body-model", "version": 1,
         "parts": {"p": {"tolerance_mm": 3.0, "markers": {"A": [0, 0, 0], "B": [50, 0, 0], "C": [0, 40, 0]}},
                   "q": {"tolerance_mm": 3.0, "markers": {"D": [0, 0, 0], "E": [50, 0, 0], "F": [0, 40, 0]}}},
         "links": [{"parts": ["p", "q"], "bands": [["A", "D", 10.0, 20.0]],
                    "joints": [{"a": [1, 2, 3], "b": [4, 5, 6], "tolerance_mm": 5.0}]}]}
    m = BodyModel.from_dict(d)
    p = m.parts["p"]
    assert p.marker_sigma_mm is None and p.marker_seen is None and p.up_local is None and p.up_kappa == 0.0
    assert m.links[0].rel_rotation is None and m.links[0].rel_kappa == 0.0 and m.links[0].joints[0].sigma_mm == 0.0
    np.testing.assert_array_equal(m.up, [0.0, 0.0, 1.0])
    assert m.to_dict() == {**d, "extras": {}}  # written back as it was
    core = m.to_core()
    assert list(core.parts[0].marker_sigma_mm) == [] and core.parts[0].up_kappa == 0.0
    assert _core.pose_log_prior(core.parts[0], Rotation.from_euler("x", 2.0).as_matrix(), np.array([0, 0, 1.0])) == 0.0


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["parts"]["p"].update(marker_sigma_mm={"A": 1.0, "B": -1.0, "C": 1.0}), "parts.p.marker_sigma_mm.B"),
    (lambda d: d["parts"]["p"].update(marker_sigma_mm={"A": 1.0, "B": 1.0}), "parts.p.marker_sigma_mm"),
    (lambda d: d["parts"]["p"].update(marker_sigma_mm={"A": 1.0, "B": "x", "C": 1.0}), "parts.p.marker_sigma_mm.B"),
    (lambda d: d["parts"]["p"].update(marker_seen={"A": 1.0, "B": 1.5, "C": 1.0}), "parts.p.marker_seen.B"),
    (lambda d: d["parts"]["p"].update(up_kappa="high"), "parts.p.up_kappa"),
    (lambda d: d["parts"]["p"].update(up_kappa=-2.0), "parts.p.up_kappa"),
    (lambda d: d["parts"]["p"].update(up_kappa=5.0), "parts.p.up_local"),
    (lambda d: d["parts"]["p"].update(up_kappa=5.0, up_local=[0, 0]), "parts.p.up_local"),
    (lambda d: d["parts"]["p"].update(up_kappa=5.0, up_local=[0, 0, 0]), "parts.p.up_local"),
    (lambda d: d["links"][0].update(rel_kappa=3.0), "links[0].rel_rotation"),
    (lambda d: d["links"][0].update(rel_kappa=3.0, rel_rotation=[1, 0, 0]), "links[0].rel_rotation"),
    (lambda d: d["links"][0].update(rel_kappa=float("nan"), rel_rotation=[1, 0, 0, 0]), "links[0].rel_kappa"),
    (lambda d: d["links"][0]["joints"][0].update(sigma_mm=-1), "links[0].joints[0].sigma_mm"),
    (lambda d: d.update(up="north"), "up"),
    (lambda d: d.update(up=[0, 0, 0]), "up"),
])
def test_malformed_learned_fields_name_the_key(edit, key):
    d = {"parts": {"p": {"markers": {"A": [0, 0, 0], "B": [50, 0, 0], "C": [0, 40, 0]}},
                   "q": {"markers": {"D": [0, 0, 0], "E": [50, 0, 0], "F": [0, 40, 0]}}},
         "links": [{"parts": ["p", "q"], "bands": [["A", "D", 10.0, 20.0]],
                    "joints": [{"a": [1, 2, 3], "b": [4, 5, 6], "tolerance_mm": 5.0}]}]}
    edit(d)
    with pytest.raises(ConfigError) as e:
        BodyModel.from_dict(d, source="body.yaml")
    assert e.value.key_path == key, str(e.value)
    assert str(e.value).startswith(f"body.yaml: {key}: ")


def test_core_priors_score_the_learned_model(fitted):
    model, _, _ = fitted
    core = model.to_core()
    part = core.parts[0]
    up = np.array([0.0, 0.0, 1.0])
    # A pose that puts the learned up_local on the lab's up scores best; upside down, far worse.
    u = model.parts["trunk"].up_local
    r_up = Rotation.align_vectors([up], [u])[0].as_matrix()
    r_down = Rotation.from_euler("x", np.pi).as_matrix() @ r_up
    best = _core.pose_log_prior(part, r_up, up)
    assert best > 0.0
    assert best - _core.pose_log_prior(part, r_down, up) == pytest.approx(2 * part.up_kappa, rel=1e-9)
    link = core.links[0]
    w, x, y, z = model.links[0].rel_rotation
    rel = Rotation.from_quat([x, y, z, w]).as_matrix()
    ra = Rotation.from_euler("zyx", [0.4, 0.1, -0.2]).as_matrix()
    assert _core.relative_rotation_log_prior(link, ra, ra @ rel) > _core.relative_rotation_log_prior(
        link, ra, ra @ Rotation.from_euler("z", np.pi).as_matrix() @ rel)


def test_cli_fit_up(tmp_path):
    pts, _ = _take(n=400)
    take_path = tmp_path / "take.trc"
    write_take(take_path, Take(points=pts[..., [1, 2, 0]], labels=NAMES, rate=100.0))
    seg_path = tmp_path / "seg.yaml"
    seg_path.write_text("parts:\n  trunk: [T1, T2, T3, T4]\n  arm: [A1, A2, A3]\nlinks:\n  - [trunk, arm]\n",
                        encoding="utf-8")
    out = tmp_path / "body.yaml"

    def run(*extra):
        return subprocess.run([sys.executable, "-m", "ptmocap", "model", "fit", "--segments", str(seg_path),
                               "--take", str(take_path), "-o", str(out), *extra],
                              capture_output=True, text=True, cwd=REPO, check=False)

    r = run("--up", "y")
    assert r.returncode == 0, r.stderr
    assert "up: y" in r.stdout and "up_kappa" in r.stdout and "rel_kappa" in r.stdout
    model = BodyModel.load(out)
    np.testing.assert_array_equal(model.up, [0.0, 1.0, 0.0])
    assert model.parts["trunk"].up_kappa == MAX_KAPPA  # 25 in truth: the default cap
    r = run("--up", "upwards")
    assert r.returncode != 0
    assert "--up: expected one of x, y, z" in r.stderr and "Traceback" not in r.stderr
