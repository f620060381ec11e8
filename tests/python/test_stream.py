"""The stream server against the real clients: qtm-rt (Qualisys' Python SDK) and motioncapture.

A recorded take (pyCGM Plug-in Gait trial, 39 physical markers + unnamed trajectories) is played
into the C++ server by :class:`ptmocap.stream.TakePublisher`, with rigid bodies from a Kabsch fit
of marker groups. What each client receives is compared with what was published, frame by frame.
"""

from __future__ import annotations

import asyncio
import socket
import struct
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

# The real clients are test dependencies (qtm-rt, motioncapture): a missing one is a failure,
# not a skip.
import qtm_rt
from ptmocap import _core
from ptmocap.io import read_take
from ptmocap.stream import TakePublisher, fit_bodies, make_server, physical_labels

TAKE = "pyCGM_Movement_trial.c3d"
TOL_MM = 2e-3  # float32 on the wire at ~2.5 m


@pytest.fixture(scope="module")
def take(data_dir):
    return read_take(data_dir / TAKE)


@pytest.fixture
def studio(take):
    """Server on QTM's default ports (so qtm_rt.connect('127.0.0.1') works), publishing the take."""
    server = make_server(command_port=22223, discovery_port=22226)
    pub = TakePublisher(server, take, rate_hz=120.0)
    pub.start()
    yield server, pub
    pub.stop()
    server.stop()


def run(coro, timeout=15):
    return asyncio.run(asyncio.wait_for(coro, timeout))


def check_3d(pub, packet, with_residual=False):
    k = pub.take_index(packet.framenumber)
    getter = packet.get_3d_markers_residual if with_residual else packet.get_3d_markers
    header, markers = getter()
    assert header.marker_count == len(pub.labels)
    got = np.array([[m.x, m.y, m.z] for m in markers])
    want = pub.frame_points(k)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got[~np.isnan(want)], want[~np.isnan(want)], atol=TOL_MM, rtol=1e-6)
    if with_residual:
        res = np.array([m.residual for m in markers])
        assert np.all(np.isnan(res) == np.isnan(want[:, 0]))
    return k


def check_6d(pub, packet):
    from scipy.spatial.transform import Rotation

    k = pub.take_index(packet.framenumber)
    _, bodies = packet.get_6d()
    assert len(bodies) == len(pub.bodies)
    for (pos, rot), track in zip(bodies, pub.bodies):
        want_p = track.positions[k]
        if np.isnan(want_p).any():
            assert np.isnan([pos.x, pos.y, pos.z]).all()
            continue
        np.testing.assert_allclose([pos.x, pos.y, pos.z], want_p, atol=TOL_MM)
        r = np.array(rot.matrix).reshape(3, 3, order="F")  # QTM sends the matrix column-major
        np.testing.assert_allclose(r, track.rotations[k], atol=1e-6)
    res = packet.get_6d_residual()
    if res is not None:
        for (_, _, r), track in zip(res[1], pub.bodies):
            want = track.residuals[k]
            assert (np.isnan(r.residual) and np.isnan(want)) or abs(r.residual - want) < 1e-4
    _, eulers = packet.get_6d_euler()
    for (_, e), track in zip(eulers, pub.bodies):
        if np.isnan(track.positions[k]).any():
            continue
        want = Rotation.from_matrix(track.rotations[k]).as_euler("XYZ", degrees=True)  # Rx Ry Rz
        np.testing.assert_allclose([e.a1, e.a2, e.a3], want, atol=1e-3)


def test_take_has_physical_markers_and_bodies(take):
    labels = physical_labels(take)
    assert {"LASI", "RASI", "LKNE", "RTOE", "C7"} <= set(labels)
    assert not any(n.startswith("*") or n.endswith("GRF") or n == "PELO" for n in labels)
    bodies = fit_bodies(take)
    assert {"pelvis", "thorax", "l_shank", "r_foot"} <= {b.name for b in bodies}
    pelvis = next(b for b in bodies if b.name == "pelvis")
    # The fit reproduces the markers: R p_body + t is where the markers are.
    k = 100
    idx = [take.index(n) for n in pelvis.labels]
    back = pelvis.points_in_body @ pelvis.rotations[k].T + pelvis.positions[k]
    assert np.sqrt(((back - take.points[k, idx]) ** 2).sum(axis=1).mean()) == pytest.approx(
        pelvis.residuals[k]
    )
    assert pelvis.residuals[k] < 15.0


