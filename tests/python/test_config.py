"""Studio configuration: the packaged default loads; every kind of error names its key path."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from ptmocap import ConfigError, load_studio_config, save_studio_config
from ptmocap.config import default_config_path


@pytest.fixture()
def raw():
    return yaml.safe_load(default_config_path().read_text())


def _load(tmp_path, data):
    p = tmp_path / "studio.yaml"
    p.write_text(yaml.safe_dump(data))
    return load_studio_config(p)


def test_default_has_six_ceiling_cameras_looking_at_the_floor():
    cfg = load_studio_config()
    assert len(cfg.cameras) == 6 and cfg.frame_rate_hz == 262.0
    for cam in cfg.nominal_cameras():
        assert cam.intrinsics.width == 512 and cam.intrinsics.height == 512
        fov = np.degrees(cam.intrinsics.horizontal_fov_rad())
        assert 40 <= fov <= 50
        assert abs(cam.center[2] - 3000.0) < 1e-6
        # At home each camera looks at the centre of the floor, 1 m up.
        px, valid, inside = cam.project(np.array([[0.0, 0.0, 1000.0]]))
        assert valid[0] and inside[0]
        np.testing.assert_allclose(px[0], [255.5, 255.5], atol=1e-6)


def test_true_cameras_differ_slightly_and_reproducibly():
    cfg = load_studio_config()
    a, b = cfg.true_cameras(), cfg.true_cameras()
    for nom, t1, t2 in zip(cfg.cameras, a, b):
        assert t1 == t2  # seeded
        d = np.subtract(t1.head.base.translation_mm, nom.head.base.translation_mm)
        assert 0 < np.abs(d).max() < 10  # millimetres
        assert 0 < abs(t1.head.tilt.alpha_deg - nom.head.tilt.alpha_deg) < 1  # tenths of a degree
        assert t1.intrinsics.k1 != 0 and nom.intrinsics.k1 == 0


def test_save_then_load_round_trip(tmp_path):
    cfg = load_studio_config()
    save_studio_config(cfg, tmp_path / "s.yaml")
    back = load_studio_config(tmp_path / "s.yaml")
    assert back.to_dict() == cfg.to_dict()
    for c1, c2 in zip(cfg.nominal_cameras(), back.nominal_cameras()):
        np.testing.assert_allclose(c1.head.to_params(), c2.head.to_params(), atol=1e-9)


@pytest.mark.parametrize(
    "mutate, key, message",
    [
        (lambda d: d["cameras"][2]["head"]["pan"].__setitem__("a_mm", "abc"),
         "cameras[2].head.pan.a_mm", "expected a number"),
        (lambda d: d["cameras"][0]["intrinsics"].__setitem__("alpha", -600.0),
         "cameras[0].intrinsics.alpha", "must be > 0"),
        (lambda d: d["cameras"][1]["head"].__setitem__("tilt_limits_deg", [80.0, -10.0]),
         "cameras[1].head.tilt_limits_deg", "reversed"),
        (lambda d: d["cameras"][3].__setitem__("lens", "50mm"), "cameras[3].lens", "unknown key"),
        (lambda d: d["cameras"][4]["head"].pop("mount"), "cameras[4].head.mount",
         "missing required key"),
        (lambda d: d["cameras"][5]["head"]["base"].__setitem__("translation_mm", [1, 2]),
         "cameras[5].head.base.translation_mm", "3 values"),
        (lambda d: d["cameras"][1].__setitem__("id", "cam0"), "cameras[1].id", "duplicate"),
        (lambda d: d["cameras"][0].__setitem__("home_deg", [0.0, 120.0]), "cameras[0].home_deg",
         "outside"),
        (lambda d: d["pipeline"].__setitem__("queue_depth", 2.5), "pipeline.queue_depth",
         "expected an integer"),
        (lambda d: d.__setitem__("cameras", []), "cameras", "at least one camera"),
        (lambda d: d["cameras"][0]["driver"].__setitem__("port", 70000), "cameras[0].driver.port",
         "1..65535"),
        (lambda d: d["outputs"].__setitem__("on_record_error", "ignore"),
         "outputs.on_record_error", "must be stop or continue"),
        # Found by tests/python/test_fuzz.py: each passed the loader and failed later in C++ or
        # numpy, or named no place.
        (lambda d: d["cameras"][0]["intrinsics"].__setitem__("width", 10**30),
         "cameras[0].intrinsics.width", "out of range (a 32-bit integer)"),
        (lambda d: d["simulation"]["truth"].__setitem__("seed", -1), "simulation.truth.seed",
         "must be in 0..2**64-1"),
        (lambda d: d.__setitem__("source", "elsewhere.yaml"), "source", "unknown key"),
        (lambda d: d.__setitem__("", 1), "['']", "unknown key"),
        (lambda d: d["pipeline"].__setitem__(3, 1), "pipeline[3]", "unknown key"),
    ],
)
def test_errors_name_the_key_path(tmp_path, raw, mutate, key, message):
    data = copy.deepcopy(raw)
    mutate(data)
    with pytest.raises(ConfigError) as e:
        _load(tmp_path, data)
    assert e.value.key_path == key
    assert message in str(e.value)
    assert str(e.value).startswith(str(tmp_path / "studio.yaml"))


def test_invalid_yaml_and_missing_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("cameras: [\n  - id: x\n  bad: : :\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_studio_config(p)
    with pytest.raises(ConfigError, match="no such file"):
        load_studio_config(tmp_path / "none.yaml")


def test_config_that_is_not_utf8_names_the_line(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"studio:\n  name: caf\xe9\n")
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert e.value.key_path == "line 2"
    assert str(e.value) == f"{p}: line 2: not UTF-8 text (byte 19)"


def test_a_loaded_config_converts_to_cameras_and_truth(tmp_path, raw):
    """What the loader accepts, the studio can use: the widest seeds and integers pass through
    to C++ and numpy."""
    data = copy.deepcopy(raw)
    data["simulation"]["seed"] = 2**64 - 1
    data["simulation"]["truth"]["seed"] = 2**64 - 1
    cfg = _load(tmp_path, data)
    assert len(cfg.nominal_cameras()) == 6
    assert len(cfg.true_cameras()) == 6
