"""The official qtm-rt client against the studio running its simulated default: parameters,
3D and 6D frames over TCP and UDP, and what it receives equals what the studio recorded."""

from __future__ import annotations

import asyncio
import signal
import socket
import struct
import subprocess
import time
import xml.etree.ElementTree as ET

import numpy as np
import qtm_rt
from conftest import REPO, studio_binary
from ptmocap.label import BodyModel
from ptmocap.studio_take import read_studio_take


def test_qtm_rt_client_streams_the_studio(tmp_path):
    d = tmp_path / "take"
    proc = subprocess.Popen([studio_binary(), "--quiet", "--seconds", "0", "--every-frame",
                             "--take-dir", str(d)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=REPO)
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    # Generous: a loaded machine may stall the studio for seconds (the suite's CI shares 2 cores).
    udp.settimeout(15.0)

    async def main():
        conn = None
        deadline = time.monotonic() + 90
        while conn is None and time.monotonic() < deadline:
            conn = await qtm_rt.connect("127.0.0.1", timeout=1)  # QTM's default port, as QTM
            if conn is None:
                await asyncio.sleep(0.5)
        assert conn is not None, "the studio's stream did not come up"
        root = ET.fromstring(await conn.get_parameters(["general", "3d", "6d"]))
        labels = [e.text for e in root.findall("The_3D/Label/Name")]
        bodies = [e.text for e in root.findall("The_6D/Body/Name")]
        try:
            # Counts, not time: a loaded machine makes the studio slower, not the packets fewer.
            tcp = []
            await conn.stream_frames(components=["3d", "6d"], on_packet=tcp.append)
            until = time.monotonic() + 60
            while len(tcp) < 101 and time.monotonic() < until:
                await asyncio.sleep(0.1)
            await conn.stream_frames_stop()
            await asyncio.sleep(0.2)
            await conn._protocol.send_command(
                f"streamframes allframes udp:{udp.getsockname()[1]} 3d 6d", callback=False)
            datagrams = []
            while len(datagrams) < 51:
                data = await asyncio.get_running_loop().run_in_executor(None, udp.recv, 65536)
                size, kind = struct.unpack_from("<II", data, 0)
                assert size == len(data) and kind == 3
                datagrams.append(qtm_rt.QRTPacket(data[8:]))
            await conn.stream_frames_stop()
        finally:
            conn.disconnect()
        return labels, bodies, tcp, datagrams

    try:
        labels, bodies, tcp, datagrams = asyncio.run(main())
    finally:
        udp.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    assert proc.returncode == 0
    model = BodyModel.load(d / "body.yaml")
    assert labels == model.marker_names
    assert bodies == model.part_names
    assert len(tcp) > 100 and len(datagrams) > 50
    st = read_studio_take(d)
    by_index = {f.frame_index: f for f in st.frames}
    compared = 0
    for packet in tcp + datagrams:
        frame = by_index[packet.framenumber]  # the studio's own frame numbers
        _, markers = packet.get_3d_markers()
        got = np.array([[m.x, m.y, m.z] for m in markers])
        want = np.full((len(labels), 3), np.nan)
        lab = frame.points["label"]
        ok = lab >= 0
        want[lab[ok]] = np.stack([frame.points["x"], frame.points["y"], frame.points["z"]], 1)[ok]
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
        np.testing.assert_allclose(got[~np.isnan(got)], want[~np.isnan(want)], atol=2e-3)
        _, poses = packet.get_6d()
        assert len(poses) == len(bodies)
        for (pos, _rot), part in zip(poses, frame.parts):
            if part["found"]:
                np.testing.assert_allclose([pos.x, pos.y, pos.z], part["t"], atol=2e-3)
            else:
                assert np.isnan(pos.x)
        compared += 1
    assert compared == len(tcp) + len(datagrams)
