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
   its image (and, in the second count, its line of sight misses the body's capsules), with the
   *true* camera (``cfg.true_cameras()``: mm / tenth-degree DH errors and
   real distortion) at the *true* motor angles;
4. the tracking controller (C++ ``TrackingController``, nominal heads as calibrated) gets the
   markers of ``--delay-frames`` frames ago (the reconstruction latency) and its commands go to
   the HeadLinks.

Fixed cameras: at their home angles, and at the best common-volume layout of ``ptmocap
coverage`` (chosen separately for >= 2 and >= 3). Counted twice: marker-frames in view, and in
view and not hidden by the body (the simulator's capsules and rules, in numpy here); marker-on-
marker occlusion, extraction and correspondence belong to the studio pipeline (issue 8).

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


def _in_view(cams: list[_core.Camera], q: np.ndarray, ok: np.ndarray) -> np.ndarray:
    rows = []
    for cam in cams:
        _, valid, in_image = cam.project(q)
        rows.append(np.asarray(valid).ravel() & np.asarray(in_image).ravel() & ok)
    return np.array(rows)


def count_views(
    cams: list[_core.Camera], pts: np.ndarray, occlusion: BodyOcclusion
) -> dict[bool, np.ndarray]:
    """Cameras that see each marker: {False: in view (in front, inside the image), True: in view
    and not hidden by the body}."""
    ok = np.isfinite(pts[:, 0])
    seen = _in_view(cams, np.ascontiguousarray(np.nan_to_num(pts)), ok)  # (C, M)
    eyes = np.array([np.asarray(cam.center) for cam in cams])
    return {False: seen.sum(axis=0), True: (seen & occlusion.visible(eyes, pts)).sum(axis=0)}


def _segment_distance2(p0, p1, q0, q1):
    """Squared distances between segments [p0, p1] and [q0, q1], broadcast over leading axes
    (Ericson, Real-Time Collision Detection 5.1.9; the same rule as ptm::sim occlusion)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
        s = np.where(t < 0, np.where(a > 1e-12, np.clip(-c / a, 0, 1), 0.0), s)
        s = np.where(t > 1, np.where(a > 1e-12, np.clip((b - c) / a, 0, 1), 0.0), s)
    t = np.clip(t, 0, 1)
    diff = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.einsum("...i,...i", diff, diff)


class BodyOcclusion:
    """Markers hidden from the cameras by the body's capsules (ptm::sim occlusion rules: a line of
    sight passing within a capsule's radius hides the marker, except the capsule's own end markers
    and markers inside the capsule). Vectorised over cameras, capsules and markers."""

    def __init__(self, labels: list[str], capsules) -> None:
        self.caps = [
            ([labels.index(n) for n in a], [labels.index(n) for n in b], r) for a, b, r in capsules
        ]
        m = len(labels)
        self.own = np.zeros((len(self.caps), m), dtype=bool)  # (K, M) end markers of capsule k
        for k, (ia, ib, _) in enumerate(self.caps):
            self.own[k, ia + ib] = True
        self.radius2 = np.array([r * r for _, _, r in self.caps])

    def _ends(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ok = np.isfinite(pts[:, 0])
        a = np.full((len(self.caps), 3), np.nan)
        b = np.full((len(self.caps), 3), np.nan)
        for k, (ia, ib, _) in enumerate(self.caps):
            pa, pb = pts[ia][ok[ia]], pts[ib][ok[ib]]
            if len(pa) and len(pb):
                a[k], b[k] = pa.mean(axis=0), pb.mean(axis=0)
        return a, b, np.isfinite(a[:, 0])

    def visible(self, eyes: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """(C, M): marker m not hidden from eye c (False for missing markers)."""
        ok = np.isfinite(pts[:, 0])
        a, b, placed = self._ends(pts)
        a, b, own, r2 = a[placed], b[placed], self.own[placed], self.radius2[placed]
        if len(a) == 0:
            return np.broadcast_to(ok, (len(eyes), len(pts))).copy()
        p = np.nan_to_num(pts)[None, None, :, :]  # (1, 1, M, 3)
        e = eyes[:, None, None, :]  # (C, 1, 1, 3)
        A, B = a[None, :, None, :], b[None, :, None, :]  # (1, K, 1, 3)
        shape = (len(eyes), len(a), len(pts), 3)
        d2 = _segment_distance2(*(np.broadcast_to(x, shape) for x in (e, p, A, B)))
        inside = _segment_distance2(
            *(np.broadcast_to(x, shape[1:]) for x in (p[0], p[0], A[0], B[0]))
        )
        hides = (d2 < r2[None, :, None]) & ~own[None] & ~(inside < r2[:, None])[None]
        return ok[None, :] & ~hides.any(axis=1)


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
    motion, capsules = load_motion(cfg)
    occlusion = BodyOcclusion(list(motion.labels), capsules)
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
    # (occluded?) -> counts
    counts_track = {False: [], True: []}
    counts_fixed = {
        (name, kk, occ): [] for name in fixed_layouts for kk in (2, 3) for occ in (False, True)
    }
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
            views = count_views(true_cams, pts, occlusion)
            for occ in (False, True):
                counts_track[occ].append(views[occ][ok])
            for name, layout in fixed_layouts.items():
                for kk in (2, 3):
                    for cam, (p, t) in zip(true_cams, layout[kk]):
                        cam.set_angles(float(p), float(t))
                    views = count_views(true_cams, pts, occlusion)
                    for occ in (False, True):
                        counts_fixed[(name, kk, occ)].append(views[occ][ok])
            seen = history[max(0, k - args.delay_frames)]
            cmds = ctl.update(np.ascontiguousarray(seen), t_ns, measured)
            for link, c in zip(links, cmds):
                link.command(c.pan_rad, c.tilt_rad)
        shutdown_all(links)
        requests = sum(s.num_requests for s in sims.servers.values())
    wall = time.perf_counter() - t_wall
    track = {occ: np.concatenate(v) for occ, v in counts_track.items()}

    def frac(a: np.ndarray, k: int) -> float:
        return 100.0 * float((a >= k).mean())

    print(
        f"tracking vs fixed: {cfg.studio.name}, {len(true_cams)} true cameras, default take "
        f"along a {walk.cum[-1] / 1000:.1f} m serpentine at {args.speed_mm_s / 1000:.1f} m/s"
    )
    print(
        f"  {n_frames} frames ({duration:.1f} s at {rate:g} Hz), {track[False].size} "
        f"marker-frames; "
        f"closed loop through Modbus TCP (lock-step simulated drivers, {requests} requests), "
        f"{wall:.1f} s wall"
    )
    print(
        f"  controller latency {1e3 * opts.latency_s:.1f} ms ({args.delay_frames} frames "
        f"reconstruction + 1 command period)"
    )
    print(
        "  in view = in front and inside the image; + body = and not hidden by the body's capsules"
    )
    print(
        f"  {'cameras':<30} {'>=2 in view':>12} {'>=3 in view':>12} {'>=2 + body':>12} "
        f"{'>=3 + body':>12}"
    )
    for name in fixed_layouts:
        row = [
            frac(np.concatenate(counts_fixed[(name, kk, occ)]), kk)
            for occ in (False, True)
            for kk in (2, 3)
        ]
        print(f"  {'fixed, ' + name:<30} " + " ".join(f"{v:11.1f}%" for v in row))
    row = [frac(track[occ], kk) for occ in (False, True) for kk in (2, 3)]
    print(f"  {'pan-tilt tracking':<30} " + " ".join(f"{v:11.1f}%" for v in row))
    goal = "met" if min(row) >= 95 else "NOT met"
    print(f"  goal >= 95% with tracking: {goal} (lowest {min(row):.1f}%)")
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
