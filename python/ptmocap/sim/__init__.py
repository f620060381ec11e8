"""The simulated studio: genlocked pan-tilt cameras rendering 8-bit marker images of real
motion, with the ground truth of every frame.

The simulator renders with the *true* cameras (``cfg.true_cameras()``: the nominal ones with
seeded millimetre / tenth-of-a-degree DH errors and real lens distortion); the pipeline starts
from the nominal ones (``cfg.nominal_cameras()``). Every run is reproducible from
``simulation.seed`` (noise, ghosts, hot pixels) and ``simulation.truth.seed`` (camera errors):
two runs with one seed are byte-identical.

Streaming frames in memory::

    import ptmocap
    from ptmocap import sim

    cfg = ptmocap.load_studio_config()          # packaged six-camera studio
    studio = sim.SimulatedStudio(cfg)           # default motion: the shipped walking take
    for frame in studio.frames(262):            # the next 262 frames (one second)
        frame.index                 # k
        frame.timestamp_ns          # t_k = k / 262 s, mid-exposure, ns
        frame.images                # C (512, 512) uint8 arrays; frame.image_stack: (C, H, W)
        frame.camera_ids            # C camera ids, config order
        frame.truth.points          # (M, 3) float64 mm, world; NaN = gap (never drawn)
        frame.truth.labels          # M marker names
        frame.truth.pixels          # (C, M, 2) px: true projection of each marker centre
        frame.truth.radius_px       # (C, M) image radius
        frame.truth.in_view         # (C, M) bool: in front, in the lens field, centre in image
        frame.truth.occluded        # (C, M) bool: in view, hidden (body capsule, nearer marker)
        frame.truth.drawn           # (C, M) bool: rendered
        frame.truth.flags           # (C, M) uint8 bits FLAG_MISSING | FLAG_IN_VIEW | ...
        frame.truth.pan_tilt        # (C, 2) rad: true head angles at t_k
        frame.truth.cam_from_world  # (C, 4, 4): true pose at t_k, mm
        frame.truth.ghosts          # C x (K, 4) [u, v, radius_px, peak_dn] ghost blobs drawn
        frame.encoder_counts        # (C, 2) int64 pan/tilt encoder counts latched at t_k
        frame.encoder_angles        # (C, 2) rad (quantised: what the pipeline reads)
        frame.encoder_samples       # EncoderSamples logged since the previous frame: .camera (N,)
                                    #   .timestamp_ns (N,) .counts (N, 2) .angles (N, 2) rad
    studio.hot_pixels(c)            # (K, 2) [u, v] hot pixels of camera c

The heads are aimed by ``simulation.tracking``: ``follow`` (an oracle: the nominal heads are
pointed at the true markers' centroid every frame), ``home``, or ``external`` (call
``studio.set_targets(pan_tilt)`` with a (C, 2) array in rad before each frame, as the pipeline's
tracker will). Frame indices only increase (the motors run forward in time).

Motion: ``sim.SimulatedStudio(cfg, "take.c3d")`` or a :class:`~ptmocap.io.Take` is resampled
to the frame rate with per-run cubic splines (gaps stay gaps, see :mod:`ptmocap.sim.motion`) and
placed as ``simulation.motion`` says (in place, recentred, or carried along ``path_mm``);
any object with ``labels``, ``duration_s`` and ``positions(times) -> (T, M, 3)`` is filmed as is,
e.g. a procedural :class:`~ptmocap.sim.scenes.PolyhedraScene` of rigid polyhedra and distractors.

The C++ engine is ``ptmocap._core.SimStudio`` (``cpp/ptm/sim``): ``MotorAxis`` /
``PanTiltUnit`` (direct-drive PID axes, transport-free), the renderer and the truth.
``docs/simulation.md`` documents the models and ``ptmocap simulate`` the files it writes.
"""

from __future__ import annotations

from .defaults import WALKING2_CAPSULES, WALKING2_PHYSICAL, default_take_path
from .motion import (
    MotionSource,
    PlacedMotion,
    Placement,
    ResampledTake,
    marker_runs,
    resample_take,
    to_z_up,
)
from .scenes import PolyhedraScene, random_polyhedron
from .studio import (
    FLAG_DRAWN,
    FLAG_IN_FRONT,
    FLAG_IN_VIEW,
    FLAG_MISSING,
    FLAG_OCCLUDED_BY_BODY,
    FLAG_OCCLUDED_BY_MARKER,
    EncoderSamples,
    FrameTruth,
    SimFrame,
    SimulatedStudio,
    load_motion,
)

__all__ = [
    "FLAG_DRAWN",
    "FLAG_IN_FRONT",
    "FLAG_IN_VIEW",
    "FLAG_MISSING",
    "FLAG_OCCLUDED_BY_BODY",
    "FLAG_OCCLUDED_BY_MARKER",
    "EncoderSamples",
    "FrameTruth",
    "MotionSource",
    "PlacedMotion",
    "Placement",
    "PolyhedraScene",
    "ResampledTake",
    "SimFrame",
    "SimulatedStudio",
    "WALKING2_CAPSULES",
    "WALKING2_PHYSICAL",
    "default_take_path",
    "load_motion",
    "marker_runs",
    "random_polyhedron",
    "resample_take",
    "to_z_up",
]
