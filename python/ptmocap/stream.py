"""Streaming to existing motion-capture clients over the Qualisys (QTM) real-time protocol.

The server is C++ (:class:`ptmocap._core.StreamServer`, ``cpp/ptm/stream/``); the realtime studio
publishes into it directly. This module adds what Python callers need around it: picking the
physical markers of a recorded take, rigid-body poses for the parts of a marker set by a
least-squares (Kabsch) fit, the links between markers, and :class:`TakePublisher`, which plays a
take into a server at its frame rate (for tests, demos and ``ptmocap view`` without a studio).

Conventions: positions in mm; rotations are ``world_from_body`` 3x3 (``x_world = R @ x_body + t``);
missing markers and untracked bodies are NaN. See ``docs/streaming.md`` for the protocol subset.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .io import Take

__all__ = [
    "CLUSTER_PARTS",
    "DEFAULT_PARTS",
    "PLUG_IN_GAIT_PARTS",
    "BodyTrack",
    "TakePublisher",
    "fit_bodies",
    "links_for_parts",
    "make_server",
    "physical_labels",
    "unlabeled_labels",
]

#: Rigid-ish parts of the Plug-in Gait marker set (three or more markers each), used to give a
#: recorded take rigid bodies for the 6D components. Only groups whose markers exist are used.
PLUG_IN_GAIT_PARTS: dict[str, tuple[str, ...]] = {
    "head": ("LFHD", "RFHD", "LBHD", "RBHD"),
    "thorax": ("C7", "T10", "CLAV", "STRN", "RBAK"),
    "pelvis": ("LASI", "RASI", "LPSI", "RPSI", "SACR"),
    "l_upperarm": ("LSHO", "LUPA", "LELB"),
    "l_forearm": ("LELB", "LFRM", "LWRA", "LWRB"),
    "r_upperarm": ("RSHO", "RUPA", "RELB"),
    "r_forearm": ("RELB", "RFRM", "RWRA", "RWRB"),
    "l_thigh": ("LASI", "LTHI", "LKNE"),
    "l_shank": ("LKNE", "LTIB", "LANK"),
    "l_foot": ("LANK", "LHEE", "LTOE"),
    "r_thigh": ("RASI", "RTHI", "RKNE"),
    "r_shank": ("RKNE", "RTIB", "RANK"),
    "r_foot": ("RANK", "RHEE", "RTOE"),
}

#: Technical marker clusters (three markers on a plate) as in the OpenSim gait takes.
CLUSTER_PARTS: dict[str, tuple[str, ...]] = {
    "r_thigh_cluster": ("RTH1", "RTH2", "RTH3"),
    "l_thigh_cluster": ("LTH1", "LTH2", "LTH3"),
    "r_shank_cluster": ("RTB1", "RTB2", "RTB3"),
    "l_shank_cluster": ("LTB1", "LTB2", "LTB3"),
    "r_foot_cluster": ("RCAL", "RMT1", "RMT2"),
    "l_foot_cluster": ("LCAL", "LMT1", "LMT2"),
}

#: The parts :func:`fit_bodies` looks for by default (groups a take lacks are skipped).
DEFAULT_PARTS: dict[str, tuple[str, ...]] = {**PLUG_IN_GAIT_PARTS, **CLUSTER_PARTS}

_COMPUTED = re.compile(
    r"(angle|force|moment|power|grf|centreofmass|centerofmass|jc$|_jc|^\*)", re.I
)


def unlabeled_labels(take: Take) -> list[str]:
    """Trajectories the capture software left unnamed (``*12``) that have data."""
    vis = take.visible().any(axis=0)
    return [n for i, n in enumerate(take.labels) if n.startswith("*") and vis[i]]


def physical_labels(take: Take) -> list[str]:
    """Labels of real markers with data: drops unnamed ``*NNN`` trajectories, joint centres,
    angle/force/moment/power channels and Plug-in Gait segment axes (``PELO PELA PELL PELP``)."""
    names = set(take.labels)
    vis = take.visible().any(axis=0)
    out = []
    for i, n in enumerate(take.labels):
        if not vis[i] or _COMPUTED.search(n):
            continue
        if len(n) == 4 and n[-1] in "OALP" and all(n[:3] + s in names for s in "OALP"):
            continue  # segment origin/anterior/lateral/proximal axis points
        out.append(n)
    return out


@dataclass
class BodyTrack:
    """One rigid body fitted through a recorded take.

    ``points_in_body`` (K, 3) mm: the markers in the body frame (origin at their centroid, axes
    of the world at the reference frame); ``positions`` (F, 3) mm, ``rotations`` (F, 3, 3)
    world_from_body, ``residuals`` (F,) RMS mm; NaN where fewer than 3 markers are visible.
    """

    name: str
    labels: list[str]
    points_in_body: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    residuals: np.ndarray


def _kabsch(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """R, t minimising |dst - (R src + t)|^2 over proper rotations; RMS residual."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    h = (src - cs).T @ (dst - cd)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = cd - r @ cs
    res = dst - (src @ r.T + t)
    return r, t, float(np.sqrt((res**2).sum(axis=1).mean()))


