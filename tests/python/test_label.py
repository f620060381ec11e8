"""ptmocap.label: body models, the labeler API, invariance, threads, reference agreement."""

from __future__ import annotations

import numpy as np
import pytest

from ptmocap import ConfigError, FileFormatError, _core
from ptmocap.label import BodyModel, Joint, Labeler, Link, Part


def full_body(seed: int = 1) -> tuple[object, BodyModel]:
    body = _core.ArticulatedBody.full_body_48(seed)
    return body, BodyModel.from_core(body.model)


def small_model() -> BodyModel:
    parts = {
        "thigh": Part(["HIP", "T1", "T2", "KNEE"], np.array([[0, 0, 0], [60, 30, -150], [-40, 55, -260], [10, 0, -420.0]]), 3.0),
        "shank": Part(["KNEE", "S1", "S2", "ANK"], np.array([[0, 0, 0], [55, -20, -130], [-35, 60, -240], [5, 10, -400.0]]), 3.0),
    }
    return BodyModel(parts, [Link("thigh", "shank", [("T2", "S1", 100.0, 400.0)])], {"EXTRA": [("thigh", "T1", 10.0, 500.0), ("shank", "S1", 10.0, 500.0)]})


class TestBodyModel:
    def test_round_trip(self, tmp_path):
        _, model = full_body()
        path = tmp_path / "body.yaml"
        model.save(path)
        again = BodyModel.load(path)
        assert again.marker_names == model.marker_names
        assert len(again.marker_names) == 48
        for name, p in model.parts.items():
            np.testing.assert_allclose(again.parts[name].local_mm, p.local_mm, atol=1e-3)
            assert again.parts[name].tolerance_mm == pytest.approx(p.tolerance_mm)
        assert [(lk.part_a, lk.part_b, len(lk.bands)) for lk in again.links] == [
            (lk.part_a, lk.part_b, len(lk.bands)) for lk in model.links]

    def test_shared_marker_listed_once(self):
        m = small_model()
        assert m.marker_names == ["HIP", "T1", "T2", "KNEE", "S1", "S2", "ANK", "EXTRA"]

    def test_too_few_markers_names_part(self):
        with pytest.raises(ConfigError, match=r"part 'foot' has 2 marker\(s\) \(A, B\)"):
            BodyModel({"foot": Part(["A", "B"], np.zeros((2, 3)))})

    def test_collinear_names_part_and_markers(self):
        with pytest.raises(ConfigError, match=r"part 'arm': markers A, B, C are collinear"):
            BodyModel({"arm": Part(["A", "B", "C"], np.array([[0, 0, 0], [100, 0, 0], [250, 0, 0.0]]))})

    def test_duplicate_marker(self):
        with pytest.raises(ConfigError, match=r"marker 'A' listed twice in part 'p'"):
            BodyModel({"p": Part(["A", "B", "A"], np.array([[0, 0, 0], [100, 0, 0], [0, 90, 0.0]]))})

    def test_link_to_unknown_part(self):
        m = small_model()
        with pytest.raises(ConfigError, match=r"unknown part 'arm'"):
            BodyModel(m.parts, [Link("thigh", "arm", [])])

    def test_link_marker_not_in_part(self):
        m = small_model()
        with pytest.raises(ConfigError, match=r"marker 'S1' is not in part 'thigh'"):
            BodyModel(m.parts, [Link("thigh", "shank", [("S1", "S2", 1.0, 2.0)])])

    def test_joint_round_trip_and_errors(self, tmp_path):
        m = small_model()
        joint = Joint(np.array([10.0, 0.0, -420.0]), np.array([0.0, 0.0, 0.0]), 12.5)
        m = BodyModel(m.parts, [Link("thigh", "shank", m.links[0].bands, [joint])], m.extras)
        path = tmp_path / "body.yaml"
        m.save(path)
        again = BodyModel.load(path)
        (j,) = again.links[0].joints
        np.testing.assert_allclose(j.local_a, joint.local_a)
        np.testing.assert_allclose(j.local_b, joint.local_b)
        assert j.tolerance_mm == pytest.approx(12.5)
        core = BodyModel.from_core(again.to_core())
        assert core.links[0].joints[0].tolerance_mm == pytest.approx(12.5)
        with pytest.raises(ConfigError, match=r"link thigh-shank: joint tolerance_mm must be > 0"):
            BodyModel(m.parts, [Link("thigh", "shank", [], [Joint(np.zeros(3), np.zeros(3), 0.0)])])
        bad = tmp_path / "bad.yaml"
        bad.write_text(path.read_text().replace("tolerance_mm: 12.5", "tolerance_mm: wide"))
        with pytest.raises(ConfigError, match=r"links\[0\]\.joints\[0\]"):
            BodyModel.load(bad)

    def test_load_errors(self, tmp_path):
        with pytest.raises(FileFormatError):
            BodyModel.load(tmp_path / "missing.yaml")
        bad = tmp_path / "bad.yaml"
        bad.write_text("parts:\n  p:\n    markers:\n      A: [1, 2]\n")
        with pytest.raises(ConfigError, match=r"part 'p', marker 'A': expected \[x, y, z\]"):
            BodyModel.load(bad)