def test_qtm_rt_connects_without_port_reads_parameters_and_streams_3d_6d_over_tcp(studio):
    server, pub = studio

    async def main():
        conn = await qtm_rt.connect("127.0.0.1")  # no port: QTM's little-endian default 22223
        assert conn is not None, "qtm_rt.connect('127.0.0.1') failed"
        assert (await conn.byte_order()) == b"Byte order is little endian"
        assert (await conn.get_state()) == qtm_rt.QRTEvent.EventConnected
        root = ET.fromstring(await conn.get_parameters(["general", "3d", "6d"]))
        assert root.tag == "QTM_Parameters_Ver_1.25"
        assert float(root.findtext("General/Frequency")) == pytest.approx(120)
        assert [e.text for e in root.findall("The_3D/Label/Name")] == pub.labels
        assert int(root.findtext("The_3D/Labels")) == len(pub.labels)
        bones = [(b.get("From"), b.get("To")) for b in root.findall("The_3D/Bones/Bone")]
        assert bones == pub.links and len(bones) > 10
        assert [e.text for e in root.findall("The_6D/Body/Name")] == [b.name for b in pub.bodies]
        pelvis = next(b for b in root.findall("The_6D/Body") if b.findtext("Name") == "pelvis")
        assert [p.get("Name") for p in pelvis.findall("Points/Point")] == pub.bodies[2].labels

        packets = []
        await conn.stream_frames(
            components=["3d", "3dres", "6d", "6dres", "6deuler", "3dnolabels"],
            on_packet=packets.append,
        )
        await asyncio.sleep(1.0)
        await conn.stream_frames_stop()
        await asyncio.sleep(0.1)
        n = len(packets)
        await asyncio.sleep(0.3)
        assert len(packets) == n, "frames kept coming after StreamFrames Stop"
        conn.disconnect()
        return packets

    packets = run(main())
    assert len(packets) >= 80  # 1 s at 120 Hz
    numbers = [p.framenumber for p in packets]
    assert numbers == list(range(numbers[0], numbers[0] + len(numbers))), "AllFrames skipped frames"
    for p in packets:
        k = check_3d(pub, p)
        check_3d(pub, p, with_residual=True)
        check_6d(pub, p)
        # Timestamps are the publisher's: serial / rate in microseconds.
        serial = p.framenumber - pub.take.first_frame
        assert p.timestamp == round(serial * 1e6 / 120.0)
        _, unl = p.get_3d_markers_no_label()
        assert len(unl) == int(np.isfinite(pub.take.points[k, pub._unl_idx]).all(axis=1).sum())
    assert server.stats()["command_errors"] == 0


def test_missing_markers_arrive_as_nan(data_dir):
    """walking2 has real gaps (835 of 1249 frames): they must reach the client as NaN."""
    take = read_take(data_dir / "opensim-core_walking2.c3d")
    server = make_server(command_port=0, discovery_port=-1)
    pub = TakePublisher(server, take)
    assert len(pub.bodies) >= 3
    pub.start()
    try:

        async def main():
            conn = await qtm_rt.connect("127.0.0.1", port=server.command_port)
            got = []
            await conn.stream_frames(components=["3d", "6d", "6deuler"], on_packet=got.append)
            await asyncio.sleep(1.5)
            await conn.stream_frames_stop()
            conn.disconnect()
            return got

        packets = run(main())
    finally:
        pub.stop()
        server.stop()
    nan_seen = 0
    for p in packets:
        k = check_3d(pub, p)
        check_6d(pub, p)
        nan_seen += int(np.isnan(pub.frame_points(k)[:, 0]).sum())
    assert len(packets) > 250
    assert nan_seen > 0


def test_qtm_rt_streams_over_udp(studio):
    server, pub = studio
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    udp.settimeout(2.0)
    port = udp.getsockname()[1]

    async def main():
        conn = await qtm_rt.connect("127.0.0.1")
        # qtm-rt has no UDP receiver; send QTM's command through its protocol object and parse the
        # datagrams with qtm-rt's own packet class.
        await conn._protocol.send_command(
            f"streamframes allframes udp:{port} 3d 6d 6deuler", callback=False
        )
        packets = []
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            data = await asyncio.get_running_loop().run_in_executor(None, udp.recv, 65536)
            size, kind = struct.unpack_from("<II", data, 0)
            assert size == len(data) and kind == 3
            packets.append(qtm_rt.QRTPacket(data[8:]))
        await conn.stream_frames_stop()
        conn.disconnect()
        return packets

    packets = run(main())
    udp.close()
    assert len(packets) >= 80
    for p in packets:
        check_3d(pub, p)
        check_6d(pub, p)
    assert any(c["udp"] for c in server.clients()) or server.stats()["frames_sent"] > 0


