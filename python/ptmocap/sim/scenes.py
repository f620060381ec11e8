"""Procedural scenes for benchmarks: random rigid polyhedra moving smoothly, plus distractors.

A :class:`PolyhedraScene` holds ``num_bodies`` rigid marker sets (given shapes, or random
asymmetric ones: no two inter-marker distances within ``min_distance_gap_mm`` of each other, so
that the polyhedra search of Kurihara et al. 2002, sec. 3.2, has a unique answer) and
``num_distractors`` single markers. Every body moves with a smooth random motion: its centre and
its rotation vector are sums of ``num_harmonics`` sinusoids with random frequencies in
``frequency_hz`` and random phases, the centre kept inside ``volume_mm``. Positions at any time
are closed-form, so the scene is a :class:`~ptmocap.sim.motion.MotionSource` without gaps.
Labels are ``B<i>_M<j>`` for body markers and ``D<i>`` for distractors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..io import Take

__all__ = ["PolyhedraScene", "random_polyhedron"]


def random_polyhedron(rng: np.random.Generator, num_markers: int, size_mm: float = 200.0,
                      min_separation_mm: float = 40.0, min_distance_gap_mm: float = 6.0,
                      max_tries: int = 10000) -> np.ndarray:
    """(K, 3) marker positions in the body frame (centred), asymmetric: all pairwise distances
    differ by at least ``min_distance_gap_mm`` and no two markers are closer than
    ``min_separation_mm``. Raises ValueError when no such set is found."""
    if num_markers < 3:
        raise ValueError(f"a polyhedron needs >= 3 markers, got {num_markers}")
    for _ in range(max_tries):
        p = rng.uniform(-0.5 * size_mm, 0.5 * size_mm, size=(num_markers, 3))
        d = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(num_markers, 1)]
        if d.min() < min_separation_mm:
            continue
        ds = np.sort(d)
        if np.diff(ds).min(initial=np.inf) < min_distance_gap_mm:
            continue
        return p - p.mean(axis=0)
    raise ValueError(f"no asymmetric {num_markers}-marker polyhedron of size {size_mm} mm found "
                     f"in {max_tries} tries (relax min_distance_gap_mm)")


def _rotation(aa: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotation matrices of (T, 3) angle-axis vectors (Rodrigues)."""
    th = np.linalg.norm(aa, axis=1)
    k = np.where(th[:, None] > 1e-12, aa / np.maximum(th, 1e-300)[:, None], 0.0)
    K = np.zeros((aa.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


@dataclass
class _Trajectory:
    centre: np.ndarray  # (3,)
    amp: np.ndarray  # (H, 3)
    freq: np.ndarray  # (H, 3) Hz
    phase: np.ndarray  # (H, 3)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        arg = 2 * np.pi * self.freq[None] * t[:, None, None] + self.phase[None]
        return self.centre + (self.amp[None] * np.sin(arg)).sum(axis=1)


class PolyhedraScene:
    """Random rigid polyhedra with smooth random motion and distractor markers.

    Parameters
    ----------
    num_bodies : int
        Number of rigid bodies (ignored when ``shapes`` is given).
    markers_per_body : int or (lo, hi)
        Markers of each random body (inclusive range).
    shapes : sequence of (K, 3) arrays, optional
        Body-frame marker positions (mm) of given shapes instead of random ones.
    num_distractors : int
        Single markers moving independently (ghost-like but real reflective markers).
    volume_mm : ((x0, x1), (y0, y1), (z0, z1))
        Box the body centres stay in.
    size_mm : float
        Extent of a random body.
    frequency_hz : (lo, hi)
        Frequencies of the motion harmonics.
    max_angle_rad : float
        Amplitude bound of the rotation vector.
    duration_s : float
        Length of the scene (it is defined at any time; this bounds ``frames``).
    seed : int
    """

    def __init__(self, num_bodies: int = 8, markers_per_body: int | tuple[int, int] = (4, 6),
                 shapes: Sequence[np.ndarray] | None = None, num_distractors: int = 4,
                 volume_mm: Sequence[Sequence[float]] = ((-1500, 1500), (-1500, 1500),
                                                         (200, 1800)),
                 size_mm: float = 220.0, frequency_hz: tuple[float, float] = (0.1, 0.6),
                 max_angle_rad: float = 1.5, num_harmonics: int = 3,
                 duration_s: float = 10.0, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        vol = np.asarray(volume_mm, dtype=np.float64).reshape(3, 2)
        if np.any(vol[:, 1] <= vol[:, 0]):
            raise ValueError(f"volume_mm must be ((x0, x1), (y0, y1), (z0, z1)) with x0 < x1, "
                             f"got {volume_mm}")
        if shapes is None:
            lo, hi = ((markers_per_body, markers_per_body) if isinstance(markers_per_body, int)
                      else markers_per_body)
            shapes = [random_polyhedron(rng, int(rng.integers(lo, hi + 1)), size_mm)
                      for _ in range(num_bodies)]
        self.shapes = [np.asarray(s, dtype=np.float64).reshape(-1, 3) for s in shapes]
        self.duration_s_ = float(duration_s)
        half = 0.5 * (vol[:, 1] - vol[:, 0])
        mid = 0.5 * (vol[:, 1] + vol[:, 0])

        def traj(amp_scale: np.ndarray) -> _Trajectory:
            a = rng.uniform(0.3, 1.0, (num_harmonics, 3))
            a = a / a.sum(axis=0) * amp_scale  # sum of amplitudes = bound: stays inside
            c = mid + rng.uniform(-0.1, 0.1, 3) * half
            return _Trajectory(c, a * rng.uniform(0.6, 0.9),
                               rng.uniform(*frequency_hz, (num_harmonics, 3)),
                               rng.uniform(0, 2 * np.pi, (num_harmonics, 3)))

        self._centre = [traj(half) for _ in self.shapes]
        self._rot = [_Trajectory(np.zeros(3), rng.uniform(0.3, 1.0, (num_harmonics, 3)) *
                                 max_angle_rad / num_harmonics,
                                 rng.uniform(*frequency_hz, (num_harmonics, 3)),
                                 rng.uniform(0, 2 * np.pi, (num_harmonics, 3)))
                     for _ in self.shapes]
        self._distractors = [traj(half) for _ in range(num_distractors)]
        self.labels = [f"B{i}_M{j}" for i, s in enumerate(self.shapes) for j in range(len(s))]
        self.labels += [f"D{i}" for i in range(num_distractors)]
        #: (M,) body index of each marker, -1 for distractors.
        self.body_of_marker = np.array([i for i, s in enumerate(self.shapes) for _ in s] +
                                       [-1] * num_distractors)

    @property
    def duration_s(self) -> float:
        return self.duration_s_

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        """(T, M, 3) mm world positions."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        out = []
        for shape, c, r in zip(self.shapes, self._centre, self._rot):
            R = _rotation(r(t))
            out.append(np.einsum("tij,kj->tki", R, shape) + c(t)[:, None, :])
        for d in self._distractors:
            out.append(d(t)[:, None, :])
        return np.concatenate(out, axis=1) if out else np.zeros((t.size, 0, 3))

    def world_from_body(self, times_s: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per body the (T, 3, 3) rotations and (T, 3) translations (ground truth poses)."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        return [(_rotation(r(t)), c(t)) for c, r in zip(self._centre, self._rot)]

    def to_take(self, rate_hz: float, num_frames: int | None = None) -> Take:
        """The scene sampled at ``rate_hz`` as a :class:`Take`."""
        n = num_frames if num_frames is not None else int(self.duration_s * rate_hz) + 1
        return Take(points=self.positions(np.arange(n) / rate_hz), labels=list(self.labels),
                    rate=rate_hz, metadata={"source": "PolyhedraScene"})
