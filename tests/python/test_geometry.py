"""Geometry core from Python: property tests with hypothesis (project/unproject identity, DH pose
vs an independent composition, inverse pointing), batch shapes and NaN handling."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ptmocap import Camera, DhLink, Intrinsics, PanTiltHead, load_studio_config

angles = st.floats(-3.0, 3.0)
small = st.floats(-0.05, 0.05)
mm = st.floats(-30.0, 30.0)


def _rot(axis, a):
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


def _hom(R=np.eye(3), t=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def _aa(v):
    n = np.linalg.norm(v)
    return np.eye(3) if n == 0 else _rot(v / n, n)


@settings(max_examples=200, deadline=None)
@given(pan=angles, tilt=angles, e=st.lists(small, min_size=8, max_size=8),
       t=st.lists(mm, min_size=7, max_size=7))
def test_dh_pose_equals_elementary_composition(pan, tilt, e, t):
    h = PanTiltHead.ceiling_mounted(np.array([1000.0, -500.0, 3000.0]), 0.3)
    h.pan = DhLink(e[0], e[1], t[0], t[1])
    h.tilt = DhLink(e[2], math.pi / 2 + e[3], t[2], t[3])
    h.mount_rotation = h.mount_rotation + np.array(e[4:7])
    h.mount_translation = np.array(t[4:7])
    X, Z = [1, 0, 0], [0, 0, 1]

    def link(k, q):
        return (_hom(_rot(X, k.alpha)) @ _hom(t=(k.a, 0, 0)) @ _hom(_rot(Z, q + k.theta_offset))
                @ _hom(t=(0, 0, k.d)))

    expected = (_hom(_aa(h.base_rotation), h.base_translation) @ link(h.pan, pan)
                @ link(h.tilt, tilt) @ _hom(_aa(h.mount_rotation), h.mount_translation))
    R, tr = h.world_from_cam(pan, tilt)
    np.testing.assert_allclose(R, expected[:3, :3], atol=1e-12)
    np.testing.assert_allclose(tr, expected[:3, 3], atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(u=st.floats(0, 511), v=st.floats(0, 511), depth=st.floats(300, 8000),
       k1=st.floats(-0.3, 0.1), k2=st.floats(-0.05, 0.08), p=st.lists(st.floats(-1e-3, 1e-3),
                                                                      min_size=2, max_size=2))
def test_project_of_unproject_is_identity(u, v, depth, k1, k2, p):
    intr = Intrinsics()
    intr.alpha, intr.k1, intr.k2, intr.p1, intr.p2 = 600.0, k1, k2, p[0], p[1]
    cam = Camera("c", intr, PanTiltHead.ceiling_mounted(np.array([0.0, 0.0, 3000.0]), 1.0))
    cam.set_angles(0.2, 0.7)
    d = cam.unproject(np.array([[u, v]]))
    X = cam.center + depth * d[0]
    px, valid, inside = cam.project(X[None])
    assert valid[0]
    np.testing.assert_allclose(px[0], [u, v], atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-2500, 2500), y=st.floats(-2500, 2500), z=st.floats(0, 2000))
def test_inverse_pointing_puts_target_on_optical_axis(x, y, z):
    cfg = load_studio_config()
    target = np.array([x, y, z])
    for cc in cfg.true_cameras():  # imperfect heads: Newton, not only the closed form
        head = cc.head.to_core()
        r = head.aim_at(target, *cc.home)
        assert r.ok, r.why
        R, t = head.cam_from_world(r.pan, r.tilt)
        c = R @ target + t
        assert c[2] > 0
        assert math.atan2(math.hypot(c[0], c[1]), c[2]) < 1e-9


def test_batch_project_shapes_and_behind_points():
    cam = load_studio_config().nominal_cameras()[0]
    pts = np.array([[0.0, 0.0, 1000.0], [9000.0, 9000.0, 9000.0], [np.nan, 0, 0]])
    px, valid, inside = cam.project(pts)
    assert px.shape == (3, 2) and valid.shape == (3,) and inside.shape == (3,)
    assert valid[0] and inside[0]
    assert not inside[2]
    rays = cam.unproject(np.array([[np.nan, 1.0], [10.0, 20.0]]))
    assert np.isnan(rays[0]).all() and abs(np.linalg.norm(rays[1]) - 1) < 1e-12