def fit_bodies(
    take: Take, parts: dict[str, Sequence[str]] | None = None, min_markers: int = 3
) -> list[BodyTrack]:
    """Rigid bodies for the parts of ``take`` (default :data:`DEFAULT_PARTS`), by a Kabsch fit
    of each part's visible markers to their positions in the first frame where all are visible."""
    parts = DEFAULT_PARTS if parts is None else parts
    tracks = []
    vis = take.visible()
    for name, wanted in parts.items():
        labels = [lab for lab in wanted if lab in take.labels]
        if len(labels) < max(3, min_markers):
            continue
        idx = [take.index(lab) for lab in labels]
        pts = take.points[:, idx]  # (F, K, 3)
        all_vis = vis[:, idx].all(axis=1)
        if not all_vis.any():
            continue
        ref = pts[int(np.argmax(all_vis))]
        body = ref - ref.mean(axis=0)
        if np.linalg.matrix_rank(body, tol=1.0) < 2:
            continue  # collinear markers cannot define a frame
        f = take.num_frames
        pos = np.full((f, 3), np.nan)
        rot = np.full((f, 3, 3), np.nan)
        res = np.full(f, np.nan)
        for k in range(f):
            ok = vis[k, idx]
            if ok.sum() < min_markers:
                continue
            r, t, e = _kabsch(body[ok], pts[k][ok])
            pos[k], rot[k], res[k] = t, r, e
        tracks.append(BodyTrack(name, labels, body, pos, rot, res))
    return tracks


def links_for_parts(
    labels: Sequence[str], parts: dict[str, Sequence[str]] | None = None
) -> list[tuple[str, str]]:
    """Marker-to-marker links (the wireframe of the model): each part's markers in a closed loop."""
    parts = DEFAULT_PARTS if parts is None else parts
    have = set(labels)
    links: list[tuple[str, str]] = []
    for group in parts.values():
        g = [lab for lab in group if lab in have]
        pairs = list(zip(g, g[1:])) + ([(g[-1], g[0])] if len(g) > 2 else [])
        for a, b in pairs:
            if (a, b) not in links and (b, a) not in links:
                links.append((a, b))
    return links


def make_server(
    command_port: int = 22223,
    discovery_port: int = 22226,
    bind_address: str = "127.0.0.1",
    **options,
) -> _core.StreamServer:
    """A started :class:`ptmocap._core.StreamServer` (port 0 = any free port)."""
    o = _core.StreamServerOptions()
    o.bind_address = bind_address
    o.command_port = command_port
    o.discovery_port = discovery_port
    for k, v in options.items():
        if not hasattr(o, k):
            raise ValueError(f"make_server: unknown option {k!r}")
        setattr(o, k, v)
    o.check()
    server = _core.StreamServer(o)
    server.start()
    return server


