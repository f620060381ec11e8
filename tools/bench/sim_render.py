#!/usr/bin/env python3
"""Simulated studio speed and image fidelity (issue 3).

Table 1, rendering speed (C++ Google Benchmark ``sim_benchmark``, CPU time, one core): one
genlocked frame (motors advanced, truth, occlusion, dark noise, marker disks) against the frame
period 1 / 262 Hz = 3.817 ms, for 6 cameras x 48 markers (the issue's figure) and its growth with
markers and cameras.

Table 2, Python streaming rate of ``SimulatedStudio.frames`` on the shipped take (truth and
images converted to numpy), frames per second.

Table 3, blob centroid fidelity: intensity centroid (9 x 9 window, background subtracted) of
isolated, unsaturated blobs in the default studio vs the true projection, by image radius;
noise-free, and with the default 2 DN read noise (pixels above 5 sigma only, as an extractor
would). The noise-free error is the 8-bit rounding of the edge pixels (the renderer's coverage is
exact); with noise it is the noise and the threshold's truncation of the soft edge.

  cmake --build build/sim --target sim_benchmark _core
  PYTHONPATH=build/sim/python:python .venv/bin/python tools/bench/sim_render.py [--build build/sim]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PERIOD_MS = 1000.0 / 262.0


def bench_table(build: Path) -> None:
    exe = build / "bench" / "sim_benchmark"
    if not exe.exists():
        print(f"(no {exe}: build the sim_benchmark target)")
        return
    out = subprocess.run([str(exe), "--benchmark_format=json", "--benchmark_min_time=0.5",
                          "--benchmark_filter=BM_RenderFrame"], capture_output=True, text=True,
                         check=True).stdout
    rows = json.loads(out)["benchmarks"]
    print(f"Rendering one genlocked frame, CPU time on one core (frame period {PERIOD_MS:.3f} ms)")
    print(f"{'benchmark':44s} {'cams':>4s} {'markers':>7s} {'drawn':>6s} {'ms/frame':>9s} "
          f"{'x period':>9s}")
    for r in rows:
        name = r["name"]
        ms = r["cpu_time"] / (1e6 if r["time_unit"] == "ns" else 1e3 if r["time_unit"] == "us"
                              else 1.0)
        parts = dict(p.split(":") for p in name.split("/")[1:] if ":" in p)
        print(f"{name:44s} {parts.get('cameras', '6'):>4s} {parts.get('markers', '48'):>7s} "
              f"{r.get('drawn_per_frame', float('nan')):6.0f} {ms:9.3f} {ms / PERIOD_MS:9.3f}")


def python_rate() -> None:
    import ptmocap
    from ptmocap import sim

    cfg = ptmocap.load_studio_config()
    st = sim.SimulatedStudio(cfg)
    n = 262
    list(st.frames(5))
    t0 = time.perf_counter()
    drawn = sum(int(f.truth.drawn.sum()) for f in st.frames(n))
    dt = time.perf_counter() - t0
    print(f"\nPython SimulatedStudio.frames on the shipped take: {n / dt:.0f} frames/s "
          f"({1e3 * dt / n:.2f} ms/frame = {1e3 * dt / n / PERIOD_MS:.2f} x period, "
          f"{drawn / n:.0f} blobs per frame)")


def centroid_table() -> None:
    import ptmocap
    from ptmocap import sim

    print("\nBlob centroid vs true projection, isolated unsaturated blobs in the default studio")
    print(f"{'noise DN':>8s} {'radius px':>10s} {'blobs':>6s} {'mean px':>8s} {'p95 px':>8s} "
          f"{'max px':>8s}")
    for sigma in (0.0, 2.0):
        cfg = ptmocap.load_studio_config()
        cfg.simulation.render.read_noise_dn = sigma
        st = sim.SimulatedStudio(cfg)
        bg = cfg.simulation.render.background_dn
        errs, radii = [], []
        for k in range(150, 1000, 11):
            f = st.render(k)
            for c in range(st.num_cameras):
                im = f.images[c].astype(float) - bg
                d = np.flatnonzero(f.truth.drawn[c])
                px = f.truth.pixels[c]
                for i in d:
                    p = px[i]
                    o = px[d[d != i]]
                    if len(o) and np.linalg.norm(o - p, axis=1).min() < 9:
                        continue
                    u, v = np.round(p).astype(int)
                    if not (5 <= u < 507 and 5 <= v < 507):
                        continue
                    w = im[v - 4:v + 5, u - 4:u + 5]
                    if w.max() >= 255 - bg:
                        continue
                    if sigma > 0:  # what an extractor does: keep pixels above 5 sigma
                        w = np.where(w > 5 * sigma, w, 0.0)
                        if w.sum() <= 0:
                            continue
                    ys, xs = np.mgrid[v - 4:v + 5, u - 4:u + 5]
                    cen = np.array([(w * xs).sum(), (w * ys).sum()]) / w.sum()
                    errs.append(np.linalg.norm(cen - p))
                    radii.append(f.truth.radius_px[c, i])
        e, r = np.array(errs), np.array(radii)
        for lo, hi in ((0.0, 1.0), (1.0, 1.2), (1.2, 1.5), (1.5, 9.0)):
            s = (r >= lo) & (r < hi)
            if s.any():
                print(f"{sigma:8.1f} {f'{lo:.1f}-{hi:.1f}':>10s} {s.sum():6d} {e[s].mean():8.4f} "
                      f"{np.percentile(e[s], 95):8.4f} {e[s].max():8.4f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=str(ROOT / "build" / "sim"), help="CMake build directory")
    ap.add_argument("--skip-python", action="store_true")
    a = ap.parse_args()
    bench_table(Path(a.build))
    if not a.skip_python:
        python_rate()
        centroid_table()
    return 0


if __name__ == "__main__":
    sys.exit(main())
