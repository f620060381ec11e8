"""The viewer (rerun) and the snapshot (matplotlib), headless, on a real take and a live stream."""

from __future__ import annotations

import numpy as np
import pytest
from ptmocap import cli
from ptmocap.io import read_take
from rerun.chunk import RrdReader  # rerun-sdk is a dependency of the viewer: no skip

TAKE = "pyCGM_Movement_trial.c3d"


def _rows(path):
    chunks = RrdReader(str(path)).stream().to_chunks()
    rows: dict[str, int] = {}
    for c in chunks:
        rows[c.entity_path] = rows.get(c.entity_path, 0) + c.num_rows
    return chunks, rows


def _column(chunks, entity, column):
    """All values of `column` logged to `entity` (temporal rows), in frame order."""
    out = []
    for c in chunks:
        if c.entity_path != entity or c.is_static:
            continue
        rb = c.to_record_batch()
        if column not in rb.schema.names:
            continue
        frames = rb.column("frame").to_pylist()
        vals = rb.column(column).to_pylist()
        out.extend(zip(frames, vals))
    return [v for _, v in sorted(out, key=lambda fv: fv[0])]


def test_view_take_save_writes_a_nontrivial_recording(tmp_path, data_dir, capsys):
    out = tmp_path / "out.rrd"
    assert cli.main(["view", str(data_dir / TAKE), "--save", str(out)]) == 0
    assert "323 frames" in capsys.readouterr().out
    assert out.stat().st_size > 200_000
    chunks, rows = _rows(out)
    take = read_take(data_dir / TAKE)
    assert rows["/world/markers"] == take.num_frames
    assert rows["/world/links"] == take.num_frames
    for name in ("pelvis", "thorax", "l_foot"):
        assert rows[f"/world/parts/{name}"] == take.num_frames
    cams = sorted(e for e in rows if e.count("/") == 3 and e.startswith("/world/cameras/"))
    assert len(cams) == 6
    # The frusta move: each camera's orientation follows the subject through the take.
    rot = _column(chunks, cams[0], "Transform3D:mat3x3")
    assert len(rot) == take.num_frames
    first, last = np.array(rot[0]).ravel(), np.array(rot[-1]).ravel()
    assert np.abs(first - last).max() > 1e-3
    # Marker positions are the take's (moved into the studio frame), with the labels.
    from ptmocap.stream import physical_labels
    from ptmocap.view import studio_frame

    pos = _column(chunks, "/world/markers", "Points3D:positions")
    labels = _column(chunks, "/world/markers", "Points3D:labels")
    want = studio_frame(take)[10, [take.index(n) for n in physical_labels(take)]]
    np.testing.assert_allclose(
        np.array(pos[10], dtype=float), want[np.isfinite(want).all(axis=1)], atol=1e-3
    )
    assert labels[10][:3] == physical_labels(take)[:3]


def test_view_requires_exactly_one_source():
    with pytest.raises(SystemExit):
        cli.main(["view"])
    with pytest.raises(SystemExit):
        cli.main(["view", "x.c3d", "--connect", "127.0.0.1"])


def test_parse_host_port():
    from ptmocap.commands.view import parse_host_port

    assert parse_host_port("127.0.0.1") == ("127.0.0.1", 22223)
    assert parse_host_port("studio.lab:4000") == ("studio.lab", 4000)
    with pytest.raises(ValueError, match="bad port"):
        parse_host_port("host:http")
    with pytest.raises(ValueError, match="empty host"):
        parse_host_port(":22223")


def test_view_live_stream_with_moving_cameras(tmp_path, data_dir):
    from ptmocap.config import load_studio_config
    from ptmocap.stream import TakePublisher, make_server
    from ptmocap.view import view_stream

    take = read_take(data_dir / TAKE)
    server = make_server(command_port=0, discovery_port=-1)
    pub = TakePublisher(
        server, take, to_studio=True, cameras=load_studio_config().nominal_cameras()
    )
    pub.start()
    out = tmp_path / "live.rrd"
    try:
        logger = view_stream(
            "127.0.0.1", server.command_port, save=out, max_frames=120, duration_s=15
        )
    finally:
        pub.stop()
        server.stop()
    assert logger.frames_logged == 120
    assert logger.labels == pub.labels
    assert len(logger.links) == len(pub.links) > 10
    assert logger.body_names == [b.name for b in pub.bodies]
    chunks, rows = _rows(out)
    assert rows["/world/markers"] == 120
    cams = sorted(e for e in rows if e.count("/") == 3 and e.startswith("/world/cameras/"))
    assert len(cams) == 6
    rot = [np.array(r).ravel() for r in _column(chunks, cams[0], "Transform3D:mat3x3")]
    assert len(rot) == 120
    assert max(np.abs(r - rot[0]).max() for r in rot) > 1e-4  # frusta follow the pan-tilt heads


def test_snapshot_writes_a_png(tmp_path, data_dir, capsys):
    import matplotlib.image as mpimg

    out = tmp_path / "snap.png"
    assert (
        cli.main(
            ["snapshot", str(data_dir / TAKE), "--frame", "40", "--out", str(out), "--dpi", "60"]
        )
        == 0
    )
    img = mpimg.imread(out)
    assert img.shape[0] > 200 and img.shape[1] > 400
    assert img[..., :3].std() > 0.05  # not a blank canvas
    assert cli.main(["snapshot", str(data_dir / TAKE), "--frame", "9999", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "ptmocap snapshot: error: --frame: frame 9999 is not in" in err and "Traceback" not in err


def test_view_connect_cli_saves_a_live_recording(tmp_path, data_dir, capsys):
    from ptmocap.stream import TakePublisher, make_server

    server = make_server(command_port=0, discovery_port=-1)
    pub = TakePublisher(server, read_take(data_dir / TAKE)).start()
    out = tmp_path / "cli.rrd"
    try:
        rc = cli.main(
            [
                "view",
                "--connect",
                f"127.0.0.1:{server.command_port}",
                "--save",
                str(out),
                "--frames",
                "30",
            ]
        )
    finally:
        pub.stop()
        server.stop()
    assert rc == 0
    assert "30 frames of 127.0.0.1" in capsys.readouterr().out
    _, rows = _rows(out)
    assert rows["/world/markers"] == 30
