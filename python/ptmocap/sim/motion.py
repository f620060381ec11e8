"""Marker motion for the simulated studio: a real take resampled to the camera frame rate with
a smooth spline, and placed on the floor (in place, or carried along a path).

Resampling never invents data: each marker's trajectory is split into *runs* of consecutive
present samples, and each run gets its own C2 cubic interpolating spline (``scipy``'s
``CubicSpline``, not-a-knot ends; a run of 2 or 3 samples is interpolated linearly or
quadratically, a run of 1 sample is dropped). A position at time t exists only when t lies
within a run, ``t_first <= t <= t_last``; everywhere else (gaps, before the first and after the
last sample) the position is NaN, so the marker is not rendered.

Times are seconds from the first sample used (after ``trim_empty`` and ``start_s``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline

from ..errors import ConfigError
from ..io import Take

__all__ = [
    "MotionSource",
    "ResampledTake",
    "PlacedMotion",
    "Placement",
    "marker_runs",
    "resample_take",
    "to_z_up",
]


class MotionSource(Protocol):
    """Anything the studio can film: labels and positions at times."""

    labels: list[str]

    @property
    def duration_s(self) -> float: ...

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        """(T, M, 3) mm world positions at the times (s); NaN = not present."""
        ...


def marker_runs(present: np.ndarray) -> list[tuple[int, int]]:
    """Runs [start, stop) of consecutive True values of a 1-D boolean array."""
    p = np.concatenate([[False], np.asarray(present, dtype=bool), [False]])
    d = np.diff(p.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def to_z_up(points: np.ndarray, up_axis: str) -> np.ndarray:
    """Rotates Y-up data (x forward, y up, z right: OpenSim TRC) into the Z-up world frame
    (x, y, z) -> (x, -z, y), a proper rotation; Z-up data is returned unchanged."""
    if up_axis == "z":
        return points
    if up_axis != "y":
        raise ValueError(f"up_axis must be 'z' or 'y', got {up_axis!r}")
    out = np.empty_like(points)
    out[..., 0] = points[..., 0]
    out[..., 1] = -points[..., 2]
    out[..., 2] = points[..., 1]
    return out


class ResampledTake:
    """A take's markers as per-run splines; ``positions(t)`` evaluates them (NaN in gaps).

    Parameters
    ----------
    take : Take
        The recording (``points`` (F, M, 3) mm, NaN = missing).
    markers : sequence of str, optional
        Labels to keep, in this order (default: all).
    up_axis : {"z", "y"}
        The take's vertical axis; Y-up data is rotated to Z-up.
    trim_empty : bool
        Start at the first frame in which any kept marker is present (and end at the last).
    start_s : float
        Seconds of the (trimmed) take to skip.
    """

    def __init__(self, take: Take, markers: Sequence[str] | None = None, up_axis: str = "z",
                 trim_empty: bool = True, start_s: float = 0.0) -> None:
        names = list(take.labels) if markers is None else list(markers)
        missing = [n for n in names if n not in take.labels]
        if missing:
            raise ValueError(f"markers {missing} are not in the take (it has {take.labels})")
        if len(set(names)) != len(names):
            raise ValueError("markers lists a name twice")
        idx = [take.labels.index(n) for n in names]
        pts = to_z_up(take.points[:, idx, :], up_axis)
        present = np.isfinite(pts).all(axis=2)
        first, last = 0, pts.shape[0] - 1
        if trim_empty:
            any_present = np.flatnonzero(present.any(axis=1))
            if any_present.size == 0:
                raise ValueError("the take has no present marker in any frame")
            first, last = int(any_present[0]), int(any_present[-1])
        first += int(math.ceil(start_s * take.rate - 1e-9))
        if first > last:
            raise ValueError(f"start_s {start_s} s skips the whole take "
                             f"({(last + 1) / take.rate:.3f} s)")
        self.labels: list[str] = names
        self.rate: float = take.rate
        self.source_first_frame: int = take.first_frame + first
        self.samples: np.ndarray = pts[first:last + 1]  # (F, M, 3) mm, Z up
        self._present = present[first:last + 1]
        self._runs: list[list[tuple[float, float, object]]] = []
        for m in range(len(names)):
            runs = []
            for a, b in marker_runs(self._present[:, m]):
                n = b - a
                if n < 2:
                    continue
                t = np.arange(a, b) / self.rate
                y = self.samples[a:b, m, :]
                if n >= 4:
                    spline = CubicSpline(t, y, axis=0, bc_type="not-a-knot")
                else:
                    spline = make_interp_spline(t, y, k=n - 1, axis=0)
                runs.append((float(t[0]), float(t[-1]), spline))
            self._runs.append(runs)

    @property
    def num_markers(self) -> int:
        return len(self.labels)

    @property
    def duration_s(self) -> float:
        """Time of the last sample (s from the first)."""
        return (self.samples.shape[0] - 1) / self.rate

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        """(T, M, 3) mm at ``times_s`` (s); NaN outside every run of a marker."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        out = np.full((t.size, self.num_markers, 3), np.nan)
        eps = 1e-9
        for m, runs in enumerate(self._runs):
            for t0, t1, spline in runs:
                sel = (t >= t0 - eps) & (t <= t1 + eps)
                if sel.any():
                    out[sel, m, :] = spline(np.clip(t[sel], t0, t1))  # type: ignore[operator]
        return out

    def present(self, times_s: np.ndarray) -> np.ndarray:
        """(T, M) bool: whether each marker has a position at the times."""
        return np.isfinite(self.positions(times_s)[..., 0])


