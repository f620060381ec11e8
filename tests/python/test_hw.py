"""ptmocap.hw: register maps from YAML (strict, key-path errors), driver options, and head links
against the simulated drivers (real Modbus TCP servers on loopback, free ports)."""

from __future__ import annotations

import copy
import math
import time

import numpy as np
import pytest
import yaml
from ptmocap import _core, hw
from ptmocap.config import load_studio_config
from ptmocap.errors import ConfigError


def _default_dict() -> dict:
    return yaml.safe_load(hw.default_register_map_path().read_text())["register_maps"]["default"]


def test_packaged_map_matches_the_cpp_default():
    m = hw.register_map_from_dict(_default_dict())
    d = _core.RegisterMap.default()
    for name in (
        "target_position",
        "target_velocity",
        "actual_position",
        "actual_velocity",
        "status",
        "alarm",
        "control",
        "timestamp",
        "latch_control",
        "latch_status",
        "latch_position",
        "latch_count",
    ):
        a, b = getattr(m, name), getattr(d, name)
        assert (a.address, a.num_words, a.is_signed, a.word_order, a.table) == (
            b.address,
            b.num_words,
            b.is_signed,
            b.word_order,
            b.table,
        ), name
        if name not in ("target_velocity", "actual_velocity"):  # default YAML: 0.01 deg/s
            assert a.scale == pytest.approx(b.scale), name
    assert m.actual_velocity.scale == pytest.approx(math.radians(0.01))
    assert (m.control_enable, m.control_disable, m.control_home) == (1, 0, 2)
    assert m.min_position_rad == pytest.approx(math.radians(-189))


@pytest.mark.parametrize(
    "edit, key_path, words",
    [
        (
            lambda d: d["actual_position"].update(address="x"),
            "register_maps.default.actual_position.address",
            "integer",
        ),
        (
            lambda d: d["actual_position"].pop("address"),
            "register_maps.default.actual_position.address",
            "required",
        ),
        (
            lambda d: d["actual_position"].update(type="int24"),
            "register_maps.default.actual_position.type",
            "int16",
        ),
        (
            lambda d: d["actual_position"].update(word_order="middle"),
            "register_maps.default.actual_position.word_order",
            "high_first",
        ),
        (
            lambda d: d["actual_position"].update(deg_per_count=0.1),
            "register_maps.default.actual_position",
            "exactly one",
        ),
        (
            lambda d: d["actual_position"].update(counts_per_rev=-5),
            "register_maps.default.actual_position.counts_per_rev",
            "> 0",
        ),
        (
            lambda d: d["actual_position"].update(colour="red"),
            "register_maps.default.actual_position.colour",
            "unknown key",
        ),
        (lambda d: d.pop("target_position"), "register_maps.default.target_position", "required"),
        (
            lambda d: d["status_bits"].update(homed=16),
            "register_maps.default.status_bits.homed",
            "0..15",
        ),
        (
            lambda d: d.update(position_range_deg=[10, -10]),
            "register_maps.default.position_range_deg",
            "min < max",
        ),
        (
            lambda d: d["actual_velocity"].update(address=9),
            "register_maps.default.actual_velocity.address",
            "overlaps",
        ),
        (lambda d: d["control"].update(table="input"), "register_maps.default", "holding"),
        (
            lambda d: d["timestamp"].pop("ns_per_count"),
            "register_maps.default.timestamp.ns_per_count",
            "required",
        ),
    ],
)
def test_bad_maps_name_the_key(edit, key_path, words):
    d = copy.deepcopy(_default_dict())
    edit(d)
    with pytest.raises(ConfigError) as e:
        hw.register_map_from_dict(d, "register_maps.default", "studio.yaml")
    assert e.value.key_path == key_path, str(e.value)
    assert words in str(e.value)


def test_studio_maps_override_and_missing_names_are_reported():
    cfg = load_studio_config()
    custom = copy.deepcopy(_default_dict())
    custom["actual_position"]["counts_per_rev"] = 10000
    cfg.register_maps = {"coarse": custom}
    m = hw.load_register_map(cfg, "coarse")
    assert m.actual_position.scale == pytest.approx(2 * math.pi / 10000)
    # 'default' still falls back to the packaged map.
    assert hw.load_register_map(cfg, "default").actual_position.scale == pytest.approx(
        2 * math.pi / 131072
    )
    with pytest.raises(ConfigError, match="no register map 'nope'.*coarse") as e:
        hw.load_register_map(cfg, "nope", "cameras[1].driver.register_map")
    assert e.value.key_path == "cameras[1].driver.register_map"


