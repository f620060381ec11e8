"""Several subjects in one volume (ptmocap.scene, issue 28): the union, identities, the CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ptmocap.label import BodyModel, Part
from ptmocap.scene import Scene, identity_counts, model_prefix, numbered_names

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "bench"))

import scene_eval  # noqa: E402


def _object(seed: int, markers: int = 5, prefix: str = "") -> BodyModel:
    shape = np.random.default_rng(seed).uniform(-80, 80, (markers, 3))
    return BodyModel({f"{prefix}body": Part([f"{prefix}m{k}" for k in range(markers)], shape, 3.0)})


def test_union_prefixes_names_and_counts_identical_subjects():
    s = Scene.from_models([_object(1), _object(2)], names=["bat", "wand"], counts=[1, 3])
    assert s.subject_names == ["bat", "wand1", "wand2", "wand3"]
    assert s.model.marker_names[:2] == ["bat:m0", "bat:m1"]
    assert s.model.part_names == ["bat:body", "wand1:body", "wand2:body", "wand3:body"]
    assert s.marker_subject.tolist() == [0] * 5 + [1] * 5 + [2] * 5 + [3] * 5
    assert s.local_marker(np.array([-1, 0, 7, 19])).tolist() == [-1, 0, 2, 4]
    assert numbered_names("wand", 1) == ["wand"]


def test_a_models_own_prefix_names_its_subject_and_is_not_doubled():
    m = _object(3, prefix="Nick01:")
    assert model_prefix(m) == "Nick01"
    s = Scene.from_models([m, _object(4)])
    assert s.subject_names == ["Nick01", "subject2"]
    assert s.model.marker_names[0] == "Nick01:m0"
    assert s.model.part_names[0] == "Nick01:body"


def test_bad_scenes_name_the_subject():
    with pytest.raises(ValueError, match="'a' given twice"):
        Scene.from_models([_object(1), _object(2)], names=["a", "a"])
    with pytest.raises(ValueError, match="holds ':'"):
        Scene.from_models([_object(1)], names=["a:b"])
    with pytest.raises(ValueError, match="2 names for 1 models"):
        Scene.from_models([_object(1)], names=["a", "b"])
    with pytest.raises(ValueError, match="count must be >= 1"):
        Scene.from_models([_object(1)], counts=[0])


def test_identity_counts_sees_a_swap_and_a_wrong_marker():
    s = Scene.from_models([_object(1, markers=3)], names=["o"], counts=[2])
    truth_s = np.array([[0, 0, 0, 1, 1, 1]] * 3)
    truth_m = np.array([[0, 1, 2, 0, 1, 2]] * 3)
    right = np.array([0, 1, 2, 3, 4, 5])
    swapped = np.array([3, 4, 5, 0, 1, 2])
    one_wrong = np.array([0, 2, 1, 3, 4, 5])
    c = identity_counts(s, np.stack([right, swapped, one_wrong]), truth_s, truth_m)
    assert c["swaps"] == 4  # both subjects swap in frame 1 and back in frame 2
    assert c["correct"] == 6 + 0 + 4 and c["wrong"] == 8
    # Identical subjects named by first sight: a stream that starts swapped is no swap.
    c = identity_counts(s, np.stack([swapped, swapped, swapped]), truth_s, truth_m, interchangeable=True)
    assert c["swaps"] == 0 and c["correct"] == 18


@pytest.mark.parametrize("objects", [2, 4, 6])
def test_congruent_objects_are_labeled_whole_in_every_frame(objects):
    # The paper's Table 1 shape as identical moving subjects, each frame on its own: every
    # object's points go to one subject (which one is not in one frame's points).
    scene, pts, ts, tm = scene_eval.congruent_stream(objects, 4, 36, 60, seed=objects)
    a, _, _ = scene_eval.label_stream(scene, pts, prior=False)
    sub, loc = scene.subject_of(a), scene.local_marker(a)
    real = ts >= 0
    assert np.all(a[~real] == -1)
    assert np.all(loc[real] == tm[real])
    for f in range(len(pts)):
        pairs = {(int(t), int(s_)) for t, s_ in zip(ts[f][real[f]], sub[f][real[f]])}
        assert len(pairs) == objects and len({p[1] for p in pairs}) == objects


@pytest.mark.parametrize("objects", [2, 6])
def test_congruent_objects_keep_their_names_over_time(objects):
    # Along a stream the prior keeps each identical subject on its object, passing within cm of
    # the others: no swap, every marker labeled.
    scene, pts, ts, tm = scene_eval.congruent_stream(objects, 4, 36, 200, seed=10 + objects)
    a, _, _ = scene_eval.label_stream(scene, pts, prior=True)
    c = identity_counts(scene, a, ts, tm, interchangeable=True)
    assert c["swaps"] == 0
    assert c["correct"] >= 0.995 * int((ts >= 0).sum()) and c["wrong"] == 0


def test_two_real_subjects_as_one_stream():
    # walking2 walks past the kneeling subject of KneeltoProne01 (500 mm beside its path), both
    # labeled as one scene stream (measured: findable 99.58 / 99.98 %, wrong 0.025 %).
    m, per = scene_eval.two_takes("opensim-core_walking2.c3d", "auto-marker-label_KneeltoProne01.c3d", 200, 0,
                                  500.0, 90.0)
    for name, (findable, ok) in per.items():
        assert ok >= 0.99 * findable, (name, findable, ok)
    assert m["wrong"] <= 0.002 * m["labeled"], m
    assert m["swaps"] <= 1, m


def test_two_subjects_of_one_model_are_labeled_and_keep_their_names():
    # walking2 twice (the second turned and 1 m beside the first's path): one frame cannot tell the
    # two apart, so the first labeled frame names them and the prior keeps the names (measured
    # over these 200 frames: 6 wrong of 4947 labels, 0 swaps; before, the exchanged rival left
    # every point unlabeled).
    m, per = scene_eval.two_takes("opensim-core_walking2.c3d", "opensim-core_walking2.c3d", 200, 0, 1000.0, 90.0)
    for name, (findable, ok) in per.items():
        assert ok >= 0.8 * findable, (name, findable, ok)
    assert m["wrong"] <= 0.002 * m["labeled"] and m["swaps"] == 0, m


def _run(*args):
    return subprocess.run([sys.executable, "-m", "ptmocap", *args], capture_output=True, text=True, cwd=ROOT)


def test_cli_labels_a_scene_and_writes_its_subjects(tmp_path):
    from ptmocap.io import Take, read_take, write_take

    bat, wand = _object(5), _object(6, markers=4)
    bat.save(tmp_path / "bat.yaml")
    wand.save(tmp_path / "wand.yaml")
    rng = np.random.default_rng(0)
    frames = []
    for f in range(40):
        b = np.asarray(bat.parts["body"].local_mm) + [10.0 * f, 0, 0]
        w = np.asarray(wand.parts["body"].local_mm) + [400.0 - 10.0 * f, 150.0, 0]
        frames.append(np.vstack([b, w])[rng.permutation(9)] + rng.normal(0, 0.2, (9, 3)))
    take = Take(points=np.array(frames), labels=[f"*{k}" for k in range(9)], rate=100.0)
    write_take(tmp_path / "in.c3d", take)
    r = _run("label", str(tmp_path / "in.c3d"), "-o", str(tmp_path / "out.c3d"), "--model", str(tmp_path / "bat.yaml"),
             "--model", str(tmp_path / "wand.yaml"), "--name", "alice", "--name", "bob", "--mode", "stream", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "subject alice" in r.stdout and "subject bob" in r.stdout
    out = read_take(tmp_path / "out.c3d")
    assert out.metadata["subjects"] == ["alice", "bob"]
    assert out.labels == [f"alice:m{k}" for k in range(5)] + [f"bob:m{k}" for k in range(4)]
    expect = np.array([np.vstack([np.asarray(bat.parts["body"].local_mm) + [10.0 * f, 0, 0],
                                  np.asarray(wand.parts["body"].local_mm) + [400.0 - 10.0 * f, 150.0, 0]])
                       for f in range(40)])
    assert np.all(np.isfinite(out.points))
    assert np.max(np.abs(out.points - expect)) < 2.0


def test_cli_scene_errors_are_one_line(tmp_path):
    _object(1).save(tmp_path / "a.yaml")
    write_args = ["label", str(tmp_path / "missing.c3d"), "-o", str(tmp_path / "o.c3d"),
                  "--model", str(tmp_path / "a.yaml"), "--model", str(tmp_path / "a.yaml")]
    r = _run(*write_args, "--name", "x")
    assert r.returncode != 0 and "--name: 1 names for 2 --model" in r.stderr and "Traceback" not in r.stderr
    r = _run(*write_args, "--name", "x", "--name", "x")
    assert r.returncode != 0 and "'x' given twice" in r.stderr and "Traceback" not in r.stderr


def test_cli_count_names_identical_subjects_after_the_model_file(tmp_path):
    from ptmocap.io import Take, read_take, write_take

    wand = _object(7, markers=4)
    wand.save(tmp_path / "wand.yaml")
    local = np.asarray(wand.parts["body"].local_mm)
    frames = np.array([np.vstack([local + [300.0 * k, 10.0 * f, 0] for k in range(3)]) for f in range(5)])
    write_take(tmp_path / "in.c3d", Take(points=frames, labels=[f"*{k}" for k in range(12)], rate=100.0))
    r = _run("label", str(tmp_path / "in.c3d"), "-o", str(tmp_path / "out.c3d"), "--model", str(tmp_path / "wand.yaml"),
             "--count", "3", "--mode", "per-frame", "--quiet")
    assert r.returncode == 0, r.stderr
    out = read_take(tmp_path / "out.c3d")
    assert out.metadata["subjects"] == ["wand1", "wand2", "wand3"]
    assert out.labels[4:8] == [f"wand2:m{k}" for k in range(4)]
    # Each frame on its own: all three wands labeled, each whole (which is which is arbitrary).
    assert np.all(np.isfinite(out.points))
    for s in range(3):
        got = out.points[:, 4 * s:4 * s + 4]
        assert any(np.max(np.abs(got - frames[:, 4 * k:4 * k + 4])) < 1e-3 for k in range(3))
