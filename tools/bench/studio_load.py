"""The simulated studio's accuracy on a loaded machine (issue 21): the default run (six cameras
rendered live at 262 fps, heads behind simulated Modbus drivers), clean and beside a CPU load,
interleaved, so a drift of the machine's own load hits both sides alike.

The load is `--load-procs` busy loops (default: two per core) pinned with sched_setaffinity over
every core, at the same priority as the studio. The machine may be busy already (other builds):
the "clean" runs are then only less loaded, which the printed load averages show.

Prints per run and as medians: 3D RMS error, ghost points, marker-frames reconstructed of those
seen by >= 2 cameras in use, camera-frames left out (late, unknown pose), processed fps and input
drops. Exits 1 when a goal is missed: the loaded median 3D RMS within --max-rms-ratio of the clean
median (+ 0.05 mm), and the loaded median reconstructed-of-seen-by-2 within --max-recon-drop
percentage points of the clean median; and the loaded median 3D RMS at most --max-rms-mm (the
clean figure of issue 21, 0.76 mm: a machine already busy makes the clean runs degrade too).

    python tools/bench/studio_load.py [--seconds 10] [--repeats 3] [--load-procs 4]

Measured on a 2-core VM already at load average 8-18 (other builds), medians, clean / loaded:
before the exposure-time renderer and the aligned axes 3D RMS 1.07 / 0.95 mm, ghosts 0.87 /
0.88 %; after 0.54 / 0.48 mm, ghosts 0.08 / 0.25 %, reconstructed-of-seen-by-2 99.98 / 99.92 %.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def _spin(cpu: int) -> None:
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):
        pass
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF


class Load:
    """Busy loops pinned round-robin over the cores, for the duration of a `with` block."""

    def __init__(self, procs: int) -> None:
        self.procs = procs
        self.children: list[mp.Process] = []

    def __enter__(self) -> "Load":
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]
        for i in range(self.procs):
            p = mp.Process(target=_spin, args=(cpus[i % len(cpus)],), daemon=True)
            p.start()
            self.children.append(p)
        return self

    def __exit__(self, *exc) -> None:
        for p in self.children:
            p.terminate()
        for p in self.children:
            p.join()


def run_studio(exe: Path, seconds: float, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as d:
        js = Path(d) / "r.json"
        r = subprocess.run([str(exe), "--quiet", "--no-record", "--no-stream",
                            "--seconds", str(seconds), "--report-json", str(js), *extra],
                           capture_output=True, text=True)
        if r.returncode != 0 or not js.exists():
            sys.exit(f"studio_load: ptmocap-studio failed (exit {r.returncode}):\n{r.stderr[-3000:]}")
        fig = json.loads(js.read_text())
    left = {}
    m = re.search(r"processed \(([\d.]+) fps over ([\d.]+) s\)", r.stdout)
    fig["fps"] = float(m.group(1)) if m else float("nan")
    for line in r.stdout.splitlines():
        if line.startswith("camera-frames left out:"):
            # "camera-frames left out: N late, N without image, N with unknown pose"
            words = line.split(":", 1)[1].replace(",", "").split()
            left = {"late": int(words[0]), "no_image": int(words[2]), "pose_unknown": int(words[5])}
    fig["left_out"] = left
    fig["seconds"] = seconds
    fig["loadavg"] = os.getloadavg()[0]
    return fig


def figures(fig: dict) -> dict:
    pct = lambda n, d: 100.0 * n / d if d else float("nan")  # noqa: E731
    return {
        "rms_mm": fig["rms_error_mm"],
        "ghost_pct": pct(fig["ghost_points"], fig["points"]),
        "recon2_pct": pct(fig["reconstructed_2views"], fig["marker_frames_2views"]),
        "fps": fig["fps"],
        "dropped": fig["dropped_input"],
        "late": fig["left_out"].get("late", -1),
        "pose_unknown": fig["left_out"].get("pose_unknown", -1),
        "loadavg": fig["loadavg"],
    }


COLUMNS = [("rms_mm", "3D RMS mm", "{:.3f}"), ("ghost_pct", "ghosts %", "{:.3f}"),
           ("recon2_pct", "recon/seen2 %", "{:.2f}"), ("fps", "fps", "{:.1f}"),
           ("dropped", "drops", "{:d}"), ("late", "late cf", "{:d}"),
           ("pose_unknown", "pose? cf", "{:d}"), ("loadavg", "loadavg", "{:.1f}")]


def row(name: str, f: dict) -> str:
    cells = []
    for key, _, fmt in COLUMNS:
        v = f[key]
        cells.append(fmt.format(int(v)) if fmt == "{:d}" else fmt.format(v))
    return f"{name:<14}" + "".join(f"{c:>15}" for c in cells)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each studio run, s")
    ap.add_argument("--repeats", type=int, default=3, help="clean / loaded pairs")
    ap.add_argument("--load-procs", type=int, default=2 * (os.cpu_count() or 1),
                    help="busy loops of the load (default: two per core)")
    ap.add_argument("--max-rms-ratio", type=float, default=1.15,
                    help="goal: loaded median 3D RMS <= this x the clean median + 0.05 mm")
    ap.add_argument("--max-rms-mm", type=float, default=0.76,
                    help="goal: loaded median 3D RMS <= this, mm")
    ap.add_argument("--max-recon-drop", type=float, default=1.0,
                    help="goal: loaded median reconstructed-of-seen-by-2 >= clean - this, points")
    ap.add_argument("--exe", type=Path, default=Path(sys.executable).parent / "ptmocap-studio",
                    help="the studio binary (default: next to this Python)")
    ap.add_argument("--extra", nargs=argparse.REMAINDER, default=[],
                    help="more ptmocap-studio arguments")
    a = ap.parse_args()
    if a.seconds <= 0 or a.repeats < 1 or a.load_procs < 1:
        ap.error("--seconds must be > 0, --repeats and --load-procs >= 1")
    if not a.exe.exists():
        ap.error(f"--exe: {a.exe} not found (install ptmocap into this environment)")
    print(f"studio under load: {a.repeats} x (clean, {a.load_procs} busy loops), "
          f"{a.seconds:g} s each, {os.cpu_count()} cores")
    print(f"{'run':<14}" + "".join(f"{title:>15}" for _, title, _ in COLUMNS))
    clean, loaded = [], []
    for i in range(a.repeats):
        f = figures(run_studio(a.exe, a.seconds, a.extra))
        clean.append(f)
        print(row(f"clean {i + 1}", f), flush=True)
        with Load(a.load_procs):
            f = figures(run_studio(a.exe, a.seconds, a.extra))
        loaded.append(f)
        print(row(f"loaded {i + 1}", f), flush=True)
    med = lambda runs: {k: statistics.median(r[k] for r in runs) for k in runs[0]}  # noqa: E731
    mc, ml = med(clean), med(loaded)
    print(row("clean median", mc))
    print(row("loaded median", ml))
    ok = True
    rms_goal = a.max_rms_ratio * mc["rms_mm"] + 0.05
    if ml["rms_mm"] > rms_goal:
        print(f"GOAL MISSED: loaded 3D RMS {ml['rms_mm']:.3f} mm > {rms_goal:.3f} mm "
              f"({a.max_rms_ratio:g} x clean {mc['rms_mm']:.3f} + 0.05)")
        ok = False
    if ml["rms_mm"] > a.max_rms_mm:
        print(f"GOAL MISSED: loaded 3D RMS {ml['rms_mm']:.3f} mm > {a.max_rms_mm:g} mm")
        ok = False
    recon_goal = mc["recon2_pct"] - a.max_recon_drop
    if ml["recon2_pct"] < recon_goal:
        print(f"GOAL MISSED: loaded reconstructed-of-seen-by-2 {ml['recon2_pct']:.2f} % < "
              f"{recon_goal:.2f} % (clean {mc['recon2_pct']:.2f} - {a.max_recon_drop:g})")
        ok = False
    if ok:
        print(f"goals met: 3D RMS {ml['rms_mm']:.3f} <= {min(rms_goal, a.max_rms_mm):.3f} mm, reconstructed-of-seen-"
              f"by-2 {ml['recon2_pct']:.2f} >= {recon_goal:.2f} %")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
