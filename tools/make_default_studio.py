"""Writes python/ptmocap/data/studio.yaml: the documented default studio.

Six pan-tilt units on a 3 m ceiling on a hexagon of radius 3.3 m around a 5 m x 5 m floor, each
hanging from the ceiling (pan axis vertical), yawed towards the centre and homed to look at the
centre of the floor 1 m up, as in the reference design (Kurihara et al. 2002, Fig. 4).
Run from the repo root: python tools/make_default_studio.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ptmocap import _core

HEADER = """\
# ptmocap default studio: six pan-tilt camera units on a 3 m ceiling around a 5 m x 5 m floor.
#
# World frame: origin at the centre of the floor, z up, millimetres. Angles in degrees
# (suffix _deg); rotations are angle-axis vectors whose length is the angle in degrees.
#
# cameras[i]:
#   intrinsics   alpha = f*k focal length in px (paper eq. 7), principal point cx cy (px),
#                OpenCV radial k1 k2 and tangential p1 p2 distortion, image size.
#                512x512 8-bit mono at 262 fps; alpha 600 px = 46 deg horizontal field of view.
#   head         the Denavit-Hartenberg chain O_w -> O_0 -> pan -> tilt -> camera
#                (Craig's convention: prev_from_link = RotX(alpha) TransX(a) RotZ(q + theta_offset) TransZ(d)).
#     base       world_from_base (O_0), whose z axis is the pan axis (here pointing down).
#     pan, tilt  DH links; theta_offset_deg is the encoder offset.
#     mount      tilt_from_cam, the camera's fixed mount on the tilt link.
#     *_limits_deg  joint limits [min, max].
#   home_deg     (pan, tilt) the head goes to at start.
#   driver       the motor driver of the two axes (Modbus TCP or RTU; see register_maps).
# simulation     the simulated studio: seeds, and how its true cameras differ from the nominal
#                ones above (calibration recovers the truth).
# pipeline       realtime pipeline settings.
# outputs        recordings.
"""


def main() -> None:
    import yaml

    cams = []
    for i in range(6):
        ang = math.radians(30 + 60 * i)
        pos = np.array([3300 * math.cos(ang), 3300 * math.sin(ang), 3000.0])
        yaw = math.atan2(-pos[1], -pos[0])
        head = _core.PanTiltHead.ceiling_mounted(pos, yaw)
        head.pan_limits = _core.JointLimits(math.radians(-170), math.radians(170))
        head.tilt_limits = _core.JointLimits(math.radians(-10), math.radians(85))
        aim = head.aim_at(np.array([0.0, 0.0, 1000.0]), 0.0, 0.5)
        assert aim.ok, aim.why
        cams.append({
            "id": f"cam{i}",
            "intrinsics": {"alpha": 600.0, "cx": 255.5, "cy": 255.5, "k1": 0.0, "k2": 0.0,
                           "p1": 0.0, "p2": 0.0, "width": 512, "height": 512},
            "head": {
                "base": {"rotation_deg": [round(float(v), 9) for v in np.degrees(head.base_rotation)],
                         "translation_mm": [round(float(v), 6) for v in pos]},
                "pan": {"theta_offset_deg": 0.0, "alpha_deg": 0.0, "d_mm": 0.0, "a_mm": 0.0},
                "tilt": {"theta_offset_deg": 0.0, "alpha_deg": 90.0, "d_mm": 0.0, "a_mm": 0.0},
                "mount": {"rotation_deg": [round(float(v), 9) for v in np.degrees(head.mount_rotation)],
                          "translation_mm": [0.0, 0.0, 0.0]},
                "pan_limits_deg": [-170.0, 170.0],
                "tilt_limits_deg": [-10.0, 85.0],
            },
            "home_deg": [round(math.degrees(aim.pan), 6), round(math.degrees(aim.tilt), 6)],
            "driver": {"protocol": "tcp", "host": "127.0.0.1", "port": 5020 + i,
                       "pan_unit": 1, "tilt_unit": 2, "register_map": "default"},
        })
    doc = {
        "studio": {"name": "default-six-ceiling", "frame_rate_hz": 262.0,
                   "floor_size_mm": [5000.0, 5000.0], "ceiling_height_mm": 3000.0},
        "cameras": cams,
        "simulation": {"seed": 1, "truth": {"seed": 2002, "dh_sigma_mm": 1.5, "dh_sigma_deg": 0.15,
                                            "alpha_sigma_px": 4.0, "principal_point_sigma_px": 2.0,
                                            "k1": -0.12, "k2": 0.03, "tangential_sigma": 0.0002}},
        "pipeline": {"queue_depth": 8, "late_frame_ms": 20.0, "every_frame": False},
        "label": {"num_threads": 0},
        "outputs": {"take_dir": "takes", "flush_every_frames": 262},
    }
    out = Path("python/ptmocap/data/studio.yaml")
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=110)
    out.write_text(HEADER + text, encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