def test_qtm_rt_get_current_frame_events_and_errors(studio):
    server, pub = studio
    events = []

    async def main():
        conn = await qtm_rt.connect("127.0.0.1", on_event=events.append)
        p = await conn.get_current_frame(components=["3d", "6deuler"])
        check_3d(pub, p)
        with pytest.raises(qtm_rt.QRTCommandException, match="(?i)component 2d is not provided"):
            await conn.get_current_frame(components=["2d"])
        with pytest.raises(qtm_rt.QRTCommandException, match="read-only"):
            await conn.take_control("password")
        server.send_event(_core.StreamEvent.CAPTURE_STARTED)
        ev = await conn.await_event(qtm_rt.QRTEvent.EventCaptureStarted, timeout=2)
        assert ev == qtm_rt.QRTEvent.EventCaptureStarted
        assert (await conn.get_state()) == qtm_rt.QRTEvent.EventCaptureStarted
        server.send_event(_core.StreamEvent.CAPTURE_STOPPED)
        await conn.await_event(qtm_rt.QRTEvent.EventCaptureStopped, timeout=2)
        conn.disconnect()

    run(main())
    assert qtm_rt.QRTEvent.EventCaptureStarted in events


def test_qtm_rt_discovery_on_loopback(studio):
    from qtm_rt.discovery import QRTDiscoveryProtocol

    async def main():
        # qtm_rt.Discover() never closes its socket; drive qtm-rt's own discovery protocol
        # (request packet and response parser) the same way, then close the endpoint.
        found = []
        loop = asyncio.get_running_loop()
        transport, protocol = await loop.create_datagram_endpoint(
            lambda: QRTDiscoveryProtocol(receiver=found.append),
            local_addr=("127.0.0.1", 0),
            allow_broadcast=True,
        )
        try:
            protocol.send_discovery_packet()  # to 255.255.255.255:22226, as qtm_rt.Discover does
            await asyncio.sleep(0.3)
        finally:
            transport.close()
        return found

    found = run(main())
    assert len(found) == 1
    assert found[0].host == "127.0.0.1"
    assert found[0].port == 22222  # QTM's base port; the little-endian command port is base + 1
    assert b"ptmocap" in found[0].info


def test_several_qtm_rt_clients_at_once_get_the_same_frames(studio):
    server, pub = studio

    async def one(rate):
        conn = await qtm_rt.connect("127.0.0.1")
        got = []
        await conn.stream_frames(frames=rate, components=["3d"], on_packet=got.append)
        await asyncio.sleep(1.0)
        await conn.stream_frames_stop()
        conn.disconnect()
        return got

    async def main():
        return await asyncio.gather(
            one("allframes"), one("allframes"), one("frequencydivisor:4"), one("frequency:30")
        )

    a, b, c, d = run(main())
    common = {p.framenumber for p in a} & {p.framenumber for p in b}
    assert len(common) >= 80
    for p in c:
        check_3d(pub, p)
    assert 20 <= len(c) <= 36 and 20 <= len(d) <= 36  # 120 Hz / 4 and 30 Hz over ~1 s
    nums = [p.framenumber for p in c]
    assert all(y - x == 4 for x, y in zip(nums, nums[1:]))


def test_motioncapture_qualisys_backend_receives_rigid_bodies(studio):
    import motioncapture as mc_mod
    from scipy.spatial.transform import Rotation

    server, pub = studio
    mc = mc_mod.connect("qualisys", {"hostname": "127.0.0.1"})
    names = {b.name for b in pub.bodies}
    checked = 0
    for _ in range(20):
        mc.waitForNextFrame()
        bodies = mc.rigidBodies
        assert set(bodies) <= names and len(bodies) >= len(names) - 2
        # motioncapture drops the frame number; find the published take frame that matches.
        pelvis = bodies["pelvis"]
        track = next(b for b in pub.bodies if b.name == "pelvis")
        k = int(np.nanargmin(np.linalg.norm(track.positions / 1000.0 - pelvis.position, axis=1)))
        np.testing.assert_allclose(pelvis.position, track.positions[k] / 1000.0, atol=1e-5)
        for name, rb in bodies.items():
            t = next(b for b in pub.bodies if b.name == name)
            np.testing.assert_allclose(rb.position, t.positions[k] / 1000.0, atol=1e-5)
            q = Rotation.from_matrix(t.rotations[k]).as_quat()  # x y z w
            got = np.array([rb.rotation.x, rb.rotation.y, rb.rotation.z, rb.rotation.w])
            assert min(np.abs(got - q).max(), np.abs(got + q).max()) < 1e-4, name
            checked += 1
    assert checked > 100
    del mc


def _raw_client(port, rcvbuf=None):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(2.0)
    s.connect(("127.0.0.1", port))
    return s


def _command(text: str) -> bytes:
    body = text.encode() + b"\0"
    return struct.pack("<II", 8 + len(body), 1) + body


