"""Tracking vs fixed cameras in the simulated studio, geometric version (issue 7).

The default take (opensim-core walking2, through ``ptmocap.sim.load_motion``) is carried along
a serpentine path across the whole floor: its own forward travel (a straight-line fit of its
floor centroid) is removed and the body, turned to face the direction of travel, follows the
path at walking speed, the 4.1 s take looping. Every frame (262 Hz):

1. the simulated motors (the studio's PID motor model) advance to the frame time, behind real
   Modbus TCP servers on 127.0.0.1 in lock-step mode (``SimDrivers(realtime=False)``), so the
   closed loop runs *through Modbus*, exactly the client code path of real drivers
   (``HeadLink``), deterministic and faster than real time;
2. each HeadLink polls its driver: sends the previous frame's command, reads both encoders;
3. a marker counts as in view of a camera when it projects in front of the camera and inside
   its image, with the *true* camera (``cfg.true_cameras()``: mm / tenth-degree DH errors and
   real distortion) at the *true* motor angles;
4. the tracking controller (C++ ``TrackingController``, nominal heads as calibrated) gets the
   markers of ``--delay-frames`` frames ago (the reconstruction latency) and its commands go to
   the HeadLinks.

Fixed cameras: at their home angles, and at the best common-volume layout of ``ptmocap
coverage`` (chosen separately for >= 2 and >= 3). Occlusion by the body is not modelled here
(the studio issue's full pipeline does); the counts are of marker-frames in view.

Run: PYTHONPATH=build/<you>/python:python .venv/bin/python tools/bench/tracking_vs_fixed.py
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from ptmocap import _core
from ptmocap.config import load_studio_config
from ptmocap.coverage import CoverageOptions, compute_coverage
from ptmocap.hw import SimDrivers, open_head_links, shutdown_all
from ptmocap.sim.studio import load_motion


def serpentine(half_x: float, ys: list[float]) -> np.ndarray:
    wp = []
    for i, y in enumerate(ys):
        xs = (-half_x, half_x) if i % 2 == 0 else (half_x, -half_x)
        wp += [(xs[0], y), (xs[1], y)]
    return np.array(wp)


class WalkAlongPath:
    """The take's body motion (its own travel removed), carried along floor waypoints."""

    def __init__(self, motion, path_mm: np.ndarray, speed_mm_s: float) -> None:
        self.motion = motion
        self.duration = motion.duration_s
        t = np.linspace(0, self.duration, 400)
        c = np.nanmean(motion.positions(t), axis=1)  # (T, 3)
        ok = np.isfinite(c[:, 0])
        self.fit = [np.polyfit(t[ok], c[ok, j], 1) for j in range(2)]  # x(t), y(t) lines
        v = np.array([self.fit[0][0], self.fit[1][0]])
        self.take_heading = math.atan2(v[1], v[0])
        self.path = path_mm
        seg = np.linalg.norm(np.diff(path_mm, axis=0), axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.speed = speed_mm_s
        self.total_s = self.cum[-1] / speed_mm_s

    def positions(self, t: float) -> np.ndarray:
        tl = t % self.duration
        p = self.motion.positions(np.array([tl]))[0]  # (M, 3)
        centre = np.array([np.polyval(self.fit[0], tl), np.polyval(self.fit[1], tl), 0.0])
        rel = p - centre
        s = min(t * self.speed, self.cum[-1])
        i = min(int(np.searchsorted(self.cum, s, side="right")) - 1, len(self.path) - 2)
        d = self.path[i + 1] - self.path[i]
        heading = math.atan2(d[1], d[0]) - self.take_heading
        R = np.array(
            [
                [math.cos(heading), -math.sin(heading), 0],
                [math.sin(heading), math.cos(heading), 0],
                [0, 0, 1],
            ]
        )
        w = (s - self.cum[i]) / max(self.cum[i + 1] - self.cum[i], 1e-9)
        where = self.path[i] + w * d
        return rel @ R.T + np.array([where[0], where[1], 0.0])


def count_views(cams: list[_core.Camera], pts: np.ndarray) -> np.ndarray:
    ok = np.isfinite(pts[:, 0])
    q = np.ascontiguousarray(np.nan_to_num(pts))
    n = np.zeros(len(pts), dtype=np.int32)
    for cam in cams:
        _, valid, in_image = cam.project(q)
        n += np.asarray(valid).ravel() & np.asarray(in_image).ravel() & ok
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="studio YAML (default: packaged)")
    ap.add_argument("--speed-mm-s", type=float, default=1200.0, help="walking speed along the path")
    ap.add_argument(
        "--delay-frames",
        type=int,
        default=3,
        help="reconstruction latency in frames (markers reach the controller late)",
    )
    ap.add_argument(
        "--seconds", type=float, default=0.0, help="stop after this much (0 = whole path)"
    )
    args = ap.parse_args(argv)

    cfg = load_studio_config(args.config)
    rate = cfg.frame_rate_hz
    motion, _ = load_motion(cfg)
    w, d = cfg.studio.floor_size_mm
    path = serpentine(w / 2 - 500, list(np.linspace(-d / 2 + 500, d / 2 - 500, 5)))
    walk = WalkAlongPath(motion, path, args.speed_mm_s)
    duration = walk.total_s if args.seconds <= 0 else min(args.seconds, walk.total_s)
    n_frames = int(duration * rate)

    true_cams = [c.to_core() for c in cfg.true_cameras()]
    nominal = cfg.nominal_cameras()
    home = np.array([c.home for c in cfg.cameras])
    cov = compute_coverage(cfg, CoverageOptions(cell_mm=250.0))
    fixed_layouts = {
        "home angles": {2: home, 3: home},
        "best common volume": {k: cov.fixed_angles[k] for k in (2, 3)},
    }

    opts = _core.TrackingOptions()
    opts.latency_s = (args.delay_frames + 1) / rate  # reconstruction + one command period
    opts.search_min_mm = np.array([-w / 2, -d / 2])
    opts.search_max_mm = np.array([w / 2, d / 2])
    ctl = _core.TrackingController([c.head for c in nominal], home, opts)

    lines: list[str] = []
    t_wall = time.perf_counter()
    counts_track = []
    counts_fixed = {name: {2: [], 3: []} for name in fixed_layouts}
    history: list[np.ndarray] = []
    with SimDrivers(cfg, realtime=False) as sims:
        links = open_head_links(cfg, sims, log=lines.append, stamp_with_poll_time=True)
        for k in range(n_frames):
            t_ns = int(round(k * 1e9 / rate))
            sims.advance_to(t_ns)
            measured = np.full((len(links), 2), np.nan)
            for i, link in enumerate(links):
                link.poll(t_ns)
                s = link.latest_sample()
                if s is not None:
                    measured[i] = (s.pan_rad, s.tilt_rad)
            pts = walk.positions(k / rate)
            history.append(pts)
            ok = np.isfinite(pts[:, 0])
            # Visibility with the true cameras at the true motor angles.
            for cam, cid in zip(true_cams, (c.id for c in cfg.cameras)):
                srv = sims.servers[cid]
                cam.set_angles(
                    srv.true_angle_rad(_core.Axis.PAN), srv.true_angle_rad(_core.Axis.TILT)
                )
            counts_track.append(count_views(true_cams, pts)[ok])
            for name, layout in fixed_layouts.items():
                for kk in (2, 3):
                    for cam, (p, t) in zip(true_cams, layout[kk]):
                        cam.set_angles(float(p), float(t))
                    counts_fixed[name][kk].append(count_views(true_cams, pts)[ok])
            seen = history[max(0, k - args.delay_frames)]
            cmds = ctl.update(np.ascontiguousarray(seen), t_ns, measured)
            for link, c in zip(links, cmds):
                link.command(c.pan_rad, c.tilt_rad)
        shutdown_all(links)
        requests = sum(s.num_requests for s in sims.servers.values())
    wall = time.perf_counter() - t_wall
    track = np.concatenate(counts_track)

    def frac(a: np.ndarray, k: int) -> float:
        return 100.0 * float((a >= k).mean())

    print(
        f"tracking vs fixed: {cfg.studio.name}, {len(true_cams)} true cameras, default take "
        f"along a {walk.cum[-1] / 1000:.1f} m serpentine at {args.speed_mm_s / 1000:.1f} m/s"
    )
    print(
        f"  {n_frames} frames ({duration:.1f} s at {rate:g} Hz), {track.size} marker-frames; "
        f"closed loop through Modbus TCP (lock-step simulated drivers, {requests} requests), "
        f"{wall:.1f} s wall"
    )
    print(
        f"  controller latency {1e3 * opts.latency_s:.1f} ms ({args.delay_frames} frames "
        f"reconstruction + 1 command period); in view = in front and inside the image, "
        f"no body occlusion"
    )
    print(f"  {'cameras':<34} {'>=2 cameras':>12} {'>=3 cameras':>12}")
    for name in fixed_layouts:
        a2 = np.concatenate(counts_fixed[name][2])
        a3 = np.concatenate(counts_fixed[name][3])
        print(f"  {'fixed, ' + name:<34} {frac(a2, 2):11.1f}% {frac(a3, 3):11.1f}%")
    print(f"  {'pan-tilt tracking':<34} {frac(track, 2):11.1f}% {frac(track, 3):11.1f}%")
    goal = "met" if frac(track, 2) >= 95 and frac(track, 3) >= 95 else "NOT met"
    print(f"  goal >= 95% with tracking: {goal}")
    log = ctl.log()
    err = np.abs(log["commanded_rad"] - log["measured_rad"])
    print(
        f"  logged {len(log['timestamp_ns'])} commanded/measured pairs; median |commanded - "
        f"measured| {np.degrees(np.nanmedian(err)):.2f} deg, p99 "
        f"{np.degrees(np.nanpercentile(err, 99)):.2f} deg"
    )
    faults = [line for line in lines if "pose unknown" in line]
    recovered = sum("known again" in line for line in lines)
    print(
        f"  hw faults during the run: {len(faults)} (each logged once; {recovered} recovered)"
        + ("" if not faults else "; first:")
    )
    for line in faults[:3]:
        print(f"    {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
