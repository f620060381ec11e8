"""Live and recorded 3D view through rerun: markers with labels, the links of the model, part
poses, and the studio's pan-tilt cameras as frusta that move as the heads pan and tilt.

Two sources feed the same :class:`SceneLogger`:

* a recorded take (:func:`view_take`): markers and labels from the file, part poses by the Kabsch
  fit of :func:`ptmocap.stream.fit_bodies`, and the cameras of the studio configuration aimed at
  the subject each frame with the heads' inverse pointing (:meth:`PanTiltHead.aim_at`), as the
  studio's tracker points them;
* the stream (:func:`view_stream`): any QTM real-time server, ptmocap's or Qualisys', read with the
  official ``qtm-rt`` client: labels and links from ``GetParameters 3D`` (``<Bones>``), part names
  from ``6D``, markers and poses from streamed 3D + 6D frames, cameras from ``General`` (polled, so
  the frusta follow the pan-tilt heads of a ptmocap studio).

Headless use writes a ``.rrd`` file (``save=...``); open it with ``rerun out.rrd``.
"""

from __future__ import annotations

import asyncio
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import Take

__all__ = [
    "CameraPose",
    "SceneLogger",
    "aim_cameras",
    "snapshot_png",
    "studio_frame",
    "view_stream",
    "view_take",
]


@dataclass
class CameraPose:
    """One camera at one instant: ``world_from_cam`` rotation (3, 3) and centre (3,) mm, OpenCV axes
    (x right, y down, z forward); ``focal_px``, ``width``, ``height`` for the frustum."""

    name: str
    rotation: np.ndarray
    center: np.ndarray
    focal_px: float
    width: int
    height: int
    pan_rad: float = 0.0
    tilt_rad: float = 0.0


def _colors(n: int) -> np.ndarray:
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return (np.array([cmap(i % 20)[:3] for i in range(n)]) * 255).astype(np.uint8)


