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
# extract, reconstruct, label, stream, tracking
#                the stages' options: each section is the stage's C++ options struct
#                (ExtractOptions, ReconstructOptions, LabelerOptions, StreamServerOptions,
#                TrackingOptions), every
#                key optional; `ptmocap config show` prints them all with their defaults.
# outputs        recordings, the stream on/off, the JSON report.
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
  # Who aims the heads: follow (oracle: nominal heads aimed at the true markers' centroid each
  # frame), home (heads stay at home_deg), external (the caller / pipeline commands targets).
  tracking: follow
  encoder_rate_hz: 1000.0        # encoder log sample rate per head (0 = no log)
  # Direct-drive axes (ptm::sim::MotorAxis): rigid rotor + viscous friction, PID position loop
  # designed for the given closed-loop small-step rise time (10-90 %) and overshoot, reference
  # limited in velocity and acceleration, quantising encoder. Each block is the C++
  # MotorAxisOptions (its binding's keys, in ms, % and deg; also min_angle_deg / max_angle_deg,
  # narrowed to the head's joint limits).
  pan_motor:
    inertia_kgm2: 0.004          # rotor + camera about the axis
    damping_nms: 0.002           # viscous friction, N m s / rad
    load_torque_nm: 0.0          # constant load torque
    max_torque_nm: 4.0           # drive peak torque (command saturates)
    control_rate_hz: 2000.0      # PID loop rate (>= 1000)
    rise_time_ms: 15.0           # closed-loop 10-90 % rise time of a small step
    overshoot_pct: 5.0           # closed-loop overshoot of a small step
    integral_time_ms: 300.0      # PID integral time (0 = no integral action)
    max_velocity_deg_s: 460.0    # reference velocity limit (0 = unlimited)
    max_acceleration_deg_s2: 17000.0  # reference acceleration limit (0 = unlimited)
    counts_per_rev: 131072       # encoder resolution (17 bit)
  tilt_motor:
    inertia_kgm2: 0.004
    damping_nms: 0.002
    load_torque_nm: 0.3          # imbalance of the camera about the tilt axis
    max_torque_nm: 4.0
    control_rate_hz: 2000.0
    rise_time_ms: 15.0
    overshoot_pct: 5.0
    integral_time_ms: 300.0
    max_velocity_deg_s: 460.0
    max_acceleration_deg_s2: 17000.0
    counts_per_rev: 131072
  # Sensor and marker images (docs/simulation.md).
  render:
    background_dn: 6.0           # mean dark level, DN
    read_noise_dn: 2.0           # Gaussian read noise sigma, DN (before rounding)
    marker_diameter_mm: 14.0     # marker sphere diameter
    peak_dn_at_reference: 200.0  # marker peak signal at reference_distance_mm; falls as 1/d^2, clips at 255
    reference_distance_mm: 3000.0
    edge_width_px: 0.5           # soft-edge ramp width of a marker disk
    edge_steps: 3                # nested exact disks making the ramp
    exposure_us: 1000.0          # exposure; frame k is mid-exposure at t_k = k / frame_rate_hz
    motion_blur_samples: 1       # samples along the exposure path (1 = no motion blur)
    marker_occlusion: true       # hide markers behind nearer markers
    hot_pixel_fraction: 0.0      # fraction of stuck-bright pixels (fixed per camera)
    hot_pixel_dn: 200.0
    random_ghosts_per_frame: 0.0 # mean stray reflections per camera per frame (Poisson)
    ghost_radius_px: 1.5
    ghost_peak_dn: 120.0
    fixed_ghosts: []             # e.g. [{camera: cam2, u: 100.0, v: 40.0, radius_px: 3.0, peak_dn: 180.0}]
  # The subject: a real take resampled to the frame rate with per-run cubic splines (gaps stay
  # gaps) and placed on the floor.
  motion:
    take: ''                     # C3D/TRC path relative to this file; '' = shipped walking2.c3d
    # markers: [..]              # markers to render; absent = the shipped take's 30 physical ones (or all)
    up_axis: z                   # the take's vertical axis (z or y)
    trim_empty: true             # start at the first frame with any marker present
    start_s: 0.0                 # then skip this much of the take
    recentre: true               # put the take's mean floor position at the floor centre
    yaw_deg: 0.0                 # turn the take about that centre
    offset_mm: [0.0, 0.0, 0.0]   # then translate it
    placement: in_place          # in_place, or path: carried along path_mm
    path_mm: []                  # [[x, y], ...] floor waypoints of the take's centre (placement: path)
    path_speed_mm_s: 1000.0
    # capsules: [{a: [LASI, LPSI], b: [LTH1, LTB1], radius_mm: 75.0}, ...]
    #                            # body occlusion capsules; absent = the shipped take's default set
pipeline: {queue_depth: 8, late_frame_ms: 20.0, every_frame: false, encoder_wait_ms: 5.0}
extract: {threshold_mode: adaptive}  # or fixed with threshold_dn: 40 (DN)
reconstruct: {gate_mm: 6.0, min_views: 2}
label: {num_threads: 0}              # 0 = every core; e.g. ambiguity_margin: 0.3 (docs/labeling.md)
stream: {bind_address: 127.0.0.1, command_port: 22223}  # QTM RT; 0.0.0.0 = all interfaces (opt in)
tracking: {latency_s: 0.015, min_markers: 3}  # the heads' controller (e.g. max_velocity_deg_s)
outputs: {take_dir: takes, flush_every_frames: 262, on_record_error: stop}  # or continue (stream only)
