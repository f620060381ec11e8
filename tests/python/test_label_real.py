"""Labeling on the real takes: model fit, the CLIs, and the accuracy goals (issue 5, section 7).

The accuracy protocol is tools/bench/label_accuracy.py (fit on alternate 1 s blocks, label the
others stripped, shuffled, 10 % dropout, 2 ghosts, 0.5 mm noise), here on a subset of frames.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from ptmocap import ConfigError
from ptmocap.label import BodyModel, Labeler
from ptmocap.model_fit import fit_model, load_segments, parse_segments

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


def _accuracy_module():
    spec = importlib.util.spec_from_file_location("label_accuracy", REPO / "tools" / "bench" / "label_accuracy.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["label_accuracy"] = mod
    spec.loader.exec_module(mod)
    return mod


la = _accuracy_module()
SEGMENTS = sorted((DATA / "segments").glob("*.yaml"))


@pytest.mark.parametrize("seg_path", SEGMENTS, ids=lambda p: p.stem)
def test_segments_fit_every_take(seg_path):
    take_name = next(p.name for p in DATA.iterdir() if p.stem == seg_path.stem and p.suffix in (".c3d", ".trc"))
    take, seg, pts = la.load(take_name)
    fit, _ = la.split_frames(pts, take.rate)
    model, report = fit_model(seg, pts, seg.markers, frames=fit)
    assert set(model.marker_names) == set(seg.markers)
    for name, r in report["parts"].items():
        assert r["frames"] >= 5
        assert 2.5 <= model.parts[name].tolerance_mm < 60.0, name
    # Every complete frame of the fit is within the model's tolerance for almost all markers.
    assert len(model.links) == len(seg.links)


@pytest.mark.parametrize("take_name", ["opensim-core_constraintTest.trc", "opensim-core_walking2.c3d"])
def test_fit_learns_joints_that_hold_on_held_out_frames(take_name):
    from ptmocap.model_fit import kabsch_batch

    take, seg, pts = la.load(take_name)
    fit, test = la.split_frames(pts, take.rate)
    model, report = fit_model(seg, pts, seg.markers, frames=fit)

    def poses(part, frames):
        cols = [seg.markers.index(m) for m in model.parts[part].markers]
        x = pts[frames][:, cols]
        ok = np.all(np.isfinite(x), axis=(1, 2))
        r, t, _ = kabsch_batch(model.parts[part].local_mm, x[ok])
        return ok, r, t

    for lk in model.links:
        (joint,) = lk.joints
        assert 2.0 < joint.tolerance_mm < 100.0, (lk.part_a, lk.part_b)
        oka, ra, ta = poses(lk.part_a, test)
        okb, rb, tb = poses(lk.part_b, test)
        both = oka & okb
        ia, ib = np.cumsum(oka)[both] - 1, np.cumsum(okb)[both] - 1
        gap = np.linalg.norm(ra[ia] @ joint.local_a + ta[ia] - rb[ib] @ joint.local_b - tb[ib], axis=1)
        assert len(gap) > 20
        assert np.mean(gap <= joint.tolerance_mm) >= 0.99, (lk.part_a, lk.part_b, np.quantile(gap, 0.99))
        # A wrong pose (the second part turned half round about its own first principal axis)
        # breaks the joint: this is what tells near-symmetric clusters apart.
        flip = np.diag([1.0, -1.0, -1.0])
        wrong = np.linalg.norm(ra[ia] @ joint.local_a + ta[ia] - rb[ib] @ (flip @ joint.local_b) - tb[ib], axis=1)
        if np.linalg.norm(joint.local_b[1:]) > joint.tolerance_mm:
            assert np.median(wrong) > joint.tolerance_mm, (lk.part_a, lk.part_b)


def test_fit_recovers_rigid_parts():
    """A take synthesised from known parts: local distances and tolerances come back."""
    from ptmocap import _core

    body = _core.ArticulatedBody.full_body_48(9)
    truth = BodyModel.from_core(body.model)
    frames = []
    for seed in range(300):
        xyz, ids = body.sample(seed, 0.0, 0, 0.3)
        f = np.full((48, 3), np.nan)
        f[ids] = xyz
        frames.append(f)
    pts = np.stack(frames)
    seg = parse_segments({"parts": {n: p.markers for n, p in truth.parts.items()},
                          "links": [[lk.part_a, lk.part_b] for lk in truth.links]})
    model, _ = fit_model(seg, pts, truth.marker_names)
    for name, p in truth.parts.items():
        d_true = np.linalg.norm(p.local_mm[:, None] - p.local_mm[None], axis=2)
        q = model.parts[name].local_mm
        d_fit = np.linalg.norm(q[:, None] - q[None], axis=2)
        np.testing.assert_allclose(d_fit, d_true, atol=0.3)
        assert model.parts[name].tolerance_mm < 6.0
    # The fitted model labels fresh frames of the same body.
    lab = Labeler(model)
    xyz, ids = body.sample(1000, 0.0, 2, 0.3)
    r = lab.label(xyz)
    names = model.marker_names
    got = [names[a] if a >= 0 else None for a in r.assignment]
    want = [truth.marker_names[i] if i >= 0 else None for i in ids]
    assert got == want


def test_fit_noise_widens_tolerances_in_quadrature():
    take, seg, pts = la.load("pyCGM_Movement_trial.c3d")
    base, _ = fit_model(seg, pts, seg.markers)
    noisy, _ = fit_model(seg, pts, seg.markers, noise_mm=1.0)
    for name, p in base.parts.items():
        q = noisy.parts[name]
        np.testing.assert_allclose(q.local_mm, p.local_mm)
        assert q.tolerance_mm == pytest.approx(np.hypot(p.tolerance_mm, 4.0))
        np.testing.assert_allclose(q.marker_tolerance_mm,
                                   np.minimum(np.hypot(p.marker_tolerance_mm, 4.0), q.tolerance_mm))
    with pytest.raises(ConfigError, match=r"noise_mm"):
        fit_model(seg, pts, seg.markers, noise_mm=-1.0)


def test_fit_learns_tolerances_from_incomplete_frames():
    # A 4-marker part, exact in the frames where it is complete; in the frames where D is hidden,
    # A sits 8 mm further out (a band that slipped). Those frames are searched too, so with
    # partial_frames (the default) the A-B and A-C bands cover the 8 mm; without, they do not.
    from scipy.spatial.transform import Rotation

    local = np.array([[0, 0, 0], [120, 0, 0], [10, 90, 0], [40, 30, 70]], float)
    rng = np.random.default_rng(5)
    frames = []
    for f in range(200):
        x = local.copy()
        if f % 2:
            x[0] += 8.0 * (x[0] - x[:3].mean(axis=0)) / np.linalg.norm(x[0] - x[:3].mean(axis=0))
            x[3] = np.nan
        r = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        frames.append(x @ r.T + rng.uniform(-500, 500, 3))
    pts = np.stack(frames)
    seg = parse_segments({"parts": {"p": ["A", "B", "C", "D"]}})
    with_partial, _ = fit_model(seg, pts, ["A", "B", "C", "D"])
    without, _ = fit_model(seg, pts, ["A", "B", "C", "D"], partial_frames=False)
    for model, covers in ((with_partial, True), (without, False)):
        mt = model.parts["p"].marker_tolerance_mm
        assert (mt[0] + mt[1] >= 1.25 * 8.0) == covers, mt
        assert (mt[0] + mt[2] >= 1.25 * 7.0) == covers, mt


def test_segments_errors():
    with pytest.raises(ConfigError, match=r"part 'p' has 2 marker"):
        parse_segments({"parts": {"p": ["A", "B"]}})
    with pytest.raises(ConfigError, match=r"unknown part 'q'"):
        parse_segments({"parts": {"p": ["A", "B", "C"]}, "links": [["p", "q"]]})
    seg = parse_segments({"parts": {"p": ["A", "B", "C"]}})
    with pytest.raises(ConfigError, match=r"C not in the take"):
        fit_model(seg, np.zeros((10, 2, 3)), ["A", "B"])


def _run_cli(*args):
    return subprocess.run([sys.executable, "-m", "ptmocap", *args], capture_output=True, text=True, cwd=REPO,
                          env=None, check=False)


def test_cli_fit_and_label(tmp_path):
    from ptmocap.io import Take, read_take, write_take

    take, seg, pts = la.load("opensim-core_dataWithNaNsWithSpaces.trc")
    # Input cloud: the model's markers only, shuffled per frame, names meaningless.
    sub = pts[100:160]
    rng = np.random.default_rng(0)
    perm = np.stack([rng.permutation(sub.shape[1]) for _ in range(len(sub))])
    shuffled = np.take_along_axis(sub, perm[:, :, None], axis=1)
    src = tmp_path / "in.trc"
    write_take(src, Take(points=shuffled, labels=[f"P{i}" for i in range(sub.shape[1])], rate=take.rate))
    model_path = tmp_path / "body.yaml"
    seg_path = DATA / "segments" / "opensim-core_dataWithNaNsWithSpaces.yaml"
    r = _run_cli("model", "fit", "--segments", str(seg_path), "--take",
                 str(DATA / "opensim-core_dataWithNaNsWithSpaces.trc"), "-o", str(model_path), "--frames", ":100")
    assert r.returncode == 0, r.stderr
    assert "tolerance" in r.stdout
    out = tmp_path / "out.c3d"
    npz = tmp_path / "a.npz"
    r = _run_cli("label", "--model", str(model_path), str(src), "-o", str(out), "--assignments", str(npz), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "frames fully labeled" in r.stdout
    labeled = read_take(out)
    model = BodyModel.load(model_path)
    assert labeled.labels == model.marker_names
    a = np.load(npz)
    assert a["assignment"].dtype == np.int32 and a["assignment"].shape == shuffled.shape[:2]
    assert list(a["labels"]) == model.marker_names
    # Labeled points are the input points; most are right.
    names = seg.markers
    correct = total = 0
    for f in range(len(sub)):
        for i, lab in enumerate(a["assignment"][f]):
            if lab >= 0:
                total += 1
                correct += model.marker_names[lab] == names[perm[f, i]]
    assert total > 0.8 * np.isfinite(sub[..., 0]).sum()
    assert correct >= 0.98 * total
    # Conservative mode: a subset of the same labels.
    npz4 = tmp_path / "a4.npz"
    r = _run_cli("label", "--model", str(model_path), str(src), "-o", str(tmp_path / "out4.c3d"), "--assignments",
                 str(npz4), "--quiet", "--isolated-min-found", "4")
    assert r.returncode == 0, r.stderr
    a4 = np.load(npz4)["assignment"]
    kept = a4 >= 0
    assert kept.sum() <= (a["assignment"] >= 0).sum()
    assert np.all(a4[kept] == a["assignment"][kept])
    # The default is offline (both directions with the prior, as --bidirectional); per frame
    # and as a stream give fewer right labels, no more right.
    assert "offline" in r.stdout

    def right_labels(flags, name):
        npzx = tmp_path / f"{name}.npz"
        rx = _run_cli("label", "--model", str(model_path), str(src), "-o", str(tmp_path / f"{name}.trc"),
                      "--assignments", str(npzx), "--quiet", *flags)
        assert rx.returncode == 0, rx.stderr
        ax = np.load(npzx)["assignment"]
        right = sum(model.marker_names[lab] == names[perm[f, i]] for f in range(len(sub))
                    for i, lab in enumerate(ax[f]) if lab >= 0)
        assert right >= 0.98 * (ax >= 0).sum()
        return right, ax, rx.stdout

    right_b, ab, _ = right_labels(["--bidirectional"], "b")
    np.testing.assert_array_equal(ab, a["assignment"])
    right_f, _, out_f = right_labels(["--per-frame"], "f")
    right_s, _, out_s = right_labels(["--mode", "stream"], "s")
    assert "per-frame" in out_f and "stream" in out_s
    assert right_f < right_s <= correct, (right_f, right_s, correct)
    # --option sets any labeler option: with min_found = 4 no 3-marker part (thighs, shanks,
    # arms, feet: 36 of the 44 markers) is found, so far fewer labels, and those still right.
    right_4, a_4, _ = right_labels(["--per-frame", "--option", "min_found=4"], "m4")
    assert 0 < right_4 < 0.5 * right_f, (right_4, right_f)


def test_cli_errors(tmp_path):
    r = _run_cli("label", "--model", str(tmp_path / "none.yaml"), str(tmp_path / "x.c3d"), "-o", str(tmp_path / "y.c3d"))
    assert r.returncode != 0
    assert "none.yaml" in r.stderr
    r = _run_cli("model", "fit", "--segments", str(DATA / "segments" / "pyCGM_Movement_trial.yaml"), "--take",
                 str(DATA / "pyCGM_Movement_trial.c3d"), "-o", str(tmp_path / "m.yaml"), "--noise-mm", "-1")
    assert r.returncode == 1, r.stderr
    assert "--noise-mm" in r.stderr and not (tmp_path / "m.yaml").exists()
    r = _run_cli("label", "--model", "m.yaml", "x.c3d", "-o", "y.c3d", "--prior-chunk", "0")
    assert r.returncode == 2 and "--prior-chunk" in r.stderr and ">= 1" in r.stderr and "Traceback" not in r.stderr
    # --option: an unknown key names itself and lists the known ones; a bad value names the key.
    r = _run_cli("label", "--model", "m.yaml", "x.c3d", "-o", "y.c3d", "--option", "continuty=0")
    assert r.returncode == 2 and "'continuty'" in r.stderr and "continuity" in r.stderr.split("options:")[1]
    r = _run_cli("label", "--model", "m.yaml", "x.c3d", "-o", "y.c3d", "--option", "continuity=yes")
    assert r.returncode == 2 and "continuity" in r.stderr and "'yes'" in r.stderr and "Traceback" not in r.stderr
    # The option's own range check (the C++ LabelerOptions) runs before anything is read.
    r = _run_cli("label", "--model", "m.yaml", "x.c3d", "-o", str(tmp_path / "y.c3d"), "--option", "min_found=2")
    assert r.returncode == 1 and "--option" in r.stderr and "min_found must be >= 3" in r.stderr, r.stderr
    assert "m.yaml" not in r.stderr and "Traceback" not in r.stderr and not (tmp_path / "y.c3d").exists()


# Per frame, regression floors, not the goals (measured, seed 0, 150 frames: walking2
# 97.18 / 0.13 %, pyCGM 97.71 / 0, constraintTest 98.81 / 0.064 %, dataWithNaNs 99.58 / 0.11 %).
FLOORS = {
    "opensim-core_walking2.c3d": (96.7, 0.25),
    "pyCGM_Movement_trial.c3d": (97.2, 0.1),
    "opensim-core_constraintTest.trc": (98.4, 0.15),
    "opensim-core_dataWithNaNsWithSpaces.trc": (99.1, 0.2),
}


@pytest.mark.parametrize("take_name", sorted(FLOORS))
def test_accuracy_does_not_regress(take_name):
    m = la.evaluate(take_name, max_frames=150, seed=0)
    floor_findable, ceil_wrong = FLOORS[take_name]
    assert m.findable >= floor_findable, m
    assert m.wrong <= ceil_wrong, m
    assert m.ghosts <= 3.0, m


@pytest.mark.parametrize("take_name", ["pyCGM_Movement_trial.c3d", "auto-marker-label_KneeltoProne01.c3d",
                                       "opensim-core_constraintTest.trc", "opensim-core_dataWithNaNsWithSpaces.trc",
                                       "opensim-core_walking2.c3d"])
def test_stream_meets_the_goal(take_name):
    # Labeled as streams (temporal prior), the five takes reach the goal: >= 99.5 % of
    # findable markers correct, <= 0.2 % wrong labels (walking2, seed 0: 99.63 / 0.016 %).
    m = la.evaluate(take_name, max_frames=400, seed=0, prior=True)
    assert m.findable >= 99.5 and m.wrong <= 0.2, m
    assert m.ghosts <= 1.0, m


@pytest.mark.parametrize("seed", [1, 2])
def test_walking2_stream_meets_the_goal_with_other_noise(seed):
    # The hardest take as a stream with other dropout, ghosts and noise (measured: seed 1
    # 99.71 / 0.096 %, seed 2 99.76 / 0.096 %).
    m = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=seed, prior=True)
    assert m.findable >= 99.5 and m.wrong <= 0.2, m


# Time-reversed streams (label_accuracy --prior --reverse; measured: walking2 98.03 / 0.016,
# the others 99.84-99.99 / <= 0.03): a stream meets the ambiguities in the other order, where a
# label carried on from a chance match shows (continuity from evidence judged by distances
# alone: walking2 0.27 %).
REVERSED_FLOORS = {
    "opensim-core_walking2.c3d": (97.8, 0.05),
    "pyCGM_Movement_trial.c3d": (99.5, 0.05),
    "auto-marker-label_KneeltoProne01.c3d": (99.5, 0.05),
    "opensim-core_constraintTest.trc": (99.5, 0.05),
    "opensim-core_dataWithNaNsWithSpaces.trc": (99.5, 0.05),
}


@pytest.mark.parametrize("take_name", sorted(REVERSED_FLOORS))
def test_reversed_streams(take_name):
    findable, wrong = REVERSED_FLOORS[take_name]
    m = la.evaluate(take_name, max_frames=400, seed=0, prior=True, reverse=True)
    assert m.findable >= findable and m.wrong <= wrong, m


@pytest.fixture(scope="module")
def walking2_stream():
    return la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True)


@pytest.mark.parametrize("take_name", ["pyCGM_Movement_trial.c3d", "opensim-core_constraintTest.trc",
                                       "auto-marker-label_KneeltoProne01.c3d",
                                       "opensim-core_dataWithNaNsWithSpaces.trc", "opensim-core_walking2.c3d"])
def test_offline_meets_the_goal(take_name):
    # A recorded take labeled forward and backward with the prior (ptmocap label
    # --bidirectional) reaches the goal on the five takes (walking2 at seed 0: 99.82 %;
    # seeds 1 and 2 give 99.71 and 99.86 %).
    m = la.evaluate(take_name, max_frames=400, seed=0, offline=True)
    assert m.findable >= 99.5 and m.wrong <= 0.2, m
    assert m.ghosts <= 1.0, m


def test_running_needs_predicted_and_coasting_tracks(walking2_stream):
    # dataWithNaNs is a run at 100 Hz: 23 % of marker steps exceed the 25 mm track radius. The
    # stream reaches the goal only with tracks carried by each part's motion (predict_motion);
    # coasting through lost frames (track_coast_frames = 3) adds to it, and carries walking2's
    # lone clusters through their dropouts.
    # The tracks on their own: without the widened search (widen_factor = 1), the looser cap
    # for lone triangles beside a partly seen neighbour (isolated_supported_max_rms_mm = 3) and
    # continuity's longer memory (continuity_coast_frames = 3), which label some of the parts a
    # lost track misses (measured: dataWithNaNs 99.90 %, standing 99.48, without coasting
    # 99.63; walking2 99.10, without coasting 97.29).
    take = "opensim-core_dataWithNaNsWithSpaces.trc"
    tracks = {"widen_factor": 1, "isolated_supported_max_rms_mm": 3, "continuity_coast_frames": 3}
    both = la.evaluate(take, max_frames=400, seed=0, prior=True, options=tracks)
    standing = la.evaluate(take, max_frames=400, seed=0, prior=True, options={**tracks, "predict_motion": 0})
    no_coast = la.evaluate(take, max_frames=400, seed=0, prior=True, options={**tracks, "track_coast_frames": 0})
    assert both.findable >= 99.5 and both.wrong <= 0.1, both
    assert standing.findable < 99.5 and standing.findable < both.findable - 0.3, (both, standing)
    assert no_coast.findable < both.findable - 0.2, (both, no_coast)
    walking2_tracks = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=tracks)
    walking2 = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True,
                           options={**tracks, "track_coast_frames": 0})
    assert walking2.findable < walking2_tracks.findable - 1.5, (walking2_tracks, walking2)
    assert walking2_tracks.findable < walking2_stream.findable, (walking2_tracks, walking2_stream)


def _reversed_runs(take_name: str, seed: int):
    """The accuracy script's 8 stream runs of 50 frames, each played backward in time (a
    physically plausible motion too), with their truth."""
    take, seg, pts = la.load(take_name)
    fit_frames, test_frames = la.split_frames(pts, take.rate)
    starts = np.linspace(0, len(test_frames) - la.RUN, 8).astype(int)
    tf = np.concatenate([test_frames[s0:s0 + la.RUN] for s0 in starts])
    model, _ = fit_model(seg, pts, seg.markers, frames=fit_frames, noise_mm=0.5)
    # The same frames as the forward runs (dropout, ghosts, noise), each run reversed.
    frames, truth, dropped = la.make_frames(pts[tf], np.random.default_rng(seed))
    back = np.concatenate([np.arange(s0 + la.RUN - 1, s0 - 1, -1) for s0 in range(0, len(tf), la.RUN)])
    tf, frames, truth, dropped = tf[back], np.ascontiguousarray(frames[back]), truth[back], dropped[back]

    def score(**options):
        res = Labeler(model, use_prior=True, prior_chunk=la.RUN, **options).label_batch(frames)
        return la.score(model, seg, pts[tf], frames, truth, dropped, res), res

    return seg, model, truth, score


def test_continuity_and_the_joint_checked_evidence(walking2_stream):
    # Continuity: a part ambiguous in its frame takes the mapping of its points that a recent
    # unambiguous frame put there. With the partial evidence judged by distances alone
    # (partial_at_joints=0), a lone triangle labeled through a partly seen neighbour can be a
    # chance match, and continued it stays wrong while it stays alone: walking2's time-reversed
    # runs (seed 0) had a left thigh taken for the right one in one frame, carried on for four.
    # Only corroborated labels as origins (continuity_anchored) kept that out.
    _, _, _, score = _reversed_runs("opensim-core_walking2.c3d", 0)
    by_distance = {"partial_at_joints": False}
    off, _ = score(continuity=False, **by_distance)
    anchored, _ = score(continuity_anchored=True, **by_distance)
    lone, _ = score(**by_distance)
    assert anchored["wrong"] == off["wrong"] and lone["wrong"] >= off["wrong"] + 8, (off, anchored, lone)
    # The evidence checked against the link's joint (the default) has no such chance match, so
    # continuity from any label (the default) adds labels and no wrong one.
    off, _ = score(continuity=False)
    dflt, _ = score()
    assert dflt["wrong"] == off["wrong"] and dflt["findable_ok"] >= off["findable_ok"] + 20, (off, dflt)
    # KneeltoProne01's reversed runs (seed 2) gain too, none wrong: 5 labels; 10 without the
    # chained evidence, or 8 with lone triangles held to 3 mm beside a partly seen neighbour
    # (isolated_supported_max_rms_mm), each of which labels some of them itself.
    seg, model, truth, score = _reversed_runs("auto-marker-label_KneeltoProne01.c3d", 2)
    off, _ = score(continuity=False)
    dflt, res = score()
    assert dflt["findable_ok"] >= off["findable_ok"] + 3 and dflt["wrong"] <= off["wrong"], (off, dflt)
    unchained_off, _ = score(continuity=False, chain_evidence=False)
    unchained, _ = score(chain_evidence=False)
    assert unchained["findable_ok"] >= unchained_off["findable_ok"] + 10, (unchained_off, unchained)
    # The parts it labeled say so (PartPose.continued), and every label they got is right.
    to_col = np.array([seg.markers.index(n) for n in model.marker_names])
    continued = 0
    for r, t in zip(res, truth):
        for name, part in r.parts.items():
            if not part.continued:
                continue
            assert part.found and part.num_ambiguous == 0 and not part.tracked, (name, part)
            cols = {seg.markers.index(mk) for mk in seg.parts[name]}
            mine = [i for i in range(len(t)) if r.assignment[i] >= 0 and to_col[r.assignment[i]] in cols]
            assert mine and all(to_col[r.assignment[i]] == t[i] for i in mine), name
            continued += 1
    assert continued >= 2, continued
    # Forward, on walking2's stream and offline: more labels than without continuity (its lone
    # thigh cluster carried on), none wrong; anchored, nothing gained there.
    for offline, seed in ((False, 0), (True, 1)):
        base = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=seed, prior=True, offline=offline,
                           options={"continuity": 0})
        dflt = walking2_stream if (seed, offline) == (0, False) else la.evaluate(
            "opensim-core_walking2.c3d", max_frames=400, seed=seed, prior=True, offline=offline)
        held = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=seed, prior=True, offline=offline,
                           options={"continuity_anchored": 1})
        assert held.findable == pytest.approx(base.findable, abs=0.05) and held.wrong <= base.wrong, (base, held)
        assert dflt.findable > base.findable + 0.25 and dflt.wrong <= base.wrong, (base, dflt)


@pytest.mark.parametrize("take_name,gain", [("opensim-core_constraintTest.trc", 0.25),
                                            ("opensim-core_dataWithNaNsWithSpaces.trc", 0.05)])
def test_joint_checked_partial_evidence_labels_more(take_name, gain):
    # Per frame (measured when it came: constraintTest 97.89 -> 98.25 %, dataWithNaNs 98.67 ->
    # 98.83 %; now, with what came since, 98.46 -> 99.09 % with 0.055 -> 0 % wrong, and 99.60 ->
    # 99.67 %; no wrong label more): two points of a partly seen neighbour count as evidence only
    # where the link's joint, placed by the part's pose, puts their markers (partial_at_joints).
    # Judged by distances alone, a turned-round or congruent hypothesis has the evidence as often
    # as the right one, and the tie leaves the part unlabeled.
    on = la.evaluate(take_name, max_frames=400, seed=0)
    off = la.evaluate(take_name, max_frames=400, seed=0, options={"partial_at_joints": 0})
    assert on.findable >= off.findable + gain and on.wrong <= off.wrong, (off, on)


def test_widened_search_finds_a_drifted_trunk(walking2_stream):
    # walking2's T10 lies 6.1-6.8 mm from its fitted place late in the take (its tolerance 4.35
    # mm): no triangle of the trunk is in its bands, and the search finds only a chance triangle
    # of head markers. Searched again with widened tolerances after the whole-body solution
    # (widen_factor), the trunk is found where the head's neck joint vouches for it. Measured
    # (seed 0): per frame 94.52 -> 95.94 % (0.232 -> 0.228 % wrong), as a stream 98.58 -> 98.92 %.
    on = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0)
    off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, options={"widen_factor": 1})
    assert on.findable >= off.findable + 1.0 and on.wrong <= off.wrong, (off, on)
    stream_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True,
                             options={"widen_factor": 1})
    assert walking2_stream.findable >= stream_off.findable + 0.2, (stream_off, walking2_stream)
    assert walking2_stream.wrong <= stream_off.wrong, (stream_off, walking2_stream)
    # dataWithNaNs' pelvis and right thigh, per frame (98.83 -> 99.30 %).
    nans = la.evaluate("opensim-core_dataWithNaNsWithSpaces.trc", max_frames=400, seed=0)
    nans_off = la.evaluate("opensim-core_dataWithNaNsWithSpaces.trc", max_frames=400, seed=0,
                           options={"widen_factor": 1})
    assert nans.findable >= nans_off.findable + 0.3 and nans.wrong <= nans_off.wrong, (nans_off, nans)


def test_chained_neighbours_label_lone_clusters(walking2_stream):
    # A lone cluster whose neighbour shows one marker, that neighbour jointed to a found part:
    # the neighbour's two joints must lie as far apart as in its frame, the marker at its
    # distances from both (chain_evidence). Turned round, the cluster moves its joint. Measured
    # (seed 0): pyCGM per frame 96.71 -> 97.71 % (its feet and forearms), walking2's stream
    # 98.92 -> 99.24 %, no wrong label more.
    off = {"chain_evidence": 0}
    on = la.evaluate("pyCGM_Movement_trial.c3d", max_frames=400, seed=0)
    no = la.evaluate("pyCGM_Movement_trial.c3d", max_frames=400, seed=0, options=off)
    assert on.findable >= no.findable + 0.5 and on.wrong <= no.wrong, (no, on)
    walking2_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=off)
    assert walking2_stream.findable >= walking2_off.findable + 0.2, (walking2_off, walking2_stream)
    assert walking2_stream.wrong <= walking2_off.wrong, (walking2_off, walking2_stream)


def test_continuity_across_parts(walking2_stream):
    # At the volume's edge walking2's left thigh cluster is alone, and the left shank's plate
    # fits its points better: the shank is chosen, ambiguous, unlabeled. The frames before had
    # the thigh there, unambiguous: continuity across parts keeps it (continuity_across_parts).
    # Measured (seeds 0-2): streams +0.10-0.20 %, reversed +0.15-0.29 %, offline +0.09-0.19 %,
    # no wrong label more.
    off = {"continuity_across_parts": 0}
    stream_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=off)
    assert walking2_stream.findable >= stream_off.findable + 0.1, (stream_off, walking2_stream)
    assert walking2_stream.wrong <= stream_off.wrong, (stream_off, walking2_stream)
    both = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=2, offline=True)
    both_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=2, offline=True, options=off)
    assert both.findable >= both_off.findable + 0.1 and both.wrong <= both_off.wrong, (both_off, both)


def test_partly_seen_neighbours_label_lone_clusters(walking2_stream):
    # A lone cluster beside two markers of its neighbour (too few to find it): where those two
    # points lie against the link bands tells the cluster's turned-round labeling, or a
    # congruent cluster of another segment, from the right one (partial_neighbours).
    off = {"partial_neighbours": 0}
    walking2_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=off)
    assert walking2_stream.findable > walking2_off.findable + 1.5, (walking2_stream, walking2_off)
    assert walking2_stream.wrong <= walking2_off.wrong, (walking2_stream, walking2_off)
    # Per frame, it lifts KneeltoProne01 over the goal, and walking2 labels more with fewer wrong.
    kneel = la.evaluate("auto-marker-label_KneeltoProne01.c3d", max_frames=400, seed=0)
    kneel_off = la.evaluate("auto-marker-label_KneeltoProne01.c3d", max_frames=400, seed=0, options=off)
    assert kneel.findable >= 99.5 and kneel.wrong <= 0.2, kneel
    assert kneel_off.findable < 99.5 and kneel.wrong <= kneel_off.wrong, kneel_off
    per_frame = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0)
    per_frame_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, options=off)
    assert per_frame.findable > per_frame_off.findable + 3.0, (per_frame, per_frame_off)
    assert per_frame.wrong <= per_frame_off.wrong, (per_frame, per_frame_off)


def test_lone_triangles_must_fit_tightly(walking2_stream):
    # A lone triangle (three markers, no neighbour found, not tracked) is labeled only if it fits
    # within 0.3 of the tolerance (isolated_max_rms) and within 3 mm (isolated_max_rms_mm).
    # Without the checks walking2's stream has over ten times the wrong labels, with the
    # relative one only over twice, for about the same findable labels.
    no_cap = {"isolated_max_rms_mm": 1e3, "isolated_supported_max_rms_mm": 1e3}
    loose = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True,
                        options={"isolated_max_rms": 1.0, **no_cap})
    relative = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=no_cap)
    assert walking2_stream.wrong <= 0.1 and 0.2 < loose.wrong, (walking2_stream, loose)
    assert walking2_stream.wrong * 10 < loose.wrong, (walking2_stream, loose)
    assert walking2_stream.wrong * 2 < relative.wrong < loose.wrong, (walking2_stream, relative)
    assert walking2_stream.findable >= loose.findable - 0.6, (walking2_stream, loose)


def test_lone_triangles_beside_a_partly_seen_neighbour(walking2_stream):
    # A lone triangle with a partly seen neighbour (two free points where the joint placed by its
    # pose puts that neighbour's markers) may fit to 6 mm rather than 3
    # (isolated_supported_max_rms_mm), unless another part's candidate on its points fits
    # better: at the volume's edge walking2's lone thigh cluster fits at 3-6 mm, its turned-round
    # labeling as well, and only the joint tells them apart. Measured (seed 0; 3 mm -> 6 mm):
    # per frame walking2 96.31 -> 97.07 %, dataWithNaNs 99.30 -> 99.67 % (over the goal),
    # constraintTest 98.27 -> 98.60 %; walking2's stream 99.44 -> 99.63 %; no wrong label more.
    held = {"isolated_supported_max_rms_mm": 3}
    for take, gain in (("opensim-core_walking2.c3d", 0.5), ("opensim-core_dataWithNaNsWithSpaces.trc", 0.25),
                       ("opensim-core_constraintTest.trc", 0.2)):
        on = la.evaluate(take, max_frames=400, seed=0)
        off = la.evaluate(take, max_frames=400, seed=0, options=held)
        assert on.findable >= off.findable + gain and on.wrong <= off.wrong + 0.005, (off, on)
    stream_off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=held)
    assert walking2_stream.findable >= stream_off.findable + 0.1, (stream_off, walking2_stream)
    assert walking2_stream.wrong <= stream_off.wrong, (stream_off, walking2_stream)


def test_continuity_remembers_through_a_gap():
    # walking2, seed 2: the head, lost for four frames (two of its markers in view), comes back
    # with three, alone, and its turned-round labeling fits better. Continuity remembers its
    # last labels for 6 frames (continuity_coast_frames), its motion carried on through the gap:
    # labeled (measured 99.28 -> 99.76 %). Remembered for 3 frames it is not.
    on = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=2, prior=True)
    off = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=2, prior=True,
                      options={"continuity_coast_frames": 3})
    assert on.findable >= off.findable + 0.3 and on.wrong <= off.wrong, (off, on)


def test_tracking_tolerates_deformation(walking2_stream):
    # track_tolerance_factor = 2: a part re-found near its previous pose may deform beyond
    # what the fit saw; with 1, the streams lose labels (and gain no right ones elsewhere).
    strict = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True,
                         options={"track_tolerance_factor": 1.0})
    assert walking2_stream.findable > strict.findable + 0.5, (walking2_stream, strict)
    assert walking2_stream.wrong <= strict.wrong + 0.01, (walking2_stream, strict)
    pycgm = la.evaluate("pyCGM_Movement_trial.c3d", max_frames=400, seed=0, prior=True)
    pycgm_strict = la.evaluate("pyCGM_Movement_trial.c3d", max_frames=400, seed=0, prior=True,
                               options={"track_tolerance_factor": 1.0})
    assert pycgm.findable > pycgm_strict.findable + 0.4 and pycgm.wrong <= pycgm_strict.wrong, (pycgm, pycgm_strict)


def test_fit_told_of_the_noise_labels_more():
    # The benchmark adds 0.5 mm of noise the take does not show; a fit told of it
    # (noise_mm = 0.5, the script's default) labels more, and no more wrong. Without the
    # widened search, which finds some of the parts a fit too tight misses.
    tight = {"widen_factor": 1}
    told = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=tight)
    deaf = la.evaluate("opensim-core_walking2.c3d", max_frames=400, seed=0, prior=True, options=tight,
                       fit_options={"noise_mm": 0.0})
    assert told.findable > deaf.findable + 0.5, (told, deaf)
    assert told.wrong <= deaf.wrong, (told, deaf)


def test_isolated_min_found_trades_labels_for_certainty():
    # On the real takes nearly every wrong label is on a part none of whose neighbours is found.
    base = la.evaluate("opensim-core_constraintTest.trc", max_frames=150, seed=0)
    strict = la.evaluate("opensim-core_constraintTest.trc", max_frames=150, seed=0,
                         options={"isolated_min_found": 4})
    assert strict.wrong <= 0.05 and strict.wrong <= base.wrong, (base, strict)
    assert strict.findable < base.findable
    assert strict.counts["labeled"] < base.counts["labeled"]


@pytest.mark.parametrize("take_name", ["auto-marker-label_KneeltoProne01.c3d",
                                       "opensim-core_dataWithNaNsWithSpaces.trc"])
def test_per_frame_meets_the_goal(take_name):
    # Each frame on its own (no temporal prior), two of the five takes reach the goal (measured,
    # seed 0: KneeltoProne01 99.76 / 0.033 %, dataWithNaNs 99.67 / 0.13 %).
    m = la.evaluate(take_name, max_frames=400, seed=0)
    assert m.findable >= 99.5 and m.wrong <= 0.2, m


@pytest.mark.xfail(reason="per frame (no temporal prior) these takes stay short of the goal (>= 99.5 % "
                          "findable correct), as streams and offline they meet it; why: label_accuracy "
                          "--misses, docs/labeling.md 'Where per-frame labeling stops'", strict=True)
@pytest.mark.parametrize("take_name", ["opensim-core_walking2.c3d", "pyCGM_Movement_trial.c3d",
                                       "opensim-core_constraintTest.trc"])
def test_per_frame_short_of_the_goal(take_name):
    # Measured (seed 0, 150 frames): walking2 97.18 %, pyCGM 97.71 %, constraintTest 98.81 %.
    m = la.evaluate(take_name, max_frames=150, seed=0)
    assert m.findable >= 99.5 and m.wrong <= 0.2, m


def test_loose_parts_are_searched_last():
    # KneeltoProne01's hands and feet are loose clusters (tolerances 16-35 mm, 20-60 candidates a
    # frame). Placed early in the whole-body search because a neighbour was, their wide bands
    # pruned little and they multiplied the nodes of every part after them: 35,522 nodes in the
    # worst of these frames (a 5 ms frame). Searched last, the worst takes under 10,000, the
    # median about a third; the labels did not change (docs/labeling.md, "Whole body").
    take, seg, pts = la.load("auto-marker-label_KneeltoProne01.c3d")
    fit_frames, test_frames = la.split_frames(pts, take.rate)
    test_frames = test_frames[np.linspace(0, len(test_frames) - 1, 400).astype(int)]
    model, _ = fit_model(seg, pts, seg.markers, frames=fit_frames, noise_mm=la.NOISE_MM)
    frames, _, _ = la.make_frames(pts[test_frames], np.random.default_rng(0))
    results = Labeler(model, threads=1).label_batch(frames)
    nodes = np.array([r._raw.nodes for r in results])
    assert nodes.max() < 10_000 and np.median(nodes) < 200, (nodes.max(), np.median(nodes))
    assert all(r._raw.search_complete for r in results)


def test_thread_script_measures_what_it_says(capsys):
    """tools/bench/label_threads.py (docs/labeling.md, threads): the forced labelers put every
    frame on the pool, the 1-thread one none, and the default one none at a 262 fps cadence."""
    spec = importlib.util.spec_from_file_location("label_threads", REPO / "tools" / "bench" / "label_threads.py")
    lt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lt)
    m = lt.measure("opensim-core_constraintTest.trc", frames=12, rounds=1, gap_s=0.0038)
    assert m["frames"] == 12
    assert all(np.isfinite(v) and v > 0 for v in m["median_us"].values())
    assert m["parallel_frames"] == {"1thr": 0, "spin": 12, "sleep": 12, "default": 0}
    assert lt.main(["--frames", "4", "--rounds", "1", "--take", "opensim-core_constraintTest.trc"]) == 0
    out = capsys.readouterr().out
    assert "back to back" in out and "opensim-core_constraintTest.trc" in out


def test_per_frame_misses_are_accounted_for():
    # label_accuracy --misses puts every findable marker left unlabeled per frame down to one
    # cause (docs/labeling.md, "Where per-frame labeling stops").
    parts = {}
    for take_name in ("opensim-core_walking2.c3d", "pyCGM_Movement_trial.c3d"):
        n, causes, by_part = la.misses(take_name, max_frames=150, seed=0)
        m = la.evaluate(take_name, max_frames=150, seed=0)
        assert n == m.counts["findable"], (n, m)
        assert sum(causes.values()) == m.counts["findable"] - m.counts["findable_ok"], (causes, m)
        assert sum(sum(c.values()) for c in by_part.values()) == sum(causes.values())
        assert set(causes) == set(la.MISS_CAUSES)
        parts[take_name] = by_part
    # walking2's lone head: its turned-round reading scores better than the truth (measured 22).
    head = parts["opensim-core_walking2.c3d"]["head"]
    assert head["rival_better_lone"] >= 15, head


def test_per_frame_misses_name_what_holds_them():
    # The causes name the rule that keeps the markers unlabeled: lift it and they are labeled.
    # pyCGM's lone left foot fits at 4.4-5.8 mm, over the 3 mm cap on lone triangles (measured
    # 46 held; 7 with a 10 mm cap).
    _, _, by_part = la.misses("pyCGM_Movement_trial.c3d", max_frames=150, seed=0)
    assert by_part["lfoot"]["held_lone"] >= 30, by_part
    _, _, loose = la.misses("pyCGM_Movement_trial.c3d", max_frames=150, seed=0,
                            options={"isolated_max_rms_mm": 10.0})
    assert loose.get("lfoot", {}).get("held_lone", 0) <= 15, loose
    # constraintTest's lone clusters within the ambiguity margin of a rival (measured 31): with
    # no margin none is left there, and wrong labels rise (3 -> 10), which is what the margin is
    # for.
    _, causes, _ = la.misses("opensim-core_constraintTest.trc", max_frames=150, seed=0)
    _, no_margin, _ = la.misses("opensim-core_constraintTest.trc", max_frames=150, seed=0,
                                options={"ambiguity_margin": 0.0})
    assert causes["rival_in_margin_lone"] >= 20, causes
    assert no_margin["rival_in_margin_lone"] == 0 and no_margin["wrong"] > causes["wrong"], no_margin
