# Two GenICam cameras through Aravis (--source genicam; cameras[i].source: genicam), here both
# Aravis' in-process fake camera Fake_1 (512x512 Mono8 test pattern; every open is its own
# camera), so the live path runs without hardware:
#   ptmocap-studio --config python/ptmocap/data/studio_genicam.yaml --seconds 5 --no-record
# For real cameras put their Aravis ids in cameras[i].genicam.id (arv-tool-0.8 lists them) and
# the camera settings (ROI, exposure_us, gain_db, trigger_source) beside it; see docs/cameras.md.
# Geometry is the first two cameras of the default studio (studio.yaml), here without pan-tilt
# heads (driver protocol none): each camera is fixed at its calibrated head's home_deg pose and
# its frames go through extraction and reconstruction. For cameras on pan-tilt heads give each
# its motor driver (protocol tcp or rtu, see studio.yaml and docs/hardware.md).
# ptmocap studio configuration (written by ptmocap)
studio:
  name: genicam-two-fake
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
  driver: {protocol: none, host: 127.0.0.1, port: 5020, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
  source: genicam
  genicam: {id: Fake_1, width_px: 0, height_px: 0, offset_x_px: 0, offset_y_px: 0, exposure_us: 0.0, gain_db: -1.0,
    trigger_source: '', ptp: false, frame_timeout_ms: 1000, reconnect_every_ms: 500}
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
  driver: {protocol: none, host: 127.0.0.1, port: 5021, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
  source: genicam
  genicam: {id: Fake_1, width_px: 0, height_px: 0, offset_x_px: 0, offset_y_px: 0, exposure_us: 0.0, gain_db: -1.0,
    trigger_source: '', ptp: false, frame_timeout_ms: 1000, reconnect_every_ms: 500}
simulation:
  seed: 1
  truth: {seed: 2002, dh_sigma_mm: 1.5, dh_sigma_deg: 0.15, alpha_sigma_px: 4.0, principal_point_sigma_px: 2.0,
    k1: -0.12, k2: 0.03, tangential_sigma: 0.0002}
  tracking: follow
  encoder_rate_hz: 1000.0
  pan_motor: {inertia_kgm2: 0.004, damping_nms: 0.002, load_torque_nm: 0.0, max_torque_nm: 4.0, control_rate_hz: 2000.0,
    rise_time_ms: 15.0, overshoot_pct: 5.0, integral_time_ms: 300.0, max_velocity_deg_s: 460.0, max_acceleration_deg_s2: 17000.0,
    counts_per_rev: 131072}
  tilt_motor: {inertia_kgm2: 0.004, damping_nms: 0.002, load_torque_nm: 0.3, max_torque_nm: 4.0, control_rate_hz: 2000.0,
    rise_time_ms: 15.0, overshoot_pct: 5.0, integral_time_ms: 300.0, max_velocity_deg_s: 460.0, max_acceleration_deg_s2: 17000.0,
    counts_per_rev: 131072}
  render:
    background_dn: 6.0
    read_noise_dn: 2.0
    marker_diameter_mm: 14.0
    peak_dn_at_reference: 200.0
    reference_distance_mm: 3000.0
    edge_width_px: 0.5
    edge_steps: 3
    exposure_us: 1000.0
    motion_blur_samples: 1
    marker_occlusion: true
    hot_pixel_fraction: 0.0
    hot_pixel_dn: 200.0
    random_ghosts_per_frame: 0.0
    ghost_radius_px: 1.5
    ghost_peak_dn: 120.0
    fixed_ghosts: []
  motion:
    take: ''
    up_axis: z
    trim_empty: true
    start_s: 0.0
    recentre: true
    yaw_deg: 0.0
    offset_mm: [0.0, 0.0, 0.0]
    placement: in_place
    path_mm: []
    path_speed_mm_s: 1000.0
pipeline: {queue_depth: 8, late_frame_ms: 20.0, every_frame: false, encoder_wait_ms: 5.0}
outputs: {take_dir: takes, flush_every_frames: 262, on_record_error: stop}
register_maps: {}
