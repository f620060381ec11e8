"""The studio YAML's stage sections (extract, reconstruct, label, stream): the C++ options structs
bound once with BindOptions (cpp/bindings/options.h), loaded from the file, overridden by the
command line, printed by `ptmocap config show`, and honoured by the studio binary."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import REPO, studio_binary
from ptmocap import _core
from ptmocap.commands.config import format_config
from ptmocap.config import (
    BOUND_SECTIONS,
    BOUND_SUBSECTIONS,
    default_config_path,
    load_studio_config,
)
from ptmocap.errors import ConfigError

STRUCTS = {
    "extract": _core.ExtractOptions,
    "reconstruct": _core.ReconstructOptions,
    "label": _core.LabelerOptions,
    "stream": _core.StreamServerOptions,
    "tracking": _core.TrackingOptions,
}


def _studio_yaml(tmp_path: Path, **sections) -> Path:
    """The packaged studio with these sections replaced."""
    data = yaml.safe_load(default_config_path().read_text())
    data.update(sections)
    p = tmp_path / "studio.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


# --- the binding helper itself, on every bound struct -------------------------------------------


@pytest.mark.parametrize(
    "cls",
    [
        *STRUCTS.values(),
        _core.MotorAxisOptions,
        _core.SimStudioOptions,
        _core.RenderOptions,
        _core.FixedGhost,
    ],
)
def test_every_struct_round_trips_and_documents_every_field(cls):
    o = cls()
    d = o.todict()
    assert cls.from_dict(d) == o
    assert list(cls.fields()) == list(d)  # one docstring per field, in the same order
    assert all(doc.strip() for doc in cls.fields().values())
    o.check()  # the defaults are valid (None, no exception)


def test_from_dict_errors_name_the_key_path():
    with pytest.raises(
        ValueError,
        match=r"^extract\.bogus: unknown key of ExtractOptions \(known keys: "
        r"threshold_mode, ",
    ):
        _core.ExtractOptions.from_dict({"bogus": 1}, "extract")
    with pytest.raises(
        ValueError, match=r"^extract\.threshold_dn: expected an integer, got 'abc'$"
    ):
        _core.ExtractOptions.from_dict({"threshold_dn": "abc"}, "extract")
    with pytest.raises(
        ValueError, match=r"^extract\.threshold_mode: expected one of fixed, adaptive"
    ):
        _core.ExtractOptions.from_dict({"threshold_mode": "otsu"}, "extract")
    with pytest.raises(ValueError, match=r"^label\.continuity: expected true or false, got 1$"):
        _core.LabelerOptions.from_dict({"continuity": 1}, "label")
    with pytest.raises(ValueError, match=r"^reconstruct\.gate_mm: expected a finite number"):
        _core.ReconstructOptions.from_dict({"gate_mm": float("nan")}, "reconstruct")
    with pytest.raises(ValueError, match=r"^label\.min_found: must be >= 3, got 2$"):  # check()
        _core.LabelerOptions.from_dict({"min_found": 2}, "label")
    with pytest.raises(ValueError, match=r"^sim\.fixed_ghosts\[1\]\.u: expected a number"):
        _core.SimStudioOptions.from_dict({"fixed_ghosts": [{}, {"u": "x"}]}, "sim")
    with pytest.raises(ValueError, match="min_found"):
        _core.LabelerOptions(min_found=2)
    o = _core.LabelerOptions()
    o.min_found = 2
    with pytest.raises(ValueError, match="min_found must be >= 3"):
        o.check()


# --- the studio YAML -----------------------------------------------------------------------------


def test_unknown_key_in_a_section_names_key_and_section(tmp_path):
    p = _studio_yaml(tmp_path, extract={"threshold_dm": 40})
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert e.value.key_path == "extract.threshold_dm"
    assert "unknown key of ExtractOptions" in e.value.reason and "threshold_dn" in e.value.reason


def test_the_old_label_threads_key_says_where_it_went(tmp_path):
    p = _studio_yaml(tmp_path, pipeline={"label_threads": 2})
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert e.value.key_path == "pipeline.label_threads" and "label: {num_threads" in e.value.reason


def test_wrong_type_says_path_and_what_is_allowed(tmp_path):
    p = _studio_yaml(tmp_path, reconstruct={"gate_mm": "wide"})
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert (e.value.key_path, e.value.reason) == (
        "reconstruct.gate_mm",
        "expected a number, got 'wide'",
    )
    p = _studio_yaml(tmp_path, stream={"bind_address": "localhost"})
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert e.value.key_path == "stream.bind_address" and "not an IPv4 address" in e.value.reason


def test_sections_load_into_the_structs_over_the_studio_defaults(tmp_path):
    p = _studio_yaml(
        tmp_path,
        extract={"threshold_mode": "fixed", "threshold_dn": 55},
        label={"ambiguity_margin": 0.5},
    )
    cfg = load_studio_config(p)
    assert isinstance(cfg.extract, _core.ExtractOptions)
    assert (
        cfg.extract.threshold_mode == _core.ThresholdMode.FIXED and cfg.extract.threshold_dn == 55
    )
    assert cfg.label.ambiguity_margin == 0.5
    assert (
        cfg.label.num_threads == 0
    )  # the studio's default (every core), kept under the file's keys
    assert cfg.reconstruct == _core.ReconstructOptions()


def test_config_show_lists_every_field_of_every_bound_struct():
    cfg = load_studio_config()
    shown = yaml.safe_load(format_config(cfg))
    assert set(BOUND_SECTIONS) == set(STRUCTS)
    for section in BOUND_SECTIONS:
        assert shown[section] == getattr(cfg, section).todict(), section
        assert list(shown[section]) == list(STRUCTS[section]().todict())
    for path in BOUND_SUBSECTIONS:  # structs inside other sections: the motors
        parent, key = path.split(".")
        struct = getattr(getattr(cfg, parent), key)
        assert shown[parent][key] == struct.todict(), path
        assert list(shown[parent][key]) == list(type(struct)().todict())


def test_motor_keys_are_in_file_units_and_bad_ones_are_named(tmp_path):
    data = yaml.safe_load(default_config_path().read_text())
    data["simulation"]["tilt_motor"] = {"rise_time_ms": 30.0, "max_velocity_deg_s": 90.0}
    p = tmp_path / "studio.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    cfg = load_studio_config(p)
    m = cfg.simulation.tilt_motor
    assert m.rise_time_s == pytest.approx(0.030) and m.max_velocity_rad_s == pytest.approx(
        math.pi / 2
    )
    assert m.load_torque_nm == 0.3  # the studio's tilt default, kept under the file's keys
    data["simulation"]["tilt_motor"] = {"rise_time_s": 0.03}
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert (
        e.value.key_path == "simulation.tilt_motor.rise_time_s" and "rise_time_ms" in e.value.reason
    )
    data["simulation"]["tilt_motor"] = {"overshoot_pct": 150.0}
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError, match="overshoot"):
        load_studio_config(p)


def test_tracking_section_in_degrees_and_vectors(tmp_path):
    p = _studio_yaml(tmp_path, tracking={"max_velocity_deg_s": 90.0,
                                         "search_min_mm": [-1000, -2000]})
    t = load_studio_config(p).tracking
    assert t.max_velocity_rad_s == pytest.approx(math.pi / 2)
    assert list(t.search_min_mm) == [-1000.0, -2000.0]
    p = _studio_yaml(tmp_path, tracking={"search_max_mm": [1000.0]})
    with pytest.raises(ConfigError) as e:
        load_studio_config(p)
    assert e.value.key_path == "tracking.search_max_mm"
    assert e.value.reason == "expected a list of 2 numbers, got 1"


def test_config_show_round_trips(tmp_path):
    p = _studio_yaml(
        tmp_path,
        extract={"threshold_mode": "fixed", "threshold_dn": 61, "split_merged": False},
        reconstruct={"gate_mm": 4.5},
        label={"continuity": False, "max_nodes": 5000},
        stream={"command_port": 0, "discovery_port": -1},
    )
    r = subprocess.run(
        [sys.executable, "-m", "ptmocap", "config", "show", "--config", str(p)],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert r.returncode == 0, r.stderr
    out = tmp_path / "shown.yaml"
    out.write_text(r.stdout)
    again = load_studio_config(out)
    first = load_studio_config(p)
    assert again.to_dict() == first.to_dict()
    assert again.extract == first.extract and again.label == first.label
    assert again.extract.threshold_dn == 61 and again.stream.discovery_port == -1


def test_config_show_bad_value_is_one_line_error(tmp_path):
    p = _studio_yaml(tmp_path, label={"min_found": "three"})
    r = subprocess.run(
        [sys.executable, "-m", "ptmocap", "config", "show", "--config", str(p)],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert r.returncode == 1
    assert r.stderr.strip().endswith("label.min_found: expected an integer, got 'three'")
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


# --- the command line over the file ------------------------------------------------------------


def test_command_line_overrides_the_yaml(tmp_path):
    from ptmocap import studio_app

    p = _studio_yaml(
        tmp_path,
        extract={"threshold_mode": "fixed", "threshold_dn": 50},
        label={"ambiguity_margin": 0.1, "num_threads": 1},
        stream={"command_port": 23001},
        outputs={"flush_every_frames": 100},
    )
    args = studio_app.build_parser().parse_args(
        [
            "--config",
            str(p),
            "--set",
            "extract.threshold_dn=70",
            "--label-option",
            "ambiguity_margin=0.5",
            "--label-threads",
            "2",
            "--stream-port",
            "0",
            "--flush-every",
            "7",
        ]
    )
    cfg = load_studio_config(p, studio_app._overrides(args))
    assert (
        cfg.extract.threshold_dn == 70 and cfg.extract.threshold_mode == _core.ThresholdMode.FIXED
    )
    assert cfg.label.ambiguity_margin == 0.5 and cfg.label.num_threads == 2
    assert cfg.stream.command_port == 0 and cfg.stream.discovery_port == 0
    assert cfg.outputs.flush_every_frames == 7
    # A bad value from the command line names the key and the option it came from.
    args = studio_app.build_parser().parse_args(
        ["--config", str(p), "--set", "reconstruct.min_views=two"]
    )
    with pytest.raises(
        ConfigError,
        match=r"reconstruct\.min_views: expected an integer, got 'two' "
        r"\(from --set\)",
    ):
        load_studio_config(p, studio_app._overrides(args))


def test_prepare_hands_the_binary_the_structs(tmp_path):
    from ptmocap import studio_app

    p = _studio_yaml(tmp_path, reconstruct={"gate_mm": 5.0})
    spec = studio_app.prepare(
        [
            "--config",
            str(p),
            "--nominal",
            "--no-record",
            "--no-stream",
            "--seconds",
            "0.1",
            "--set",
            "reconstruct.gate_mm=3.5",
        ]
    )
    assert isinstance(spec["reconstruct"], _core.ReconstructOptions)
    assert spec["reconstruct"].gate_mm == 3.5
    for key, cls in STRUCTS.items():
        assert isinstance(spec[key], cls)
    assert all(isinstance(m, _core.MotorAxisOptions) for pair in spec["motors"] for m in pair)
    assert isinstance(spec["sim_options"], _core.SimStudioOptions)


# --- the studio binary honours the sections ----------------------------------------------------


def _run_studio(
    tmp_path: Path, config: Path, *extra: str
) -> tuple[subprocess.CompletedProcess, dict]:
    report = tmp_path / f"report{len(list(tmp_path.glob('report*.json')))}.json"
    calibration = default_config_path().with_name("studio_calibrated.yaml")
    r = subprocess.run(
        [
            studio_binary(),
            "--quiet",
            "--config",
            str(config),
            "--calibration",
            str(calibration),
            "--seconds",
            "1",
            "--no-record",
            "--no-stream",
            "--report-json",
            str(report),
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    assert r.returncode == 0, r.stderr
    return r, json.loads(report.read_text())


def test_studio_binary_honours_extract_reconstruct_label_from_the_yaml(tmp_path):
    base = _studio_yaml(tmp_path)
    _, ref = _run_studio(tmp_path, base)
    assert ref["points"] > 0 and ref["labeled_correct"] > 0
    # Extraction: no blob has 5000 bright pixels, so nothing is found, nothing reconstructed.
    (tmp_path / "x").mkdir()
    r, rep = _run_studio(tmp_path, _studio_yaml(tmp_path / "x", extract={"min_area_px": 5000}))
    assert rep["points"] == 0 and rep["reconstructed"] == 0
    assert "marker-frames reconstructed: 0.00%" in r.stdout
    # Reconstruction: a point needs 7 of the 6 cameras.
    (tmp_path / "r").mkdir()
    _, rep = _run_studio(tmp_path, _studio_yaml(tmp_path / "r", reconstruct={"min_views": 7}))
    assert rep["points"] == 0
    # Labeling: no part of the model has 40 markers to find.
    (tmp_path / "l").mkdir()
    _, rep = _run_studio(tmp_path, _studio_yaml(tmp_path / "l", label={"min_found": 40}))
    assert rep["points"] > 0 and rep["labeled_correct"] == 0 and rep["labeled_wrong"] == 0


def test_studio_binary_bad_section_value_is_one_line(tmp_path):
    p = _studio_yaml(tmp_path, extract={"threshold_dn": "bright"})
    r = subprocess.run(
        [studio_binary(), "--quiet", "--config", str(p), "--no-record", "--no-stream"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert r.returncode == 2
    assert r.stderr.strip().endswith("extract.threshold_dn: expected an integer, got 'bright'"), (
        r.stderr
    )
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
