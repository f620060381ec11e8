"""Procedural scenes for benchmarks: random rigid polyhedra moving smoothly, plus distractors.

A thin layer over ``ptmocap._core.PolyhedraScene`` (``cpp/ptm/sim/scene.h``, which documents
the model): ``num_bodies`` rigid marker sets (given shapes, or random asymmetric ones: no two
inter-marker distances within ``min_distance_gap_mm`` of each other, so that the polyhedra
search of Kurihara et al. 2002, sec. 3.2, has a unique answer) and ``num_distractors`` single
markers, every one moving smoothly (sums of sinusoids for the centre and the rotation vector)
inside ``volume_mm``. Positions are closed form at any time, so the scene is a
:class:`~ptmocap.sim.motion.MotionSource` without gaps. Labels are ``B<i>_M<j>`` for body
markers and ``D<i>`` for distractors.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import _core
from ..io import Take

__all__ = ["PolyhedraScene", "random_polyhedron"]


def random_polyhedron(seed: int, num_markers: int, size_mm: float = 200.0,
                      min_separation_mm: float = 40.0, min_distance_gap_mm: float = 6.0,
                      max_tries: int = 10000) -> np.ndarray:
    """(K, 3) marker positions in the body frame (centred, mm), asymmetric: no two markers closer
    than ``min_separation_mm``, all pairwise distances at least ``min_distance_gap_mm`` apart.
    Raises ValueError when no such set is found."""
    if num_markers < 3:
        raise ValueError(f"a polyhedron needs >= 3 markers, got {num_markers}")
    return np.asarray(_core.random_polyhedron(int(seed), int(num_markers), size_mm,
                                              min_separation_mm, min_distance_gap_mm, max_tries))


class PolyhedraScene:
    """Random rigid polyhedra with smooth random motion and distractor markers.

    Parameters
    ----------
    num_bodies : int
        Number of random bodies (ignored when ``shapes`` is given).
    markers_per_body : int or (lo, hi)
        Markers of each random body (inclusive range, >= 3).
    shapes : sequence of (K, 3) arrays, optional
        Body-frame marker positions (mm) of given shapes instead of random ones.
    num_distractors : int
        Single markers moving independently (real reflective markers that belong to no body).
    volume_mm : ((x0, x1), (y0, y1), (z0, z1))
        Box the body centres stay in.
    size_mm, min_separation_mm, min_distance_gap_mm : float
        Extent of a random body and its asymmetry requirements.
    frequency_hz : (lo, hi)
        Frequencies of the motion harmonics.
    max_angle_rad : float
        Bound of the rotation vector's components.
    num_harmonics : int
    duration_s : float
        Length of the scene (defined at any time; this bounds ``SimulatedStudio.frames``).
    seed : int
    """

    def __init__(self, num_bodies: int = 8, markers_per_body: int | tuple[int, int] = (4, 6),
                 shapes: Sequence[np.ndarray] | None = None, num_distractors: int = 4,
                 volume_mm: Sequence[Sequence[float]] = ((-1500, 1500), (-1500, 1500),
                                                         (200, 1800)),
                 size_mm: float = 220.0, min_separation_mm: float = 40.0,
                 min_distance_gap_mm: float = 6.0, frequency_hz: tuple[float, float] = (0.1, 0.6),
                 max_angle_rad: float = 1.5, num_harmonics: int = 3,
                 duration_s: float = 10.0, seed: int = 0) -> None:
        vol = np.asarray(volume_mm, dtype=np.float64)
        if vol.shape != (3, 2) or np.any(vol[:, 1] <= vol[:, 0]):
            raise ValueError(f"volume_mm must be ((x0, x1), (y0, y1), (z0, z1)) with x0 < x1, "
                             f"got {volume_mm}")
        lo, hi = ((markers_per_body, markers_per_body) if isinstance(markers_per_body, int)
                  else markers_per_body)
        o = _core.PolyhedraSceneOptions()
        o.num_bodies = int(num_bodies)
        o.min_markers_per_body, o.max_markers_per_body = int(lo), int(hi)
        o.num_distractors = int(num_distractors)
        o.volume_min_mm, o.volume_max_mm = vol[:, 0].copy(), vol[:, 1].copy()
        o.size_mm = size_mm
        o.min_separation_mm = min_separation_mm
        o.min_distance_gap_mm = min_distance_gap_mm
        o.min_frequency_hz, o.max_frequency_hz = frequency_hz
        o.max_angle_rad = max_angle_rad
        o.num_harmonics = int(num_harmonics)
        o.seed = int(seed) & 0xFFFFFFFFFFFFFFFF
        given = [np.ascontiguousarray(np.asarray(s, dtype=np.float64).reshape(-1, 3))
                 for s in (shapes or [])]
        self._scene = _core.PolyhedraScene(o, given)
        self.duration_s_ = float(duration_s)
        self.labels: list[str] = list(self._scene.labels)
        #: (M,) body index of each marker, -1 for distractors.
        self.body_of_marker = np.asarray(self._scene.body_of_marker)
        #: Body-frame shapes, (K, 3) mm each.
        self.shapes = [np.asarray(s) for s in self._scene.shapes]

    @property
    def duration_s(self) -> float:
        return self.duration_s_

    def positions(self, times_s: np.ndarray) -> np.ndarray:
        """(T, M, 3) mm world positions."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        return self._scene.positions(t)

    def world_from_body(self, times_s: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per body the (T, 3, 3) rotations and (T, 3) translations (ground-truth poses)."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        return [self._scene.world_from_body(b, t) for b in range(len(self.shapes))]

    def to_take(self, rate_hz: float, num_frames: int | None = None) -> Take:
        """The scene sampled at ``rate_hz`` as a :class:`Take`."""
        n = num_frames if num_frames is not None else int(self.duration_s * rate_hz) + 1
        return Take(points=self.positions(np.arange(n) / rate_hz), labels=list(self.labels),
                    rate=rate_hz, metadata={"source": "PolyhedraScene"})