@dataclass
class TakePublisher:
    """Plays a recorded take into a stream server, as the studio would publish it.

    Frame numbers are ``take.first_frame + k`` and timestamps ``k / rate`` s in microseconds
    (plus ``start_timestamp_us``), so a client can check exactly what it received against
    :attr:`published` (frame number -> take frame index).
    """

    server: _core.StreamServer
    take: Take
    labels: list[str] = field(default_factory=list)
    bodies: list[BodyTrack] = field(default_factory=list)
    links: list[tuple[str, str]] = field(default_factory=list)
    rate_hz: float = 0.0
    loop: bool = True
    start_timestamp_us: int = 0
    published: dict[int, int] = field(default_factory=dict)
    #: ``_core.Camera`` list (e.g. ``cfg.nominal_cameras()``): aimed at the subject every frame and
    #: served in ``GetParameters General`` (position, rotation, pan/tilt), as the studio does.
    cameras: list | None = None
    #: move the take into the studio frame first (Z up, centred; see ``ptmocap.view.studio_frame``)
    to_studio: bool = False
    #: a body model with joints (``ptmocap.label.BodyModel``): its skeleton on the take is served
    #: as the QTM Skeleton component (``GetParameters Skeleton``; segments = bones, world poses
    #: of their segment frames, NaN where a bone has no pose)
    model: Any = None

    def __post_init__(self) -> None:
        if self.to_studio:
            from .view import studio_frame

            self.take = Take(
                points=studio_frame(self.take),
                labels=self.take.labels,
                rate=self.take.rate,
                first_frame=self.take.first_frame,
                residuals=self.take.residuals,
            )
        if not self.labels:
            self.labels = physical_labels(self.take)
        if not self.bodies:
            self.bodies = fit_bodies(self.take)
        if not self.links:
            self.links = links_for_parts(self.labels)
        if self.rate_hz <= 0:
            self.rate_hz = self.take.rate
        self._idx = np.array([self.take.index(n) for n in self.labels], dtype=int)
        unl = unlabeled_labels(self.take)
        self._unl_idx = np.array([self.take.index(n) for n in unl], dtype=int)
        self._unl_ids = [int(n[1:]) if n[1:].isdigit() else 1000 + i for i, n in enumerate(unl)]
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        skeletons = []
        self.skeleton = None
        if self.model is not None:
            from scipy.spatial.transform import Rotation

            from .skeleton import skeleton_from_markers

            pts = self.take.points.copy()
            pts[~self.take.visible()] = np.nan
            self.skeleton = skeleton_from_markers(self.model, pts, self.take.labels, self.take.rate)
            sk = self.skeleton.skeleton
            names = sk.bone_names
            parents = [names.index(b.parent) if b.parent else -1 for b in sk.bones]
            offsets = np.array([b.offset_mm for b in sk.bones], dtype=np.float64)
            skeletons = [_core.StreamSkeleton("ptmocap", names, parents, offsets)]
            w = self.skeleton.world_from_segment
            f, nb = w.shape[:2]
            ok = self.skeleton.valid
            quats = np.full((f, nb, 4), np.nan)
            quats[ok] = Rotation.from_matrix(w[ok]).as_quat()  # x, y, z, w
            self._skel_quats = quats
            self._skel_pos = np.where(ok[..., None], self.skeleton.joints_mm, np.nan)
        self.server.set_parameters(
            frequency_hz=self.rate_hz,
            labels=self.labels,
            bones=self.links,
            bodies=[
                _core.StreamBody(b.name, b.labels, np.ascontiguousarray(b.points_in_body))
                for b in self.bodies
            ],
            cameras=self.camera_infos(0) if self.cameras else [],
            skeletons=skeletons,
        )

    # Frame k of the take as the server will send it.
    def frame_points(self, k: int) -> np.ndarray:
        p = self.take.points[k, self._idx].copy()
        p[~self.take.visible()[k, self._idx]] = np.nan
        return p

    def publish_frame(self, k: int, serial: int) -> int:
        """Publish take frame ``k`` as the ``serial``-th frame; returns its frame number."""
        number = self.take.first_frame + serial
        ts = self.start_timestamp_us + int(round(serial * 1e6 / self.rate_hz))
        res = None
        if self.take.residuals is not None:
            res = np.ascontiguousarray(self.take.residuals[k, self._idx], dtype=np.float64)
            res = np.where(np.isfinite(res) & (res >= 0), res, 0.0)
        kw = {}
        if self.bodies:
            kw = dict(
                body_positions_mm=np.ascontiguousarray([b.positions[k] for b in self.bodies]),
                body_rotations=np.ascontiguousarray([b.rotations[k] for b in self.bodies]),
                body_residuals_mm=np.ascontiguousarray([b.residuals[k] for b in self.bodies]),
            )
        if len(self._unl_idx):
            u = self.take.points[k, self._unl_idx]
            ok = np.isfinite(u).all(axis=1)
            kw["unlabeled_mm"] = np.ascontiguousarray(u[ok])
            kw["unlabeled_ids"] = [i for i, o in zip(self._unl_ids, ok) if o]
        if self.skeleton is not None:
            pos, quat = self._skel_pos[k], self._skel_quats[k]
            kw["skeletons"] = [(np.ascontiguousarray(pos), np.ascontiguousarray(quat))]
        with self._lock:
            self.published[number] = k
        if self.cameras:
            self.server.set_cameras(self.camera_infos(k))
        self.server.publish(number, ts, np.ascontiguousarray(self.frame_points(k)), res, **kw)
        return number

    def camera_infos(self, k: int) -> list:
        """The cameras aimed at the centroid of frame ``k``, as ``_core.StreamCamera``."""
        from .view import aim_cameras

        pts = self.frame_points(k)
        target = np.nanmean(pts, axis=0) if np.isfinite(pts).any() else np.full(3, np.nan)
        out = []
        for i, pose in enumerate(aim_cameras(self.cameras, target)):
            out.append(
                _core.StreamCamera(
                    i + 1,
                    pose.center,
                    np.ascontiguousarray(pose.rotation),
                    pose.pan_rad,
                    pose.tilt_rad,
                    pose.width,
                    pose.height,
                    pose.focal_px,
                    f"ptmocap pan-tilt {pose.name}",
                )
            )
        return out

    def run(self, num_frames: int | None = None) -> int:
        """Publish in the calling thread at ``rate_hz`` (``num_frames`` frames, or the take once
        unless ``loop``). Returns how many were published."""
        n = 0
        t0 = time.perf_counter()
        total = self.take.num_frames if num_frames is None else num_frames
        while not self._stop.is_set() and (self.loop and num_frames is None or n < total):
            self.publish_frame(n % self.take.num_frames, n)
            n += 1
            delay = t0 + n / self.rate_hz - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
        return n

    def start(self, num_frames: int | None = None) -> TakePublisher:
        """Publish from a background thread."""
        self._stop.clear()
        self._thread = threading.Thread(target=self.run, args=(num_frames,), daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def take_index(self, frame_number: int) -> int:
        """Take frame index that was published as ``frame_number``."""
        with self._lock:
            return self.published[frame_number]
