"""Head angles from the drivers' position latch against the wait for polled encoder samples
(issue 24): the default simulated studio for --seconds, run in pairs, interleaved, one run with
the latch (the default: the frame takes each head's pose from one latch read) and one with
`--no-head-latch --encoder-wait-ms 5` (the frame waits for the first polled sample after the
exposure and interpolates), --pairs times.

Prints per run and the median over the pairs of each mode: compute p50 / p99 (the report's
"image available -> labeled", queue wait included), the head angles stage's p50 / p99, the 3D
RMS error against the simulator's ground truth, and the camera-frames latched / posed from the
polled samples because the latch missed the frame / left out. Exits 1 when the latch run's
median compute p99 exceeds --max-p99-us or its median 3D RMS exceeds the wait runs'. The
figures depend on the machine's load (six real Modbus servers, their pollers and the renderer
share the cores): run it on an otherwise idle machine.

    python tools/bench/head_latch.py [--seconds 20] [--pairs 3] [--exe ptmocap-studio]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
from pathlib import Path

MODES = {"latch": [], "wait": ["--no-head-latch", "--encoder-wait-ms", "5"]}
FIGURES = {
    "compute_p50": r"compute \(image available->labeled\)\s+([\d.]+) us",
    "compute_p99": r"compute \(image available->labeled\)\s+[\d.]+ us\s+([\d.]+) us",
    "angles_p50": r"head angles \(latch / encoder wait\)\s+([\d.]+) us",
    "angles_p99": r"head angles \(latch / encoder wait\)\s+[\d.]+ us\s+([\d.]+) us",
    "rms_mm": r"3D RMS error: ([\d.]+) mm",
    "pose_unknown": r"(\d+) with unknown pose\n",
}
LATCH = re.compile(r"(\d+) camera-frames latched, (\d+) from the polled samples .*?, "
                   r"(\d+) left out")


def run(exe: str, seconds: float, extra: list[str]) -> dict[str, float]:
    args = [exe, "--seconds", str(seconds), "--no-record", "--no-stream", "--quiet", *extra]
    r = subprocess.run(args, capture_output=True, text=True, timeout=seconds * 10 + 120)
    if r.returncode != 0:
        sys.exit(f"head_latch: {' '.join(args)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    out = {}
    for name, pattern in FIGURES.items():
        m = re.search(pattern, r.stdout)
        if not m:
            sys.exit(f"head_latch: no {name} in the report of {' '.join(args)}:\n{r.stdout}")
        out[name] = float(m.group(1))
    m = LATCH.search(r.stdout)
    counts = [float(g) for g in m.groups()] if m else [0.0, 0.0, 0.0]
    out["latched"], out["polled"], out["left_out"] = counts
    return out


def row(name: str, f: dict[str, float]) -> str:
    return (f"| {name} | {f['compute_p50']:.0f} / {f['compute_p99']:.0f} | {f['angles_p50']:.0f} / "
            f"{f['angles_p99']:.0f} | {f['rms_mm']:.3f} | {f['latched']:.0f} / {f['polled']:.0f} / "
            f"{f['left_out']:.0f} | {f['pose_unknown']:.0f} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--exe", default=str(Path(sys.executable).parent / "ptmocap-studio"))
    ap.add_argument("--max-p99-us", type=float, default=500.0)
    a = ap.parse_args()
    runs: dict[str, list[dict[str, float]]] = {m: [] for m in MODES}
    print("| run | compute p50 / p99 us | head angles p50 / p99 us | 3D RMS mm "
          "| latched / polled / left out | pose unknown |")
    print("|---|--:|--:|--:|--:|--:|")
    for i in range(a.pairs):
        for mode, extra in MODES.items():
            runs[mode].append(run(a.exe, a.seconds, extra))
            print(row(f"{mode} {i + 1}", runs[mode][-1]), flush=True)
    med = {m: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for m, rs in runs.items()}
    for mode in MODES:
        print(row(f"**{mode}, median**", med[mode]))
    latch, wait = med["latch"], med["wait"]
    ok = latch["compute_p99"] <= a.max_p99_us and latch["rms_mm"] <= wait["rms_mm"]
    print(f"latch: compute p99 {med['latch']['compute_p99']:.0f} us (goal <= {a.max_p99_us:.0f}), "
          f"3D RMS {med['latch']['rms_mm']:.3f} mm vs the wait's {med['wait']['rms_mm']:.3f}: "
          + ("met" if ok else "NOT met"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
