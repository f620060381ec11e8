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
studio:
  name: default-six-ceiling
  frame_rate_hz: 262.0
  floor_size_mm: [5000.0, 5000.0]
  ceiling_height_mm: 3000.0
cameras:
- id: cam0
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [-46.587428118, 173.866648732, 0.0]
      translation_mm: [2857.883832, 1650.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5020, pan_unit: 1, tilt_unit: 2, register_map: default}
- id: cam1
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [-127.279220614, 127.279220614, 0.0]
      translation_mm: [0.0, 3300.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5021, pan_unit: 1, tilt_unit: 2, register_map: default}
- id: cam2
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [173.866648732, -46.587428118, 0.0]
      translation_mm: [-2857.883832, 1650.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5022, pan_unit: 1, tilt_unit: 2, register_map: default}
- id: cam3
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [173.866648732, 46.587428118, 0.0]
      translation_mm: [-2857.883832, -1650.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5023, pan_unit: 1, tilt_unit: 2, register_map: default}
- id: cam4
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [127.279220614, 127.279220614, 0.0]
      translation_mm: [-0.0, -3300.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5024, pan_unit: 1, tilt_unit: 2, register_map: default}
- id: cam5
  intrinsics: {alpha: 600.0, cx: 255.5, cy: 255.5, k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, width: 512, height: 512}
  head:
    base:
      rotation_deg: [46.587428118, 173.866648732, 0.0]
      translation_mm: [2857.883832, -1650.0, 3000.0]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0, d_mm: 0.0, a_mm: 0.0}
    mount:
      rotation_deg: [0.0, 90.0, 0.0]
      translation_mm: [0.0, 0.0, 0.0]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5025, pan_unit: 1, tilt_unit: 2, register_map: default}
simulation:
  seed: 1
  truth: {seed: 2002, dh_sigma_mm: 1.5, dh_sigma_deg: 0.15, alpha_sigma_px: 4.0, principal_point_sigma_px: 2.0,
    k1: -0.12, k2: 0.03, tangential_sigma: 0.0002}
pipeline: {label_threads: 0, queue_depth: 8, late_frame_ms: 20.0, every_frame: false}
outputs: {take_dir: takes, flush_every_frames: 262}
