"""The running studio's live skeleton stage (docs/skeleton.md, "Live in the studio"): the official
qtm-rt client receives the Skeleton component from the studio on its simulated default, with one
segment per bone and finite poses that agree with the part poses the studio recorded; the report
carries the stage's latency line and the joint-angle error against the simulator's truth."""

from __future__ import annotations

import asyncio
import re
import signal
import subprocess
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import qtm_rt
from conftest import REPO, studio_binary
from ptmocap import _core
from ptmocap.errors import ConfigError
from ptmocap.label import BodyModel
from ptmocap.studio_app import prepare
from ptmocap.studio_take import read_studio_take
from scipy.spatial.transform import Rotation


def test_qtm_rt_receives_the_studio_skeleton(tmp_path):
    d = tmp_path / "take"
    proc = subprocess.Popen([studio_binary(), "--quiet", "--seconds", "0", "--every-frame",
                             "--stream-port", "0", "--take-dir", str(d)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    port: list[int] = []
    err_lines: list[str] = []

    def read_stderr():  # drained all along: a full pipe would stall the studio
        for line in proc.stderr:
            err_lines.append(line)
            m = re.search(r"QTM RT stream on [\d.]+:(\d+)", line)
            if m and not port:
                port.append(int(m.group(1)))

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()

    async def main():
        deadline = time.monotonic() + 90  # a loaded 2-core machine sets up slowly
        while not port and time.monotonic() < deadline and proc.poll() is None:
            await asyncio.sleep(0.2)
        assert port, "the studio did not open its stream: " + "".join(err_lines)
        conn = None
        while conn is None and time.monotonic() < deadline:
            conn = await qtm_rt.connect("127.0.0.1", port=port[0], timeout=1)
            if conn is None:
                await asyncio.sleep(0.5)
        assert conn is not None, "no qtm-rt connection to the studio"
        try:
            xml = await conn.get_parameters(parameters=["skeleton"])
            packets = []
            await conn.stream_frames(components=["skeleton:global"], on_packet=packets.append)
            # Counts, not time: 200 frames, 100 of them past frame 400 (the walking take's first
            # 1.1 s has no pelvis markers, so no found root part to compare with).
            until = time.monotonic() + 90
            while time.monotonic() < until and (
                len(packets) < 201 or sum(p.framenumber >= 400 for p in packets) < 100
            ):
                await asyncio.sleep(0.1)
            await conn.stream_frames_stop()
        finally:
            conn.disconnect()
        return xml, packets

    try:
        xml, packets = asyncio.run(main())
    finally:
        proc.send_signal(signal.SIGINT)
        report, _ = proc.communicate(timeout=120)
        reader.join(timeout=10)
    assert proc.returncode == 0, "".join(err_lines)

    model = BodyModel.load(d / "body.yaml")
    sk = _core.build_skeleton(model.to_core())  # the tree: bones, root frame (no hinge in it)
    names = [b.name for b in sk.bones]
    segs = ET.fromstring(xml).findall(".//Skeleton/Segments//Segment")
    assert sorted(s.get("Name") for s in segs) == sorted(names)
    assert len(names) == len(model.part_names)  # every part of the default model is a bone

    st = read_studio_take(d)
    by_index = {f.frame_index: f for f in st.frames}
    root = sk.bones[0]
    finite = checked_root = 0
    assert len(packets) > 200
    for p in packets:
        _, skeletons = p.get_skeletons()
        assert len(skeletons) == 1
        assert [seg_id for seg_id, _, _ in skeletons[0]] == list(range(1, len(names) + 1))
        for _, pos, rot in skeletons[0]:
            xyz = np.array([pos.x, pos.y, pos.z])
            q = np.array([rot.x, rot.y, rot.z, rot.w])
            assert np.isfinite(xyz).all() == np.isfinite(q).all()  # a pose, or NaN throughout
            if not np.isfinite(xyz).all():
                continue
            finite += 1
            assert abs(np.linalg.norm(q) - 1) < 1e-5
            assert np.abs(xyz).max() < 10_000  # inside the studio, mm
        # The root segment of a frame whose root part the labeler found: that part's recorded pose
        # carried by the root's fixed segment frame.
        part = by_index[p.framenumber].parts[root.part]
        _, pos, rot = skeletons[0][0]
        if part["found"]:
            R = part["R"].reshape(3, 3)
            want_xyz = R @ np.asarray(root.joint_in_part) + part["t"]
            np.testing.assert_allclose([pos.x, pos.y, pos.z], want_xyz, atol=0.05)
            want = Rotation.from_matrix(R @ np.asarray(root.part_from_segment))
            got = Rotation.from_quat([rot.x, rot.y, rot.z, rot.w])
            assert (want.inv() * got).magnitude() < 1e-5
            checked_root += 1
    assert finite > 0.5 * len(packets) * len(names)
    assert checked_root > 20

    assert re.search(r"skeleton \(labeled->joint angles\)\s+[\d.]+ us", report), report
    row = r"^\s{4}(\w+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+) /\s+([\d.]+)\s+(\d+) \|"
    rows = re.findall(row, report, re.M)
    assert [r[0] for r in rows] == names, report
    assert all(int(r[5]) > 0 for r in rows)  # every joint compared with the truth


def test_skeleton_section_names_the_bad_key(tmp_path):
    with pytest.raises(ConfigError, match=r"skeleton\.hinges: no non-root bone 'nose'"):
        prepare(["--set", "skeleton.hinges=[nose]", "--seconds", "0", "--no-record"])
    with pytest.raises(ConfigError, match=r"skeleton\.root: no part 'nose'"):
        prepare(["--set", "skeleton.root=nose", "--seconds", "0", "--no-record"])
    run = ["--seconds", "0", "--no-record"]
    assert prepare(["--set", "skeleton.enabled=false", *run])["skeleton"] is None
    sk = prepare(run)["skeleton"]
    assert sorted(b.name for b in sk.bones if b.kind == "hinge") == ["lshank", "rshank"]