def test_fuzzed_command_channel_server_survives_and_serves_every_frame(take):
    """Random bytes, truncated packets, huge sizes, bad types, garbage commands and mid-packet
    disconnects on the command port while a take streams at the studio's 262 fps."""
    import random
    import threading

    # Queues far longer than any stall of this busy test process (so that the assertions below
    # cannot depend on the machine's load); the fuzz attacks do not need them short.
    server = make_server(command_port=0, discovery_port=-1, partial_packet_timeout_ms=500,
                         queue_frames=4096, ingress_frames=4096)
    port = server.command_port
    pub = TakePublisher(server, take, rate_hz=262.0)
    rng = random.Random(9)
    attacks = {"n": 0}
    stop = threading.Event()

    def fuzz():
        while not stop.is_set():
            time.sleep(
                0.001
            )  # the publisher here is Python: leave it the GIL (the studio's is C++)
            kind = rng.randrange(6)
            try:
                s = _raw_client(port)
                if kind == 0:  # random bytes
                    s.sendall(rng.randbytes(rng.randrange(1, 2000)))
                elif kind == 1:  # huge size
                    s.sendall(
                        struct.pack("<II", rng.choice([0xFFFFFFFF, 1 << 30, 65537 * 8]), 1)
                        + b"x" * 100
                    )
                elif kind == 2:  # truncated then disconnect mid-packet
                    s.sendall(struct.pack("<II", 400, 1) + b"StreamFrames AllFr")
                elif kind == 3:  # valid framing, garbage text / unknown packet types
                    junk = rng.randbytes(rng.randrange(1, 200)).replace(b"\0", b"x")
                    s.sendall(
                        struct.pack("<II", 8 + len(junk), rng.choice([1, 1, 3, 6, 77])) + junk
                    )
                elif kind == 4:  # size below the header
                    s.sendall(struct.pack("<II", rng.randrange(0, 8), 1))
                else:  # legal but abusive: stream everything, never read, vanish
                    s.sendall(_command("StreamFrames AllFrames 3D 3DRes 6D 6DEuler 3DNoLabels"))
                s.close()
                attacks["n"] += 1
            except OSError:
                pass

    async def main():
        conn = await qtm_rt.connect("127.0.0.1", port=port)
        got = []
        await conn.stream_frames(components=["3d", "6d"], on_packet=got.append)
        # Until enough has happened, counted, not timed: frames received and attacks made.
        while len(got) < 300 or attacks["n"] < 60:
            await asyncio.sleep(0.05)
        await conn.stream_frames_stop()
        # A fresh client still gets a proper session afterwards.
        late = await qtm_rt.connect("127.0.0.1", port=port)
        root = ET.fromstring(await late.get_parameters(["3d"]))
        late.disconnect()
        conn.disconnect()
        return got, root

    pub.start()
    fuzzer = threading.Thread(target=fuzz, daemon=True)
    fuzzer.start()
    try:
        packets, root = run(main(), timeout=120)  # a bound on a hang only
    finally:
        stop.set()
        fuzzer.join(timeout=5)
        pub.stop()
    stats = server.stats()
    server.stop()
    assert attacks["n"] > 50
    assert stats["clients_dropped"] > 10  # the garbage senders were dropped...
    assert [e.text for e in root.findall("The_3D/Label/Name")] == pub.labels
    # ...while the well-behaved client got every frame in order (the publisher's rate under load
    # is the benchmark's business, not this test's).
    numbers = [p.framenumber for p in packets]
    assert len(numbers) >= 300
    assert numbers == list(range(numbers[0], numbers[0] + len(numbers)))
    for p in packets[::50]:
        check_3d(pub, p)
    assert stats["ingress_dropped"] == 0


def test_slow_client_is_dropped_oldest_first_and_never_slows_the_others(take):
    # 256 queued frames: the slow client (4 kB receive buffer, ~5 kB frames) overflows them
    # within the 600 frames below; the reading one would have to stall for seconds to.
    server = make_server(command_port=0, discovery_port=-1, queue_frames=256)
    pub = TakePublisher(server, take, rate_hz=262.0)
    slow = _raw_client(server.command_port, rcvbuf=4096)
    slow.sendall(_command("StreamFrames AllFrames 3D 3DRes 6D 6DRes 6DEuler 3DNoLabels"))
    pub.start()

    async def main():
        conn = await qtm_rt.connect("127.0.0.1", port=server.command_port)
        got = []
        await conn.stream_frames(components=["3d"], on_packet=got.append)
        while len(got) < 600:  # counted, not timed
            await asyncio.sleep(0.05)
        clients = server.clients()
        await conn.stream_frames_stop()
        conn.disconnect()
        return got, clients

    try:
        packets, clients = run(main(), timeout=120)  # a bound on a hang only
    finally:
        pub.stop()
        slow.close()
        server.stop()
    numbers = [p.framenumber for p in packets]
    assert numbers == list(range(numbers[0], numbers[0] + len(numbers)))
    assert len(numbers) >= 600
    slow_stats = clients[0]
    assert slow_stats["streaming"] and slow_stats["frames_dropped"] > 0
    assert clients[1]["frames_dropped"] == 0