def resample_take(take: Take, rate_hz: float, **kwargs) -> Take:
    """The take resampled to ``rate_hz`` (a new :class:`Take`; gaps stay gaps).

    Keyword arguments are those of :class:`ResampledTake`.
    """
    r = ResampledTake(take, **kwargs)
    n = int(math.floor(r.duration_s * rate_hz + 1e-9)) + 1
    pts = r.positions(np.arange(n) / rate_hz)
    return Take(points=pts, labels=list(r.labels), rate=rate_hz, first_frame=1,
                metadata={"resampled_from": take.rate, "source_first_frame": r.source_first_frame})


@dataclass
class Placement:
    """Where the motion happens on the floor.

    The take's floor position (mean x, y of every present sample) is moved to the floor centre
    when ``recentre``; the take is turned by ``yaw_deg`` about the vertical through that centre,
    then translated by ``offset_mm``; with ``path_mm`` (``placement: path``) it is carried
    along the polyline of floor waypoints [x, y] at ``path_speed_mm_s`` (the translation at
    time t is the point reached on the path; it stops at the last waypoint).
    """

    recentre: bool = True
    yaw_deg: float = 0.0
    offset_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    path_mm: np.ndarray | None = None  # (K, 2)
    path_speed_mm_s: float = 1000.0

    def path_translation(self, times_s: np.ndarray) -> np.ndarray:
        """(T, 3) translation along the path at the times (zeros without a path)."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        out = np.zeros((t.size, 3))
        if self.path_mm is None or len(self.path_mm) == 0:
            return out
        wp = np.asarray(self.path_mm, dtype=np.float64).reshape(-1, 2)
        if len(wp) == 1:
            out[:, :2] = wp[0]
            return out
        seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.clip(t * self.path_speed_mm_s, 0.0, cum[-1])
        out[:, 0] = np.interp(s, cum, wp[:, 0])
        out[:, 1] = np.interp(s, cum, wp[:, 1])
        return out


class PlacedMotion:
    """A motion source with a :class:`Placement` applied."""

    def __init__(self, source: MotionSource, placement: Placement,
                 centre_mm: np.ndarray | None = None) -> None:
        self.source = source
        self.placement = placement
        self.labels = list(source.labels)
        if centre_mm is None:
            samples = getattr(source, "samples", None)
            if samples is None:
                samples = source.positions(np.linspace(0.0, source.duration_s, 200))
            centre_mm = np.nanmean(samples.reshape(-1, 3), axis=0)
        c = np.array([centre_mm[0], centre_mm[1], 0.0])
        self.centre_mm = c
        yaw = math.radians(placement.yaw_deg)
        self._R = np.array([[math.cos(yaw), -math.sin(yaw), 0.0],
                            [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        target = np.zeros(3) if placement.recentre else c
        self._t = target + np.asarray(placement.offset_mm, dtype=np.float64)

    @property
    def duration_s(self) -> float:
        return self.source.duration_s

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        p = self.source.positions(t)
        out = (p - self.centre_mm) @ self._R.T + self._t
        out += self.placement.path_translation(t)[:, None, :]
        return out


def placement_from_config(m) -> Placement:  # m: config.SimMotionConfig
    """The :class:`Placement` of a ``simulation.motion`` section."""
    path = None
    if m.placement == "path":
        if len(m.path_mm) < 2:
            raise ConfigError("simulation.motion.path_mm",
                              "placement 'path' needs at least two [x, y] waypoints")
        for i, w in enumerate(m.path_mm):
            if len(w) != 2:
                raise ConfigError(f"simulation.motion.path_mm[{i}]",
                                  f"expected [x, y] in mm, got {w}")
        path = np.asarray(m.path_mm, dtype=np.float64)
    return Placement(recentre=m.recentre, yaw_deg=m.yaw_deg, offset_mm=tuple(m.offset_mm),
                     path_mm=path, path_speed_mm_s=m.path_speed_mm_s)
