#!/usr/bin/env python3
"""Every speed goal of issue 23 in one go, each next to its floor; exits 1 when a goal is missed.

    PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/check.py [--only ROW]
        [--quick] [--reps 31] [--set-goal ROW=VALUE]

Prints ``goal | measured | floor | ratio | pass``, one line per goal:

- extraction (``<build>/bench/speed_check``): ``ptm::MarkerExtractor`` on 512x512 frames with 48
  disks from the project's renderer, in cache (frames filling half the L2, size read from
  /sys/devices/system/cpu/cpu0/cache) and from DRAM (a pool 4x the L3); floor: an AVX2 read pass
  (sum and max) of the same frames; also OpenCV threshold + findContours + moments.
- reconstruction (same program): 6 cameras x 48 markers and the scaling rows; floor:
  ``Reconstructor::TriangulateKnown`` with the true correspondences of the same frames.
  "Linear" is a cost exponent (log of the cost ratio / log 4, for 4x the markers at 6 cameras or
  4x the cameras at 48 markers) of at most 1.2; the floor column shows the floor's exponent.
- studio (``ptmocap-studio --source replay``): compute p99 paced at 262 fps and the unpaced rate.
- labeling (``tools/bench/label_bench.py``): its goals, parsed from its output.
- skeleton (``<build>/bench/skeleton_benchmark --json``, issue 26): joint angles of a 15-segment
  body per frame, all parts found; floor column: the labeling of the 48-marker full body with
  the prior in the same run (the ratio is the stage's cost next to the labeling's).

Figures are medians of interleaved repetitions (contender and floor take turns within each
repetition), never the best of N. ``--quick`` runs a few repetitions of everything (for tests:
its figures mean nothing). ``--set-goal ROW=VALUE`` replaces a goal (e.g. an impossible one to
see the script fail).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import site
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class Goal:
    row: str  # id for --only / --set-goal
    what: str  # the goal in words
    op: str  # "<=" or ">=": judged value op target
    target: float
    unit: str  # of measured and floor
    judged: str  # "measured" or "ratio"


GOALS = [
    Goal("extract.cache.us", "extraction, in cache, us", "<=", 10.0, "us", "measured"),
    Goal("extract.cache.x_read", "extraction, in cache / read pass", "<=", 3.0, "us", "ratio"),
    Goal(
        "extract.cache.x_contours", "findContours / extraction, in cache", ">=", 10.0, "us", "ratio"
    ),
    Goal("extract.dram.x_read", "extraction, from DRAM / read pass", "<=", 1.5, "us", "ratio"),
    Goal("recon.48x6.us", "reconstruction 6 cams x 48 markers, us", "<=", 25.0, "us", "measured"),
    Goal(
        "recon.192x24.x_known", "reconstruction 24 x 192 / known corresp.", "<=", 2.0, "us", "ratio"
    ),
    Goal(
        "recon.markers_exp",
        "reconstruction exponent in markers 48->192",
        "<=",
        1.2,
        "exp",
        "measured",
    ),
    Goal(
        "recon.cameras_exp",
        "reconstruction exponent in cameras 6->24",
        "<=",
        1.2,
        "exp",
        "measured",
    ),
    Goal("studio.p99_us", "studio paced, compute p99, us", "<=", 300.0, "us", "measured"),
    Goal("studio.max_rate_x", "studio unpaced rate / 262 fps", ">=", 15.0, "x", "measured"),
    Goal(
        "label.table1_x_paper",
        "labeling Table 1, worst cell x the paper",
        ">=",
        100.0,
        "x",
        "measured",
    ),
    Goal("label.table3_us", "labeling Table 3, us", "<=", 10.0, "us", "measured"),
    Goal("label.body_cold_us", "labeling full body cold, us", "<=", 30.0, "us", "measured"),
    Goal("label.body_prior_us", "labeling full body with prior, us", "<=", 10.0, "us", "measured"),
    Goal(
        "skeleton.body15_us",
        "skeleton 15 segments, us (floor: labeling)",
        "<=",
        20.0,
        "us",
        "measured",
    ),
]


def fail(msg: str) -> None:
    sys.exit(f"check.py: {msg}")


def machine() -> str:
    cpu = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    caches = []
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    for d in sorted(base.glob("index*")):
        try:
            lvl, typ, size = ((d / f).read_text().strip() for f in ("level", "type", "size"))
        except OSError:
            continue
        if typ != "Instruction":
            caches.append(f"L{lvl} {size}")
    return (
        f"{cpu}, {os.cpu_count()} cpus, {', '.join(caches) or 'caches unknown'}, {platform.node()}"
    )


def find_exe(name: str, env: str, candidates: list[Path]) -> Path:
    if os.environ.get(env):
        return Path(os.environ[env])
    for c in candidates:
        if c.exists():
            return c
    fail(
        f"{name} not found (looked in {', '.join(map(str, candidates))}; set {env}); "
        f"build it: flock /tmp/ptm-build.lock cmake --build build/release --target {name}"
    )
    raise AssertionError


def run_speed_check(group: str, reps: int, quick: bool) -> dict[str, dict]:
    exe = find_exe("speed_check", "PTM_SPEED_CHECK", [ROOT / "build/release/bench/speed_check"])
    cmd = [str(exe), "--group", group, "--reps", str(reps)] + (["--quick"] if quick else [])
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{exe.name} failed ({r.returncode}): {r.stderr.strip()}")
    return {d["id"]: d for d in map(json.loads, r.stdout.splitlines())}


def run_studio(seconds: float, unpaced_seconds: float, frames: int, reps: int) -> dict[str, float]:
    # The development build first (what the C++ rows measure too), then the installed one.
    exe = str(
        find_exe(
            "ptmocap-studio",
            "PTM_STUDIO_BINARY",
            [
                ROOT / "build/release/bin/ptmocap-studio",
                Path(sys.executable).parent / "ptmocap-studio",
            ],
        )
    )
    # The build tree's binary embeds Python without this interpreter's site-packages.
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [p for p in [env.get("PYTHONPATH", ""), *site.getsitepackages()] if p]
    )
    p99, rate = [], []
    with tempfile.TemporaryDirectory() as d:
        js = Path(d) / "r.json"
        for _ in range(reps):  # paced and unpaced runs take turns
            for paced in (True, False):
                args = [
                    "--quiet",
                    "--no-record",
                    "--source",
                    "replay",
                    "--replay-frames",
                    str(frames),
                    "--every-frame",
                    "--report-json",
                    str(js),
                ]
                args += (
                    ["--seconds", str(seconds)]
                    if paced
                    else ["--seconds", str(unpaced_seconds), "--unpaced"]
                )
                r = subprocess.run([exe, *args], capture_output=True, text=True, env=env)
                if r.returncode != 0:
                    err = r.stderr.strip()[-400:]
                    fail(f"ptmocap-studio {' '.join(args)} failed ({r.returncode}): {err}")
                rep = json.loads(js.read_text())
                if paced:
                    p99.append(float(rep["compute_p99_us"]))
                else:
                    m = re.search(r"over ([\d.]+) s", r.stdout)
                    if not m:
                        fail("ptmocap-studio --unpaced: no 'over N s' in its report")
                    rate.append(rep["processed"] / float(m.group(1)) / 262.0)
    return {"p99": median(p99), "rate": median(rate), "reps": reps}


def run_label_bench(repeat: int) -> dict[str, float]:
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools/bench/label_bench.py"), "--repeat", str(repeat)],
        capture_output=True,
        text=True,
        env=os.environ,
    )
    out = r.stdout
    if r.returncode not in (0, 1):
        fail(f"label_bench.py failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    res: dict[str, float] = {}
    cells = [
        float(m.group(1)) for m in re.finditer(r"^\dx6/\d+\s+\S+\s+\S+\s+\S+\s+(\d+)", out, re.M)
    ]
    if cells:
        res["table1"] = min(cells)
    patterns = {
        "table3": r"Table 3.*?fast ([\d.]+) us",
        "cold": r"random poses ([\d.]+) us",
        "prior": r"with temporal prior ([\d.]+) us",
    }
    for k, pat in patterns.items():
        m = re.search(pat, out, re.S)
        if m:
            res[k] = float(m.group(1))
    return res


def run_skeleton_bench(reps: int) -> dict[str, float]:
    exe = find_exe(
        "skeleton_benchmark",
        "PTM_SKELETON_BENCHMARK",
        [ROOT / "build/release/bench/skeleton_benchmark"],
    )
    # --goal-us: the verdict is this script's; the benchmark's own exit status is not used.
    r = subprocess.run(
        [str(exe), "--json", "--reps", str(reps), "--goal-us", "1e300"],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        fail(f"{exe.name} failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def median(v: list[float]) -> float:
    s = sorted(v)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


def exponent(t_small: float, t_big: float, factor: float) -> float:
    return math.log(t_big / t_small) / math.log(factor)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--only",
        action="append",
        default=[],
        help="run only rows whose id starts with this (repeatable; e.g. extract, recon.48x6)",
    )
    ap.add_argument("--quick", action="store_true", help="a few repetitions of everything (tests)")
    ap.add_argument(
        "--reps", type=int, default=31, help="interleaved repetitions of the C++ measures"
    )
    ap.add_argument("--studio-reps", type=int, default=3, help="paced + unpaced studio runs")
    ap.add_argument("--studio-seconds", type=float, default=20.0)
    ap.add_argument("--label-repeat", type=int, default=200, help="label_bench.py --repeat")
    ap.add_argument(
        "--set-goal",
        action="append",
        default=[],
        metavar="ROW=VALUE",
        help="replace the target of a row",
    )
    a = ap.parse_args(argv)
    if a.reps < 1:
        fail(f"--reps {a.reps}: must be >= 1")
    goals = {g.row: g for g in GOALS}
    for s in a.set_goal:
        row, _, val = s.partition("=")
        if row not in goals:
            fail(f"--set-goal {s}: unknown row '{row}' (rows: {', '.join(goals)})")
        try:
            goals[row].target = float(val)
        except ValueError:
            fail(f"--set-goal {s}: '{val}' is not a number")
    selected = [g for g in GOALS if not a.only or any(g.row.startswith(o) for o in a.only)]
    if not selected:
        fail(f"--only {' '.join(a.only)}: no row matches (rows: {', '.join(goals)})")
    groups = {g.row.split(".")[0] for g in selected}

    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    rows: list[tuple[Goal, float, float | None, float | None]] = []  # goal, measured, floor, ratio
    cpp_group = (
        "all"
        if {"extract", "recon"} <= groups
        else ("extract" if "extract" in groups else "reconstruct")
    )
    m = run_speed_check(cpp_group, a.reps, a.quick) if groups & {"extract", "recon"} else {}
    if "extract" in groups:
        c, d = m["extract.cache"], m["extract.dram"]
        rows += [
            (goals["extract.cache.us"], c["us"], c["floor_us"], c["us"] / c["floor_us"]),
            (goals["extract.cache.x_read"], c["us"], c["floor_us"], c["us"] / c["floor_us"]),
            (
                goals["extract.cache.x_contours"],
                c["us"],
                c["contours_us"],
                c["contours_us"] / c["us"],
            ),
            (goals["extract.dram.x_read"], d["us"], d["floor_us"], d["us"] / d["floor_us"]),
        ]
    if "recon" in groups:
        r0, rm, rc, rb = m["recon.48x6"], m["recon.192x6"], m["recon.48x24"], m["recon.192x24"]
        rows += [
            (goals["recon.48x6.us"], r0["us"], r0["floor_us"], r0["us"] / r0["floor_us"]),
            (goals["recon.192x24.x_known"], rb["us"], rb["floor_us"], rb["us"] / rb["floor_us"]),
        ]
        em, emf = exponent(r0["us"], rm["us"], 4), exponent(r0["floor_us"], rm["floor_us"], 4)
        ec, ecf = exponent(r0["us"], rc["us"], 4), exponent(r0["floor_us"], rc["floor_us"], 4)
        rows += [
            (goals["recon.markers_exp"], em, emf, em / emf),
            (goals["recon.cameras_exp"], ec, ecf, ec / ecf),
        ]
    if "studio" in groups:
        s = run_studio(
            1.0 if a.quick else a.studio_seconds,
            1.0 if a.quick else a.studio_seconds / 2,
            16 if a.quick else 262,
            1 if a.quick else a.studio_reps,
        )
        rows += [
            (goals["studio.p99_us"], s["p99"], None, None),
            (goals["studio.max_rate_x"], s["rate"], None, None),
        ]
    if "label" in groups:
        lb = run_label_bench(3 if a.quick else a.label_repeat)
        for row, key in [
            ("label.table1_x_paper", "table1"),
            ("label.table3_us", "table3"),
            ("label.body_cold_us", "cold"),
            ("label.body_prior_us", "prior"),
        ]:
            rows.append((goals[row], lb.get(key, math.nan), None, None))
    if "skeleton" in groups:
        sb = run_skeleton_bench(3 if a.quick else a.reps)
        rows.append(
            (
                goals["skeleton.body15_us"],
                sb["skeleton_us"],
                sb["label_us"],
                sb["skeleton_us"] / sb["label_us"],
            )
        )
    rows = [r for r in rows if r[0] in selected]

    print(f"issue 23 speed check, {started}; {machine()}")
    reps = "quick: figures mean nothing" if a.quick else f"{a.reps} reps"
    print(f"medians of interleaved repetitions ({reps}); load average at start {load0[0]:.2f}")
    print(f"{'row':<26}{'goal':<46}{'measured':>10}{'floor':>10}{'ratio':>8}  pass")
    missed = []
    for g, meas, floor, ratio in rows:
        v = meas if g.judged == "measured" else ratio
        ok = (
            v is not None
            and not math.isnan(v)
            and (v <= g.target if g.op == "<=" else v >= g.target)
        )
        goal_txt = f"{g.what} {g.op} {g.target:g}"
        fl = "-" if floor is None else f"{floor:.2f}"
        ra = "-" if ratio is None else f"{ratio:.2f}"
        print(f"{g.row:<26}{goal_txt:<46}{meas:>10.2f}{fl:>10}{ra:>8}  {'yes' if ok else 'NO'}")
        if not ok:
            missed.append(g.row)
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    if missed:
        print(f"goals missed: {', '.join(missed)}")
        return 1
    print("every goal met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
