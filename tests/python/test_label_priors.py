"""The vertical pose prior end to end: `model fit` learns it, the labeler uses it (issue 22,
"a symmetric three-marker rigid object with no links is labeled from the first frame that its
pose prior decides")."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ptmocap.label import Labeler
from ptmocap.model_fit import fit_model, parse_segments

# A prop on an isosceles triangle lying flat (a wheelchair frame, a start block), mm: turned about
# its symmetry axis (local y) it fits the same three points with its base markers swapped.
PROP = np.array([[0.0, 220.0, 0.0], [-150.0, 0.0, 0.0], [150.0, 0.0, 0.0]])
NAMES = ["apex", "left", "right"]
SEGMENTS = {"parts": {"prop": NAMES}, "up": "z"}


def _frames(n: int, seed: int, noise_mm: float = 0.3) -> np.ndarray:
    """(n, 3, 3): the prop upright (tilted up to ~6 degrees), at any heading and place."""
    rng = np.random.default_rng(seed)
    yaw = Rotation.from_euler("z", rng.uniform(0, 2 * np.pi, (n, 1)))
    tilt = Rotation.from_rotvec(rng.normal(0.0, 0.05, (n, 3)))
    r = (yaw * tilt).as_matrix()
    t = rng.uniform(-1500.0, 1500.0, (n, 3)) + np.array([0.0, 0.0, 2000.0])
    return np.einsum("fij,mj->fmi", r, PROP) + t[:, None] + rng.normal(0.0, noise_mm, (n, 3, 3))


def _label(model, frames: np.ndarray, seed: int) -> tuple[int, int, int]:
    """(correct, wrong, unlabeled) over the frames, shuffled, with two ghosts each."""
    rng = np.random.default_rng(seed)
    lab = Labeler(model, pose_prior_weight=0.1)
    correct = wrong = unlabeled = 0
    for f in frames:
        ghosts = f.mean(axis=0) + rng.uniform(-800.0, 800.0, (2, 3))
        pts = np.concatenate([f, ghosts])
        order = rng.permutation(len(pts))
        truth = np.array([0, 1, 2, -1, -1])[order]
        a = lab.label(pts[order]).assignment
        correct += int(np.sum((a == truth) & (truth >= 0)))
        wrong += int(np.sum((a != truth) & (a >= 0)))
        unlabeled += int(np.sum((a < 0) & (truth >= 0)))
    return correct, wrong, unlabeled


@pytest.fixture(scope="module")
def model():
    m, _ = fit_model(parse_segments(SEGMENTS), _frames(400, seed=1), NAMES)
    return m


def test_fit_learns_that_the_prop_stands_upright(model):
    prop = model.parts["prop"]
    assert prop.up_kappa > 5.0
    # The lab's up in the prop's frame is the triangle's normal.
    normal = np.cross(prop.local_mm[1] - prop.local_mm[0], prop.local_mm[2] - prop.local_mm[0])
    assert abs(float(np.dot(prop.up_local, normal / np.linalg.norm(normal)))) > 0.99


def test_symmetric_prop_is_labeled_from_its_first_frame(model):
    assert _label(model, _frames(50, seed=2), seed=3) == (150, 0, 0)


def test_without_the_prior_the_prop_is_a_tie():
    m, _ = fit_model(parse_segments(SEGMENTS), _frames(400, seed=1), NAMES)
    m.parts["prop"].up_kappa = 0.0
    m.parts["prop"].up_local = None
    # Only the apex, the same in both mappings, is labeled.
    assert _label(m, _frames(50, seed=2), seed=3) == (50, 0, 100)
