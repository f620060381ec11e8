"""The command line: discovery of sub-commands and the smoke run on a real take."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import DATA, REPO

from ptmocap.cli import EXIT_ERROR, main


def test_smoke_run_prints_summary():
    r = subprocess.run([sys.executable, "-m", "ptmocap", "smoke", "--take",
                        str(DATA / "opensim-core_walking2.c3d")], capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "1249 frames" in r.stdout and "6 cameras" in r.stdout
    assert "seen by >=2 cameras" in r.stdout


def test_smoke_run_bad_take_is_a_clear_error(tmp_path):
    bad = tmp_path / "broken.c3d"
    bad.write_bytes(b"\0" * 10)
    r = subprocess.run([sys.executable, "-m", "ptmocap", "smoke", "--take", str(bad)],
                       capture_output=True, text=True, cwd=REPO, timeout=120)
    assert r.returncode == EXIT_ERROR
    assert "broken.c3d" in r.stderr and "truncated" in r.stderr
    assert "Traceback" not in r.stderr


# Every sub-command's user-facing error path: a missing file, a wrong extension, unreadable
# YAML, a missing output folder end in one line "ptmocap <cmd>: error: ..." and EXIT_ERROR,
# never a traceback (main() would raise here).
@pytest.fixture(scope="module")
def model_yaml(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "body.yaml"
    assert main(["model", "fit", "--segments", str(DATA / "segments" / "opensim-core_walking2.yaml"),
                 "--take", str(DATA / "opensim-core_walking2.c3d"), "-o", str(out)]) == 0
    return out


@pytest.fixture()
def bad(tmp_path):
    (tmp_path / "bad.yaml").write_text("a: [1, 2\nb: : :\n")
    (tmp_path / "junk.c3d").write_bytes(b"\x01" * 64)
    (tmp_path / "x.csv").write_text("1,2,3\n")
    (tmp_path / "junk.ptmt").write_bytes(b"not a take at all")
    return tmp_path


WALK = DATA / "opensim-core_walking2.c3d"
CASES = {
    # id: (argv with {t} = the tmp folder, {m} = a body model, words the message must hold)
    "smoke-missing": (["smoke", "--take", "{t}/none.c3d"], ["none.c3d", "no such file"]),
    "smoke-extension": (["smoke", "--take", "{t}/x.csv"], ["x.csv", "unknown marker file type"]),
    "smoke-bad-c3d": (["smoke", "--take", "{t}/junk.c3d"], ["junk.c3d"]),
    "smoke-bad-yaml": (["smoke", "--config", "{t}/bad.yaml"], ["bad.yaml", "not valid YAML"]),
    "smoke-missing-yaml": (["smoke", "--config", "{t}/none.yaml"], ["none.yaml", "no such file"]),
    "label-missing": (["label", "{t}/none.trc", "--model", "{m}", "-o", "{t}/o.c3d"],
                      ["none.trc", "no such file"]),
    "label-extension": (["label", "{t}/x.csv", "--model", "{m}", "-o", "{t}/o.c3d"],
                        ["x.csv", "unknown marker file type"]),
    "label-out-extension": (["label", str(WALK), "--model", "{m}", "-o", "{t}/o.csv"],
                            ["o.csv", "unknown marker file type"]),
    "label-bad-model": (["label", str(WALK), "--model", "{t}/bad.yaml", "-o", "{t}/o.c3d"],
                        ["bad.yaml", "not valid YAML"]),
    "label-missing-model": (["label", str(WALK), "--model", "{t}/none.yaml", "-o", "{t}/o.c3d"],
                            ["none.yaml", "cannot read body model"]),
    "model-fit-missing-segments": (["model", "fit", "--segments", "{t}/none.yaml", "--take",
                                    str(WALK), "-o", "{t}/m.yaml"], ["none.yaml"]),
    "model-fit-bad-segments": (["model", "fit", "--segments", "{t}/bad.yaml", "--take",
                                str(WALK), "-o", "{t}/m.yaml"], ["bad.yaml", "not valid YAML"]),
    "model-fit-missing-take": (["model", "fit", "--segments",
                                str(DATA / "segments" / "opensim-core_walking2.yaml"),
                                "--take", "{t}/none.c3d", "-o", "{t}/m.yaml"], ["none.c3d"]),
    "export-missing": (["export", "{t}/none", "-o", "{t}/o.c3d"], ["none", "no such take file"]),
    "export-not-a-take": (["export", "{t}/junk.ptmt", "-o", "{t}/o.c3d"],
                          ["junk.ptmt", "not a ptmocap take"]),
    "export-extension": (["export", "{t}/junk.ptmt", "-o", "{t}/o.csv"],
                         ["o.csv", "unknown marker file type"]),
    "reprocess-missing": (["reprocess", "{t}/none", "-o", "{t}/o.c3d"], ["no such take file"]),
    "reprocess-not-a-take": (["reprocess", "{t}/junk.ptmt", "-o", "{t}/o.c3d"],
                             ["junk.ptmt", "not a ptmocap take"]),
    "reconstruct-missing": (["reconstruct", "--centroids", "{t}/none.jsonl", "-o", "{t}/o.c3d"],
                            ["none.jsonl"]),
    "reconstruct-bad-yaml": (["reconstruct", "--config", "{t}/bad.yaml", "--centroids",
                              "{t}/none.jsonl", "-o", "{t}/o.c3d"], ["bad.yaml"]),
    "reconstruct-no-folder": (["reconstruct", "--centroids", "{t}/none.jsonl", "-o",
                               "{t}/no/o.c3d"], ["{t}/no", "does not exist"]),
    "coverage-bad-yaml": (["coverage", "--config", "{t}/bad.yaml", "--no-plots"], ["bad.yaml"]),
    "simulate-missing-motion": (["simulate", "--motion", "{t}/none.c3d", "--frames", "1",
                                 "--out", "{t}/sim"], ["none.c3d"]),
    "snapshot-missing": (["snapshot", "{t}/none.c3d", "--out", "{t}/s.png"], ["none.c3d"]),
    "snapshot-no-folder": (["snapshot", str(WALK), "--out", "{t}/no/s.png"], ["{t}/no"]),
    "layout-missing": (["layout", "check", "{t}/none.yaml"], ["none.yaml"]),
    "layout-bad-yaml": (["layout", "check", "{t}/bad.yaml"], ["bad.yaml", "not valid YAML"]),
    "calibrate-missing": (["calibrate", "pantilt", "--observations", "{t}/none.csv", "--all",
                           "-o", "{t}/c.yaml"], ["none.csv"]),
    "calibrate-bad-init": (["calibrate", "pantilt", "--observations", "{t}/x.csv", "--init",
                            "{t}/bad.yaml", "--all", "-o", "{t}/c.yaml"], ["bad.yaml"]),
    "calibrate-no-folder": (["calibrate", "pantilt", "--observations", "{t}/x.csv", "--all",
                             "-o", "{t}/no/c.yaml"], ["{t}/no", "does not exist"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_error_paths_end_in_one_line_not_a_traceback(case, bad, model_yaml, capsys):
    argv, words = CASES[case]
    fill = {"t": str(bad), "m": str(model_yaml)}
    code = main([a.format(**fill) for a in argv])
    err = capsys.readouterr().err
    assert code == EXIT_ERROR, err
    lines = err.strip().splitlines()
    cmd = " ".join(argv[:2] if argv[0] in ("model", "layout", "calibrate") else argv[:1])
    assert len(lines) == 1 and lines[0].startswith(f"ptmocap {cmd}: error: "), err
    for w in words:
        assert w.format(**fill) in lines[-1], err
    assert not (bad / "o.c3d").exists() and not (bad / "no").exists()
