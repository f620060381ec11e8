"""Observation / frame CSV I/O of ptmocap.calib: round trips and errors that name the place."""

from __future__ import annotations

import numpy as np
import pytest
from ptmocap.calib import (
    CalibrationFrameData,
    Observations,
    default_frame,
    read_frame,
    read_observations,
    write_frame,
    write_observations,
)
from ptmocap.calib.sweep import SweepPlan, read_plans, write_plans
from ptmocap.errors import FileFormatError

HEADER = "camera,pan_rad,tilt_rad,timestamp_ns,marker_id,X_mm,Y_mm,Z_mm,x_px,y_px\n"


def _obs(n: int = 5) -> Observations:
    rng = np.random.default_rng(1)
    ids = np.arange(n) % 3
    pts = np.array([[100.0 * i, -50.0 * i, 10.0 * i + 1] for i in ids])
    return Observations(["cam0"] * n, rng.uniform(-1, 1, n), rng.uniform(0, 1, n),
                        np.arange(n) * 1000, ids, pts, rng.uniform(0, 511, (n, 2)))


def test_observations_round_trip(tmp_path):
    obs = _obs()
    p = tmp_path / "obs.csv"
    write_observations(p, obs)
    back = read_observations(p)
    assert list(back.camera) == list(obs.camera)
    np.testing.assert_allclose(back.pan, obs.pan, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(back.marker_id, obs.marker_id)
    np.testing.assert_allclose(back.points, obs.points, atol=1e-4)
    np.testing.assert_allclose(back.pixels, obs.pixels, atol=1e-5)
    np.testing.assert_array_equal(back.timestamp_ns, obs.timestamp_ns)


def test_degrees_columns_are_accepted(tmp_path):
    p = tmp_path / "deg.csv"
    p.write_text("camera,pan_deg,tilt_deg,timestamp_ns,marker_id,X_mm,Y_mm,Z_mm,x_px,y_px\n"
                 "cam0,90,45,0,1,0,0,0,10,20\n")
    o = read_observations(p)
    assert o.pan[0] == pytest.approx(np.pi / 2)
    assert o.tilt[0] == pytest.approx(np.pi / 4)


@pytest.mark.parametrize("body,needle", [
    ("cam0,0.1,0.2,0,1,0,0,0,abc,3\n", "row 2: column x_px"),
    ("cam0,0.1,0.2,0,1.5,0,0,0,1,3\n", "row 2: column marker_id"),
    ("cam0,0.1,0.2,0,1,0,,0,1,3\n", "all given or all empty"),
    ("cam0,0.1\n", "row 2: 2 fields"),
    ("", "no observations"),
])
def test_observation_errors_name_row_and_column(tmp_path, body, needle):
    p = tmp_path / "bad.csv"
    p.write_text(HEADER + body)
    with pytest.raises(FileFormatError, match=needle):
        read_observations(p)


def test_missing_column_and_missing_file(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("camera,pan_rad\ncam0,1\n")
    with pytest.raises(FileFormatError, match="missing column"):
        read_observations(p)
    with pytest.raises(FileFormatError, match="no such file"):
        read_observations(tmp_path / "nope.csv")


def test_frame_from_rows_checks_consistency(tmp_path):
    p = tmp_path / "o.csv"
    p.write_text(HEADER + "cam0,0,0,0,1,10,20,30,1,1\ncam0,0,0,0,1,10,20,31,2,2\n")
    with pytest.raises(FileFormatError, match="row 2: marker id 1 .* but row 1"):
        read_observations(p).frame()


def test_unknown_marker_id_against_frame_file(tmp_path):
    obs = _obs()
    frame = CalibrationFrameData([0, 1], [[0, 0, 1], [100, -50, 11]])
    with pytest.raises(FileFormatError, match="marker id 2 is not in the calibration frame"):
        obs.frame(frame)


def test_rows_without_positions_use_the_frame_file(tmp_path):
    p = tmp_path / "o.csv"
    p.write_text(HEADER + "cam0,0,0,0,7,,,,1,1\n")
    obs = read_observations(p)
    with pytest.raises(FileFormatError, match="no X_mm Y_mm Z_mm"):
        obs.frame()
    f = obs.frame(CalibrationFrameData([7], [[1, 2, 3]]))
    np.testing.assert_array_equal(f.points, [[1, 2, 3]])


def test_frame_round_trip_and_duplicates(tmp_path):
    f = default_frame()
    assert len(f.marker_ids) == 48
    assert np.ptp(f.points[:, 2]) > 1000  # markers at many depths
    p = tmp_path / "frame.csv"
    write_frame(p, f)
    g = read_frame(p)
    np.testing.assert_allclose(g.points, f.points, atol=1e-4)
    p.write_text("marker_id,X_mm,Y_mm,Z_mm\n1,0,0,0\n1,1,1,1\n")
    with pytest.raises(FileFormatError, match=r"duplicate marker id\(s\) \[1\]"):
        read_frame(p)


def test_plan_round_trip(tmp_path):
    plans = [SweepPlan("cam0", np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([5, 6]))]
    write_plans(str(tmp_path / "s.csv"), plans)
    back = read_plans(str(tmp_path / "s.csv"))
    assert back[0].camera_id == "cam0"
    np.testing.assert_allclose(back[0].tilt, [0.3, 0.4])