@dataclass
class SceneLogger:
    """Writes frames of markers, links, part poses and cameras to a rerun recording."""

    labels: list[str]
    links: list[tuple[str, str]] = field(default_factory=list)
    body_names: list[str] = field(default_factory=list)
    save: str | Path | None = None
    spawn: bool = False
    application_id: str = "ptmocap"
    frustum_mm: float = 400.0  # drawn depth of a camera frustum

    def __post_init__(self) -> None:
        import rerun as rr

        self._rr = rr
        self.rec = rr.RecordingStream(self.application_id)
        if self.save is not None:
            self.rec.save(str(self.save))
        elif self.spawn:
            self.rec.spawn()
        index = {n: i for i, n in enumerate(self.labels)}
        self._link_idx = np.array(
            [(index[a], index[b]) for a, b in self.links if a in index and b in index], dtype=int
        )
        self._marker_colors = _colors(len(self.labels))
        self._camera_static: set[str] = set()
        self._axes_static: set[str] = set()
        self.frames_logged = 0
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def log_frame(
        self,
        frame_number: int,
        time_s: float,
        points_mm: np.ndarray,
        body_poses: Sequence[tuple[np.ndarray, np.ndarray]] = (),
        cameras: Sequence[CameraPose] = (),
        unlabeled_mm: np.ndarray | None = None,
    ) -> None:
        """One frame. ``points_mm`` (M, 3) in :attr:`labels` order, NaN missing; ``body_poses`` one
        (position (3,), world_from_body rotation (3, 3)) per :attr:`body_names`, NaN untracked."""
        rr, rec = self._rr, self.rec
        rec.set_time("frame", sequence=int(frame_number))
        rec.set_time("time", duration=float(time_s))
        pts = np.asarray(points_mm, dtype=np.float64).reshape(-1, 3)
        ok = np.isfinite(pts).all(axis=1)
        labels = [n for n, o in zip(self.labels, ok) if o]
        rec.log(
            "world/markers",
            rr.Points3D(
                pts[ok], labels=labels, colors=self._marker_colors[ok], radii=12.0, show_labels=True
            ),
        )
        if len(self._link_idx):
            a, b = self._link_idx[:, 0], self._link_idx[:, 1]
            good = ok[a] & ok[b]
            strips = np.stack([pts[a[good]], pts[b[good]]], axis=1)
            rec.log("world/links", rr.LineStrips3D(strips, radii=3.0, colors=[200, 200, 200]))
        if unlabeled_mm is not None and len(unlabeled_mm):
            rec.log(
                "world/unlabeled",
                rr.Points3D(np.asarray(unlabeled_mm), radii=8.0, colors=[255, 255, 255]),
            )
        for name, (pos, rot) in zip(self.body_names, body_poses):
            path = f"world/parts/{name}"
            if not np.isfinite(pos).all():
                rec.log(path, rr.Clear(recursive=False))
                continue
            rec.log(path, rr.Transform3D(translation=np.asarray(pos), mat3x3=np.asarray(rot)))
            if name not in self._axes_static:
                axes = rr.Arrows3D(
                    vectors=np.eye(3) * 100.0, colors=[[255, 0, 0], [0, 255, 0], [0, 0, 255]]
                )
                rec.log(path + "/axes", axes, static=True)
                self._axes_static.add(name)
        for cam in cameras:
            path = f"world/cameras/{cam.name}"
            rec.log(path, rr.Transform3D(translation=cam.center, mat3x3=cam.rotation))
            if cam.name not in self._camera_static:
                rec.log(
                    path,
                    rr.Pinhole(
                        focal_length=cam.focal_px,
                        width=cam.width,
                        height=cam.height,
                        camera_xyz=rr.ViewCoordinates.RDF,
                        image_plane_distance=self.frustum_mm,
                    ),
                    static=True,
                )
                self._camera_static.add(cam.name)
            rec.log(f"plots/pan_deg/{cam.name}", rr.Scalars(np.degrees(cam.pan_rad)))
            rec.log(f"plots/tilt_deg/{cam.name}", rr.Scalars(np.degrees(cam.tilt_rad)))
        self.frames_logged += 1

    def log_bones(self, frame_number: int, time_s: float, strips_mm: np.ndarray) -> None:
        """A skeleton's bones at one frame: (K, 2, 3) segments, mm (parent joint to joint, and
        each leaf's joint to its end); an empty array clears them."""
        rr, rec = self._rr, self.rec
        rec.set_time("frame", sequence=int(frame_number))
        rec.set_time("time", duration=float(time_s))
        if len(strips_mm) == 0:
            rec.log("world/bones", rr.Clear(recursive=False))
            return
        rec.log("world/bones", rr.LineStrips3D(np.asarray(strips_mm), radii=8.0, colors=[255, 200, 60]))

    def close(self) -> None:
        self.rec.flush()
        if self.save is not None:
            self.rec.disconnect()


