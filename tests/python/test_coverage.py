"""ptmocap.coverage and ``ptmocap coverage``."""

from __future__ import annotations

import numpy as np
import pytest
from ptmocap.cli import main
from ptmocap.config import load_studio_config
from ptmocap.coverage import CoverageOptions, compute_coverage, format_table, plot_coverage

FAST = dict(cell_mm=400.0, dz_mm=900.0, aim_heights_mm=(0.0, 900.0), aim_offsets_mm=(-1000.0, 0.0))


def test_pantilt_covers_at_least_the_fixed_layout_and_counts_are_consistent():
    cfg = load_studio_config()
    o = CoverageOptions(**FAST)
    res = compute_coverage(cfg, o)
    for k in (2, 3):
        assert res.area_m2("pantilt", k) >= res.area_m2("fixed", k)
        assert res.volume_m3("pantilt", k) >= res.volume_m3("fixed", k) > 0
        # A voxel counted for a fixed layout really projects into that many images.
        cams = cfg.nominal_cameras()
        iz, iy, ix = 1, len(res.ys) // 2, len(res.xs) // 3
        p = np.array([[res.xs[ix], res.ys[iy], res.zs[iz]]])
        n = 0
        for cam, (pan, tilt) in zip(cams, res.fixed_angles[k]):
            cam.set_angles(float(pan), float(tilt))
            _, valid, inside = cam.project(p)
            n += int(valid[0] and inside[0])
        assert n == res.fixed_counts[k][iz, iy, ix]
    assert res.area_m2("pantilt", 3) <= 25.0 + 1e-9  # never more than the floor
    text = format_table(res, o)
    assert "2.364" in text and ">=3" in text


def test_joint_limits_bound_the_pantilt_coverage():
    cfg = load_studio_config()
    o = CoverageOptions(**FAST)
    wide = compute_coverage(cfg, o)
    for cam in cfg.cameras:  # almost no pan range: each camera keeps looking one way
        cam.head.pan_limits_deg = [-5.0, 5.0]
        cam.home_deg = [0.0, cam.home_deg[1]]
    narrow = compute_coverage(cfg, o)
    assert narrow.volume_m3("pantilt", 3) < 0.8 * wide.volume_m3("pantilt", 3)


def test_single_camera_covers_nothing_twice():
    cfg = load_studio_config()
    cfg.cameras = cfg.cameras[:1]
    res = compute_coverage(cfg, CoverageOptions(**FAST))
    assert res.area_m2("fixed", 2) == 0 and res.area_m2("pantilt", 2) == 0


def test_bad_options():
    with pytest.raises(ValueError, match="cell_mm"):
        CoverageOptions(cell_mm=0).check()
    with pytest.raises(ValueError, match="extent_mm"):
        CoverageOptions(extent_mm=(1, 0, 0, 1)).check()


def test_cli_prints_ratio_and_writes_maps(tmp_path, capsys):
    rc = main(["coverage", "--cell-mm", "500", "--dz-mm", "900", "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "ratio" in out and "2.364" in out and "pan-tilt" in out
    for k in (2, 3):
        png = tmp_path / f"coverage_k{k}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_returns_paths(tmp_path):
    res = compute_coverage(load_studio_config(), CoverageOptions(**FAST))
    paths = plot_coverage(res, tmp_path, prefix="x")
    assert [p.name for p in paths] == ["x_k2.png", "x_k3.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