class TestLabeler:
    def test_clean_frames_fully_labeled(self):
        body, model = full_body(2)
        lab = Labeler(model)
        for seed in range(20):
            xyz, truth = body.sample(seed, 0.0, 0, 0.3)
            r = lab.label(xyz)
            np.testing.assert_array_equal(r.assignment, truth)
            assert r.assignment.dtype == np.int32
            assert r.estimated == {}
            assert all(p.found and p.rms_mm < 1.5 for p in r.parts.values())
            assert all(c >= 1 for c in r.candidates.values())
            assert r.time_us > 0

    def test_estimated_markers(self):
        body, model = full_body(3)
        lab = Labeler(model)
        xyz, truth = body.sample(7, 0.0, 0, 0.0)
        drop = int(np.flatnonzero(truth == model.marker_names.index("pelvis_1"))[0])
        true_pos = xyz[drop].copy()
        xyz[drop] = np.nan
        r = lab.label(xyz)
        assert r.assignment[drop] == -1
        mi = model.marker_names.index("pelvis_1")
        assert mi in r.estimated
        np.testing.assert_allclose(r.estimated[mi], true_pos, atol=1e-6)
        pose = r.parts["pelvis"]
        assert pose.found and pose.num_found == 3
        np.testing.assert_allclose(pose.rotation @ pose.rotation.T, np.eye(3), atol=1e-9)

    def test_rigid_motion_invariance(self):
        body, model = full_body(4)
        lab = Labeler(model)
        rng = np.random.default_rng(0)
        for seed in range(20):
            xyz, _ = body.sample(100 + seed, 0.1, 2, 0.5)
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            w, x, y, z = q
            rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            moved = xyz @ rot.T + rng.uniform(-5000, 5000, 3)
            np.testing.assert_array_equal(lab.label(xyz).assignment, lab.label(moved).assignment)

    def test_shuffle_and_nan_rows(self):
        body, model = full_body(5)
        lab = Labeler(model)
        xyz, truth = body.sample(3, 0.0, 2, 0.3)
        perm = np.random.default_rng(1).permutation(len(truth))
        padded = np.vstack([np.full((3, 3), np.nan), xyz[perm]])
        r = lab.label(padded)
        np.testing.assert_array_equal(r.assignment[:3], -1)
        np.testing.assert_array_equal(r.assignment[3:], truth[perm])

    def test_batch_threads_identical(self):
        body, model = full_body(6)
        frames = []
        for seed in range(40):
            xyz, _ = body.sample(seed, 0.0, 2, 0.5)
            xyz[np.random.default_rng(seed).random(len(xyz)) < 0.1] = np.nan
            frames.append(xyz)
        frames = np.stack(frames)
        one = Labeler(model, threads=1).label_batch(frames)
        two = Labeler(model, threads=2).label_batch(frames)
        single = Labeler(model, threads=2)
        # The part searches on the pool for every frame, its workers spinning or asleep.
        spinning = Labeler(model, threads=2, parallel_min_us=0)
        sleeping = Labeler(model, threads=2, parallel_min_us=0, pool_spin_us=0)
        for a, b, f in zip(one, two, frames):
            np.testing.assert_array_equal(a.assignment, b.assignment)
            np.testing.assert_array_equal(a.assignment, single.label(f).assignment)
            for lab in (spinning, sleeping):
                r = lab.label(f)
                assert r.parallel_parts
                np.testing.assert_array_equal(a.assignment, r.assignment)
        assert not Labeler(model, threads=1, parallel_min_us=0).label(frames[0]).parallel_parts
        with pytest.raises(ValueError, match="pool_spin_us"):
            Labeler(model, threads=2, pool_spin_us=-1)

    def test_reference_agrees_on_unambiguous_scenes(self):
        body = _core.ArticulatedBody.table3(8)
        model = BodyModel.from_core(body.model)
        fast, ref = Labeler(model), Labeler(model, method="reference")
        compared = 0
        for seed in range(30):
            xyz, _ = body.sample(seed, 0.1 if seed % 2 else 0.0, 2, 0.5)
            a, b = fast.label(xyz), ref.label(xyz)
            assert a.candidates == b.candidates
            if all(c <= 1 for c in a.candidates.values()):
                compared += 1
                np.testing.assert_array_equal(a.assignment, b.assignment)
        assert compared >= 20

    def test_clean_frame_after_garbage_with_prior(self):
        body, model = full_body(7)
        clean, truth = body.sample(1, 0.0, 0, 0.3)
        garbage = np.random.default_rng(2).uniform(-1500, 1500, clean.shape)
        lab = Labeler(model, use_prior=True)
        rs = lab.label_batch(np.stack([clean, garbage, clean]))
        np.testing.assert_array_equal(rs[0].assignment, truth)
        np.testing.assert_array_equal(rs[2].assignment, truth)
        # A right prior prunes the search and gives the same labels.
        again = lab.label(clean, prior=rs[0])
        assert again.used_prior
        np.testing.assert_array_equal(again.assignment, truth)

    def test_bad_input(self):
        _, model = full_body()
        lab = Labeler(model)
        with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
            lab.label(np.zeros((4, 2)))
        with pytest.raises(ValueError, match=r"\(F, N, 3\)"):
            lab.label_batch(np.zeros((4, 3)))
        with pytest.raises(ValueError, match="method"):
            Labeler(model, method="magic")
        with pytest.raises(ValueError, match="min_found"):
            Labeler(model, min_found=2)
        assert (lab.label(np.zeros((0, 3))).assignment == -1).all()

    def test_table1_candidates(self):
        core_model, xyz, truth = _core.make_table1_case(5, 36, 3)
        model = BodyModel.from_core(core_model)
        r = Labeler(model).label(xyz)
        assert all(c == 6 for c in r.candidates.values())
        np.testing.assert_array_equal(r.assignment >= 0, truth >= 0)
        np.testing.assert_array_equal(r.assignment[truth >= 0] % 5, truth[truth >= 0] % 5)