def studio_frame(take: Take) -> np.ndarray:
    """The take's points moved into the studio frame: Z up (Y-up files are rotated), centred on
    the floor under the capture volume. Returns (F, M, 3) mm, NaN where not visible."""
    pts = take.points.copy()
    pts[~take.visible()] = np.nan
    flat = pts.reshape(-1, 3)
    if not np.isfinite(flat).any():
        return pts
    # Y up if the vertical spread lies in Y: the larger mean |coordinate| of Y vs Z is the height.
    up = 2 if abs(np.nanmean(pts[..., 2])) > abs(np.nanmean(pts[..., 1])) else 1
    if up == 1:
        pts = pts[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    centre = np.nanmean(pts.reshape(-1, 3), axis=0)
    centre[2] = 0.0
    return pts - centre


def aim_cameras(
    cameras, target_mm: np.ndarray, hints: dict[str, tuple[float, float]] | None = None
) -> list[CameraPose]:
    """Point every ``_core.Camera`` at ``target_mm`` (the heads' inverse pointing, within joint
    limits; a camera that cannot reach keeps its angles) and return their poses."""
    out = []
    for cam in cameras:
        if np.isfinite(target_mm).all():
            pan0, tilt0 = (hints or {}).get(cam.id, (cam.pan, cam.tilt))
            aim = cam.head.aim_at(np.asarray(target_mm, dtype=float), pan0, tilt0)
            if aim.ok:
                cam.set_angles(aim.pan, aim.tilt)
        r_cw, t_cw = cam.cam_from_world()
        intr = cam.intrinsics
        out.append(
            CameraPose(
                cam.id,
                np.asarray(r_cw).T,
                np.asarray(cam.center),
                intr.alpha,
                intr.width,
                intr.height,
                cam.pan,
                cam.tilt,
            )
        )
    return out


def view_take(
    take: Take,
    config=None,
    save: str | Path | None = None,
    spawn: bool = False,
    max_frames: int | None = None,
    step: int = 1,
    progress: bool = False,
    model=None,
) -> SceneLogger:
    """Log a recorded take (markers, labels, links, part poses, aimed cameras) to rerun; with a
    body ``model`` (:class:`ptmocap.label.BodyModel` with joints) also its skeleton's bones
    (``world/bones``, :mod:`ptmocap.skeleton`)."""
    from .config import load_studio_config
    from .stream import fit_bodies, links_for_parts, physical_labels, unlabeled_labels

    cfg = load_studio_config(config) if not hasattr(config, "nominal_cameras") else config
    labels = physical_labels(take)
    idx = [take.index(n) for n in labels]
    pts_all = studio_frame(take)
    moved = Take(points=pts_all, labels=take.labels, rate=take.rate, first_frame=take.first_frame)
    bodies = fit_bodies(moved)
    unl = [take.index(n) for n in unlabeled_labels(take)]
    logger = SceneLogger(
        labels, links_for_parts(labels), [b.name for b in bodies], save=save, spawn=spawn
    )
    cams = cfg.nominal_cameras()
    bones = None if model is None else _bone_strips(model, pts_all, take)
    frames = range(0, take.num_frames, max(1, step))
    if max_frames is not None:
        frames = frames[:max_frames]
    it = frames
    if progress:
        from tqdm import tqdm

        it = tqdm(frames, desc="view", unit="frame")
    for k in it:
        pts = pts_all[k, idx]
        target = np.nanmean(pts, axis=0) if np.isfinite(pts).any() else np.full(3, np.nan)
        poses = aim_cameras(cams, target)
        u = pts_all[k, unl] if unl else None
        u = u[np.isfinite(u).all(axis=1)] if u is not None else None
        logger.log_frame(
            take.first_frame + k,
            k / take.rate,
            pts,
            [(b.positions[k], b.rotations[k]) for b in bodies],
            poses,
            unlabeled_mm=u,
        )
        if bones is not None:
            logger.log_bones(take.first_frame + k, k / take.rate, bones[k])
    logger.close()
    return logger


def _bone_strips(model, pts: np.ndarray, take: Take) -> list[np.ndarray]:
    """Per frame, the (K, 2, 3) bone segments of the model's skeleton on ``pts`` (F, M, 3)."""
    from .skeleton import skeleton_from_markers

    motion = skeleton_from_markers(model, pts, take.labels, take.rate)
    sk = motion.skeleton
    names = sk.bone_names
    leaves = [k for k, b in enumerate(sk.bones) if b.name not in {x.parent for x in sk.bones}]
    out = []
    for f in range(motion.num_frames):
        segs = []
        j = motion.joints_mm[f]
        for k, b in enumerate(sk.bones):
            if b.parent is not None and motion.valid[f, k]:
                segs.append((j[names.index(b.parent)], j[k]))
        for k in leaves:
            if motion.valid[f, k]:
                segs.append((j[k], j[k] + motion.world_from_segment[f, k] @ sk.bones[k].end_mm))
        out.append(np.array(segs, dtype=np.float64).reshape(-1, 2, 3))
    return out


def _cameras_from_general(root: ET.Element) -> list[CameraPose]:
    cams = []
    for c in root.findall("General/Camera"):
        pos = c.find("Position")
        if pos is None:
            continue
        center = np.array([float(pos.findtext(k, "nan")) for k in "XYZ"])
        rot = np.array(
            [[float(pos.findtext(f"Rot_{r}_{k}", "nan")) for k in (1, 2, 3)] for r in (1, 2, 3)]
        )
        w = int(c.findtext("Marker_Res/Width", "0") or 0)
        h = int(c.findtext("Marker_Res/Height", "0") or 0)
        f = float(c.findtext("Pan_Tilt/Focal_Px", "0") or 0) or max(w, 1)
        pan = np.radians(float(c.findtext("Pan_Tilt/Pan_Deg", "0") or 0))
        tilt = np.radians(float(c.findtext("Pan_Tilt/Tilt_Deg", "0") or 0))
        if np.isfinite(center).all() and np.isfinite(rot).all() and w > 0 and h > 0:
            cams.append(CameraPose(f"cam{c.findtext('ID')}", rot, center, f, w, h, pan, tilt))
    return cams


def view_stream(
    host: str = "127.0.0.1",
    port: int = 22223,
    save: str | Path | None = None,
    spawn: bool = False,
    duration_s: float | None = None,
    max_frames: int | None = None,
    camera_poll_hz: float = 5.0,
) -> SceneLogger:
    """Log frames streamed by a QTM real-time server (read with qtm-rt) to rerun until
    ``duration_s`` or ``max_frames`` (or Ctrl-C)."""
    import qtm_rt

    async def main() -> SceneLogger:
        conn = await qtm_rt.connect(host, port=port)
        if conn is None:
            raise ConnectionError(
                f"view: cannot connect to a QTM real-time server at {host}:{port}"
            )
        root = ET.fromstring(await conn.get_parameters(["general", "3d", "6d"]))
        labels = [e.text or "" for e in root.findall("The_3D/Label/Name")]
        links = [(b.get("From", ""), b.get("To", "")) for b in root.findall("The_3D/Bones/Bone")]
        bodies = [e.text or "" for e in root.findall("The_6D/Body/Name")]
        logger = SceneLogger(labels, links, bodies, save=save, spawn=spawn)
        cameras = _cameras_from_general(root)
        queue: asyncio.Queue = asyncio.Queue(maxsize=1024)

        def on_packet(p) -> None:
            try:
                queue.put_nowait(p)
            except asyncio.QueueFull:
                pass  # the viewer is the slow client; drop, as the server would

        await conn.stream_frames(components=["3d", "6d", "3dnolabels"], on_packet=on_packet)
        t_end = None if duration_s is None else time.monotonic() + duration_s
        next_poll = time.monotonic() + 1.0 / camera_poll_hz
        t0 = None
        try:
            while (t_end is None or time.monotonic() < t_end) and (
                max_frames is None or logger.frames_logged < max_frames
            ):
                try:
                    p = await asyncio.wait_for(queue.get(), 0.5)
                except asyncio.TimeoutError:
                    continue
                _, markers = p.get_3d_markers() or (None, [])
                pts = np.array([[m.x, m.y, m.z] for m in markers], dtype=float).reshape(-1, 3)
                six = p.get_6d()
                poses = []
                if six is not None:
                    for pos, rot in six[1]:
                        poses.append(
                            (
                                np.array([pos.x, pos.y, pos.z]),
                                np.array(rot.matrix).reshape(3, 3, order="F"),
                            )
                        )
                unl = p.get_3d_markers_no_label()
                u = np.array([[m.x, m.y, m.z] for m in unl[1]]).reshape(-1, 3) if unl else None
                if time.monotonic() >= next_poll:
                    next_poll = time.monotonic() + 1.0 / camera_poll_hz
                    # qtm-rt pairs replies with commands in order; data packets go to on_packet,
                    # so polling General while streaming is safe with one command outstanding.
                    cameras = _cameras_from_general(
                        ET.fromstring(await conn.get_parameters(["general"]))
                    )
                t0 = p.timestamp if t0 is None else t0
                logger.log_frame(
                    p.framenumber, (p.timestamp - t0) * 1e-6, pts, poses, cameras, unlabeled_mm=u
                )
        finally:
            await conn.stream_frames_stop()
            conn.disconnect()
            logger.close()
        return logger

    return asyncio.run(main())


def snapshot_png(
    take: Take,
    out: str | Path,
    frame: int | None = None,
    config=None,
    title: str | None = None,
    dpi: int = 120,
) -> Path:
    """Write a PNG of one frame of a take: markers with labels, links, part axes and the aimed
    pan-tilt cameras' frusta, drawn with matplotlib (Agg, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .config import load_studio_config
    from .stream import fit_bodies, links_for_parts, physical_labels

    cfg = load_studio_config(config) if not hasattr(config, "nominal_cameras") else config
    labels = physical_labels(take)
    idx = [take.index(n) for n in labels]
    pts_all = studio_frame(take)
    k = take.num_frames // 2 if frame is None else int(frame)
    if not 0 <= k < take.num_frames:
        raise ValueError(f"snapshot: frame {k} outside the take's 0..{take.num_frames - 1}")
    pts = pts_all[k, idx]
    ok = np.isfinite(pts).all(axis=1)
    moved = Take(points=pts_all, labels=take.labels, rate=take.rate, first_frame=take.first_frame)
    bodies = fit_bodies(moved)
    cams = aim_cameras(cfg.nominal_cameras(), np.nanmean(pts, axis=0))

    fig = plt.figure(figsize=(14, 7))
    colors = _colors(len(labels)) / 255.0
    target = np.nanmean(pts, axis=0)

    def equal_axes(ax, allp, floor=True):
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        mid, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(max(0.0, mid[2] - half) if floor else mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")

    def draw_subject(ax, with_labels):
        ax.scatter(
            pts[ok, 0],
            pts[ok, 1],
            pts[ok, 2],
            c=colors[ok],
            s=16 if with_labels else 6,
            depthshade=False,
        )
        for a, b in links_for_parts(labels):
            i, j = labels.index(a), labels.index(b)
            if ok[i] and ok[j]:
                ax.plot(*np.stack([pts[i], pts[j]]).T, color="0.55", lw=1)
        if with_labels:
            for n, p, o in zip(labels, pts, ok):
                if o:
                    ax.text(p[0], p[1], p[2], " " + n, fontsize=5.5, color="0.2")
            for b in bodies:
                if np.isfinite(b.positions[k]).all():
                    for axis, col in zip(b.rotations[k].T, ("r", "g", "b")):
                        seg = np.stack([b.positions[k], b.positions[k] + 90.0 * axis])
                        ax.plot(*seg.T, color=col, lw=1.6)

    # Left: the studio, cameras as frusta aimed at the subject (optical axis dashed).
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw_subject(ax, False)
    for c in cams:
        depth = 0.35 * float(np.linalg.norm(target - c.center))
        hw, hh = 0.5 * c.width / c.focal_px * depth, 0.5 * c.height / c.focal_px * depth
        corners = (
            np.array([[-hw, -hh, depth], [hw, -hh, depth], [hw, hh, depth], [-hw, hh, depth]])
            @ c.rotation.T
        )
        corners += c.center
        for q in corners:
            ax.plot(*np.stack([c.center, q]).T, color="tab:purple", lw=0.8)
        ax.plot(*np.vstack([corners, corners[:1]]).T, color="tab:purple", lw=0.8)
        axis_end = c.center + c.rotation[:, 2] * float(np.linalg.norm(target - c.center))
        ax.plot(*np.stack([c.center, axis_end]).T, color="tab:purple", lw=0.6, ls="--")
        ax.text(
            *c.center,
            f" {c.name}  pan {np.degrees(c.pan_rad):.0f}° tilt {np.degrees(c.tilt_rad):.0f}°",
            fontsize=6.5,
            color="tab:purple",
        )
    equal_axes(ax, np.vstack([pts[ok], np.array([c.center for c in cams])]))
    ax.view_init(elev=24, azim=-58)
    ax.set_title(f"{len(cams)} pan-tilt cameras aimed at the subject", fontsize=9)

    # Right: the subject, labels, links of the model and part axes (x red, y green, z blue).
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    draw_subject(ax, True)
    equal_axes(ax, pts[ok], floor=False)
    ax.view_init(elev=12, azim=-70)
    ax.set_title(
        f"{int(ok.sum())} labeled markers, links, {len(bodies)} part poses (Kabsch fit)", fontsize=9
    )
    fig.suptitle(title or f"frame {take.first_frame + k} of a recorded take", fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out