def test_driver_options_from_config():
    cfg = load_studio_config()
    cam = cfg.cameras[2]
    o = hw.driver_options(cam)
    assert (o.protocol, o.host, o.port) == (_core.ModbusProtocol.TCP, "127.0.0.1", 5022)
    assert (o.pan_unit, o.tilt_unit, o.name) == (1, 2, "cam2")
    cam.driver.protocol = "rtu"
    cam.driver.serial_device = "/dev/ttyUSB3"
    cam.driver.parity = "E"
    o = hw.driver_options(cam)
    assert o.protocol == _core.ModbusProtocol.RTU
    assert o.endpoint() == "rtu /dev/ttyUSB3 115200 8E1"
    cam.driver.serial_device = ""
    with pytest.raises(ConfigError, match="serial_device") as e:
        hw.driver_options(cam, index=2)
    assert e.value.key_path == "cameras[2].driver"


def test_cross_field_errors_name_the_yaml_key():
    d = copy.deepcopy(_default_dict())
    d["control_values"]["home"] = 70000  # does not fit the uint16 control word
    with pytest.raises(ConfigError) as e:
        hw.register_map_from_dict(d)
    assert e.value.key_path == "register_maps.default.control_values.home", str(e.value)


def _poll_until(links, want, timeout_s=10.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        states = [link.poll(_core.steady_now_ns()) for link in links]
        if all(s == want for s in states):
            return True
        time.sleep(0.001)
    return False


def test_head_links_to_the_simulated_drivers_track_commands_and_survive_faults():
    cfg = load_studio_config()
    cfg.cameras = cfg.cameras[:2]
    # cam0 stays healthy: a timeout no loaded machine reaches. cam1 is faulted: short enough for
    # the silent driver's attempts to fit the test.
    cfg.cameras[0].driver.response_timeout_ms = 2000.0
    cfg.cameras[1].driver.response_timeout_ms = 100.0
    lines: list[str] = []
    with hw.SimDrivers(cfg) as sims:
        assert all(sims.port(c.id) >= 15020 for c in cfg.cameras)
        links = hw.open_head_links(
            cfg, sims, log=lines.append, backoff_initial_ms=5.0, backoff_max_ms=40.0
        )
        assert _poll_until(links, _core.HeadState.OK)
        s = links[0].latest_sample()
        assert s.tilt_rad == pytest.approx(cfg.cameras[0].home[1], abs=1e-4)
        links[0].command(0.3, 0.7)
        end = time.monotonic() + 10
        while time.monotonic() < end:
            links[0].poll(_core.steady_now_ns())
            s = links[0].latest_sample()
            if s and abs(s.pan_rad - 0.3) < 1e-3 and abs(s.tilt_rad - 0.7) < 1e-3:
                break
        assert abs(s.pan_rad - 0.3) < 1e-3

        server = sims.servers["cam1"]
        for fault in (
            _core.ServerFault.SILENT,
            _core.ServerFault.EXCEPTION,
            _core.ServerFault.DISCONNECT,
            _core.ServerFault.OUT_OF_RANGE,
        ):
            lines.clear()
            server.fault = fault
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                for link in links:
                    link.poll(_core.steady_now_ns())
                time.sleep(0.001)
            assert links[1].state in (_core.HeadState.UNKNOWN, _core.HeadState.RECONNECTING), fault
            assert links[1].latest_sample() is None
            assert links[0].state == _core.HeadState.OK  # the other camera keeps running
            assert len(lines) == 1 and "cam1" in lines[0] and "pose unknown" in lines[0], lines
            server.fault = _core.ServerFault.NONE
            assert _poll_until(links, _core.HeadState.OK), links[1].last_error
            assert len(lines) == 2 and "known again" in lines[1]
        statuses = hw.shutdown_all(links)
        assert all(s.ok for s in statuses)
        for cid in ("cam0", "cam1"):
            srv = sims.servers[cid]
            assert not srv.enabled(_core.Axis.PAN) and not srv.enabled(_core.Axis.TILT)
        assert links[0].state == _core.HeadState.SHUTDOWN


def test_interpolation_binding_flags():
    samples = []
    for i in range(5):
        s = _core.HeadSample()
        s.timestamp_ns = i * 1_000_000
        s.pan_rad = 0.001 * i
        s.tilt_rad = -0.002 * i
        samples.append(s)
    a = _core.interpolate_head_angles(samples, 2_500_000)
    assert a.flag == _core.InterpolationFlag.OK and a.usable
    assert a.pan_rad == pytest.approx(0.0025)
    assert a.tilt_rad == pytest.approx(-0.005)
    o = _core.InterpolationOptions()
    o.max_extrapolation_ns = 1_000_000
    assert (
        _core.interpolate_head_angles(samples, 4_500_000, o).flag
        == _core.InterpolationFlag.EXTRAPOLATED
    )
    far = _core.interpolate_head_angles(samples, 9_000_000, o)
    assert far.flag == _core.InterpolationFlag.OUT_OF_RANGE and not far.usable
    assert np.isnan(far.pan_rad)


def test_head_poller_samples_from_its_own_thread():
    cfg = load_studio_config()
    cfg.cameras = cfg.cameras[:2]
    for cam in cfg.cameras:  # no timeout on a loaded test machine
        cam.driver.response_timeout_ms = 1000.0
    with hw.SimDrivers(cfg) as sims:
        links = hw.open_head_links(cfg, sims, log=lambda line: None)
        poller = _core.HeadPoller(links, 500.0)
        poller.start()
        time.sleep(0.3)
        poller.stop()
        assert not poller.running
        assert poller.num_links == 2
        assert poller.num_cycles == min(poller.link_cycles(i) for i in range(2))
        assert poller.num_cycles > 0
        # One thread per link: each link's history holds exactly its own cycles' samples.
        assert all(len(link.history()) == poller.link_cycles(i) for i, link in enumerate(links))
        assert all(link.state == _core.HeadState.OK for link in links)
        hw.shutdown_all(links)


def _poll_until_drive(link, want, timeout_s=10.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        link.poll(_core.steady_now_ns())
        if link.drive == want:
            return True
        time.sleep(0.001)
    return False


def test_drive_faults_read_back_through_the_binding():
    cfg = load_studio_config()
    cfg.cameras = cfg.cameras[:1]
    cam = cfg.cameras[0]
    cam.driver.response_timeout_ms = 1000.0
    lines: list[str] = []
    with hw.SimDrivers(cfg) as sims:
        server = sims.servers[cam.id]
        (link,) = hw.open_head_links(cfg, sims, log=lines.append, backoff_max_ms=40.0)
        assert link.drive == _core.DriveState.OK and hw.drive_status(link) == "ok"
        assert _poll_until([link], _core.HeadState.OK, 10.0), link.last_error

        # An alarm: shown with its code, the pose stays known, the link does not clear it.
        server.set_alarm(_core.Axis.TILT, 0x31)
        assert server.alarm_code(_core.Axis.TILT) == 0x31
        assert _poll_until_drive(link, _core.DriveState.ALARM)
        assert link.drive_detail == "tilt alarm 0x0031"
        assert hw.drive_status(link) == "alarm: tilt alarm 0x0031"
        assert link.state == _core.HeadState.OK and link.latest_sample() is not None
        assert link.num_drive_faults == 1
        server.clear_alarm(_core.Axis.TILT)
        assert _poll_until_drive(link, _core.DriveState.DISABLED)
        assert link.drive_detail == "tilt servo off"
        assert not server.enabled(_core.Axis.TILT)
        link.request_enable()
        assert _poll_until_drive(link, _core.DriveState.OK)
        assert server.enabled(_core.Axis.TILT)

        # A second Modbus client writes control = disable.
        register_map = hw.load_register_map(cfg, cam.driver.register_map)
        other = _core.DriverClient(hw.driver_options(cam, server.port), register_map)
        assert other.connect().ok
        assert other.set_enabled(_core.Axis.PAN, False).ok
        other.close()
        assert _poll_until_drive(link, _core.DriveState.DISABLED)
        assert hw.drive_status(link) == "disabled: pan servo off"
        assert link.num_drive_faults == 2
        link.request_enable()
        assert _poll_until_drive(link, _core.DriveState.OK)

        # A reset: the connection drops, the link reconnects and enables the driver again.
        faults = link.num_faults
        server.reset(20.0)
        assert server.num_resets == 1
        end = time.monotonic() + 10
        while time.monotonic() < end:
            link.poll(_core.steady_now_ns())
            if (
                link.num_faults == faults + 1
                and link.state == _core.HeadState.OK
                and server.enabled(_core.Axis.PAN)
                and server.enabled(_core.Axis.TILT)
            ):
                break
            time.sleep(0.001)
        assert link.state == _core.HeadState.OK and server.enabled(_core.Axis.PAN)
        assert link.drive == _core.DriveState.OK and link.num_drive_faults == 2

        # A stuck axis does not follow its target.
        server.set_stuck(_core.Axis.PAN, True)
        assert server.stuck(_core.Axis.PAN)
        s = link.latest_sample()
        link.command(s.pan_rad + 0.5, s.tilt_rad)
        assert _poll_until_drive(link, _core.DriveState.NOT_FOLLOWING)
        assert link.drive_detail.startswith("pan not following: ")
        assert "rad off target for" in link.drive_detail
        server.set_stuck(_core.Axis.PAN, False)
        assert _poll_until_drive(link, _core.DriveState.OK)
        assert link.num_drive_faults == 3
        assert sum("drive ok again" in line for line in lines) == 3, lines
        hw.shutdown_all([link])


def test_drive_options_are_checked():
    cam = load_studio_config().cameras[0]
    with pytest.raises(ValueError, match="not_following_ms"):
        hw.head_link_options(cam, not_following_ms=-1.0)
    with pytest.raises(ValueError, match="max_following_error_rad"):
        hw.head_link_options(cam, max_following_error_rad=0.0)
    assert _core.drive_state_name(_core.DriveState.NOT_FOLLOWING) == "not-following"


def _fields(m) -> dict:
    out = {"profile": m.profile}
    for name in ("target_position", "target_velocity", "actual_position", "actual_velocity",
                 "status", "alarm", "control", "timestamp", "mode", "trigger"):
        f = getattr(m, name)
        out[name] = (f.address, f.num_words, f.is_signed, f.word_order, f.table,
                     round(f.scale, 12), f.offset)
    for name in ("control_enable", "control_disable", "control_home", "control_reset",
                 "status_enabled_bit", "status_homed_bit", "status_moving_bit",
                 "status_alarm_bit"):
        out[name] = getattr(m, name)
    out["range"] = (round(m.min_position_rad, 12), round(m.max_position_rad, 12))
    return out


@pytest.mark.parametrize("name", ["oriental_az", "cia402_lexium32"])
def test_packaged_real_driver_maps_match_the_cpp_ones(name):
    packaged = yaml.safe_load(hw.default_register_map_path().read_text())["register_maps"]
    m = hw.register_map_from_dict(packaged[name], f"register_maps.{name}")
    assert _fields(m) == _fields(getattr(_core.RegisterMap, name)())
    # A studio YAML names them without defining them.
    cfg = load_studio_config()
    assert _fields(hw.load_register_map(cfg, name)) == _fields(m)


def test_bad_profile_is_named():
    d = _default_dict()
    d["profile"] = "canopen"
    with pytest.raises(ConfigError) as e:
        hw.register_map_from_dict(d, "register_maps.default", "studio.yaml")
    assert e.value.key_path == "register_maps.default.profile"
    d["profile"] = "cia402"  # the default map has no `mode`: CiA 402 needs modes of operation
    with pytest.raises(ConfigError, match="mode"):
        hw.register_map_from_dict(d)


@pytest.mark.parametrize("source", ["sim", "v4l2"])
def test_the_yaml_register_map_reaches_the_studio_on_every_source(tmp_path, source):
    from ptmocap.config import save_studio_config
    from ptmocap.studio_app import prepare

    cfg = load_studio_config()
    names = ["cia402_lexium32" if i % 2 else "oriental_az" for i in range(len(cfg.cameras))]
    for c, n in zip(cfg.cameras, names):
        c.driver.register_map = n
    p = tmp_path / "studio.yaml"
    save_studio_config(cfg, p)
    argv = ["--config", str(p), "--source", source, "--no-stream", "--no-record"]
    if source == "v4l2":
        argv += ["--devices", *[f"/dev/video{i}" for i in range(len(cfg.cameras))]]
    out = prepare(argv)
    got = [m.profile for m in out["register_maps"]]
    want = [_core.DriveProfile.CIA402 if n == "cia402_lexium32" else _core.DriveProfile.ORIENTAL_AZ
            for n in names]
    assert got == want
    assert out["register_maps"][0].actual_position.address == 0x00CC
    assert out["register_maps"][1].control.address == 6914
    # A name no map has is a one-line error naming the camera's key.
    cfg.cameras[2].driver.register_map = "lexium"
    save_studio_config(cfg, p)
    with pytest.raises(ConfigError) as e:
        prepare(argv)
    assert e.value.key_path == "cameras[2].driver.register_map"


def test_a_latch_is_configured_from_yaml_and_checked():
    packaged = yaml.safe_load(hw.default_register_map_path().read_text())["register_maps"]
    d = copy.deepcopy(packaged["cia402_lexium32"])
    d["latch_control"] = {"address": 8000, "type": "uint16"}
    d["latch_status"] = {"address": 8002, "type": "uint16"}
    d["latch_position"] = {"address": 8004, "type": "int32", "counts_per_rev": 16384}
    m = hw.register_map_from_dict(d, "register_maps.lexium_tp")
    assert (m.latch_control.address, m.latch_status.address, m.latch_position.address) == (
        8000, 8002, 8004)
    assert m.latch_position.scale == pytest.approx(2 * math.pi / 16384)
    del d["latch_status"]
    with pytest.raises(ConfigError, match="latch"):
        hw.register_map_from_dict(d, "register_maps.lexium_tp")
    # The AZ has no latch; an edge counter needs the latch.
    d = copy.deepcopy(packaged["oriental_az"])
    d["latch_control"] = {"address": 20, "type": "uint16"}
    d["latch_status"] = {"address": 21, "type": "uint16"}
    d["latch_position"] = {"address": 22, "type": "int32", "counts_per_rev": 1000}
    with pytest.raises(ConfigError, match="cia402"):
        hw.register_map_from_dict(d, "register_maps.az_tp")
    d = _default_dict()
    for k in ("latch_control", "latch_status", "latch_position"):
        del d[k]
    with pytest.raises(ConfigError, match="latch_count"):
        hw.register_map_from_dict(d)


def test_the_latch_reads_through_the_binding():
    # The default map's latch with its edge counter (the studio's default heads use it): armed in
    # continuous mode, nothing stored until the input's edge; a map without a latch answers with
    # a status naming that.
    cfg = load_studio_config()
    cfg.cameras = cfg.cameras[:1]
    cam = cfg.cameras[0]
    m = hw.load_register_map(cfg, cam.driver.register_map)
    assert (m.latch_control.address, m.latch_status.address, m.latch_position.address,
            m.latch_count.address) == (14, 15, 16, 18)
    with hw.SimDrivers(cfg) as sims:
        server = sims.servers[cam.id]
        client = _core.DriverClient(hw.driver_options(cam, server.port), m)
        assert client.connect().ok
        assert client.arm_latch(_core.Axis.PAN, continuous=True).ok
        status, reading = client.read_latch(_core.Axis.PAN)
        assert status.ok, status.message
        assert isinstance(reading, _core.LatchReading)
        assert not reading.stored and reading.has_count and reading.count == 0
        client.close()
        d = _default_dict()
        for k in ("latch_control", "latch_status", "latch_position", "latch_count"):
            del d[k]
        plain = _core.DriverClient(hw.driver_options(cam, server.port),
                                   hw.register_map_from_dict(d))
        assert plain.connect().ok
        assert "no position latch" in plain.arm_latch(_core.Axis.PAN).message
        plain.close()


@pytest.mark.parametrize("make, field, bad", [
    (_core.DriverOptions, "port", 0),
    (_core.RegisterMap.default, "target_position", _core.RegisterField()),
    (_core.HeadLinkOptions, "history_size", 1),
])
def test_hw_options_check_as_every_bound_struct(make, field, bad):
    """check() is the bindings' one convention: None when valid, else ValueError naming it."""
    o = make()
    assert o.check() is None
    setattr(o, field, bad)
    with pytest.raises(ValueError, match=field):
        o.check()
