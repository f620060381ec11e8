# The packaged studio's calibration: the camera blocks recovered by the all-at-once pan-tilt
# calibration of the simulated studio (its true cameras differ from the nominal studio.yaml).
# Regenerate with:  python calib/run_simulated.py -o out/ && cp out/studio_calibrated.yaml python/ptmocap/data/
# ptmocap-studio uses it by default with the packaged studio.yaml (see --calibration).
studio:
  name: default-six-ceiling
  frame_rate_hz: 262.0
  floor_size_mm: [5000.0, 5000.0]
  ceiling_height_mm: 3000.0
cameras:
- id: cam0
  intrinsics: {alpha: 602.451409987, cx: 259.219425602, cy: 254.045466475, k1: -0.120333554062, k2: 0.0309068686126,
    p1: 3.99261697783e-05, p2: -6.10468466098e-06, width: 512, height: 512}
  head:
    base:
      rotation_deg: [-46.116996755, 173.780923251, -0.0489703636258]
      translation_mm: [2854.84597932, 1650.18410611, 3002.01093248]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.1224999555, d_mm: 0.0, a_mm: -1.02457149484}
    mount:
      rotation_deg: [-0.0105552157307, 90.0578556147, 0.0954509244713]
      translation_mm: [-1.89751910431, -1.37800774306, -0.356537376156]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5020, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
- id: cam1
  intrinsics: {alpha: 603.133925133, cx: 257.268120592, cy: 255.387880036, k1: -0.120554977156, k2: 0.0318382644075,
    p1: 0.000225549165262, p2: 0.000296368332348, width: 512, height: 512}
  head:
    base:
      rotation_deg: [-127.107604466, 127.365140585, 0.272581031611]
      translation_mm: [-1.83954450259, 3298.95085583, 3002.51713759]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 89.81112602, d_mm: 0.0, a_mm: -1.80384184921}
    mount:
      rotation_deg: [-0.170523104039, 89.9999436174, 0.081473700327]
      translation_mm: [0.97601453382, -1.39310897056, 0.345192884412]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5021, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
- id: cam2
  intrinsics: {alpha: 602.245665469, cx: 256.040947496, cy: 256.666413976, k1: -0.120318207434, k2: 0.0299981292867,
    p1: -0.000255251270903, p2: 0.000325683381894, width: 512, height: 512}
  head:
    base:
      rotation_deg: [174.106946535, -46.5706210926, 0.219545098222]
      translation_mm: [-2855.52967716, 1650.45155681, 3002.55791806]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 89.963666746, d_mm: 0.0, a_mm: -1.85630602773}
    mount:
      rotation_deg: [-0.107015541819, 89.8523512866, 0.0681344496515]
      translation_mm: [0.0766369113662, -1.8613689656, 1.51317226977]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5022, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
- id: cam3
  intrinsics: {alpha: 600.096377321, cx: 254.467022446, cy: 257.085566894, k1: -0.120299207804, k2: 0.031795017846,
    p1: -0.000129475300015, p2: -0.000301000076392, width: 512, height: 512}
  head:
    base:
      rotation_deg: [173.900466181, 46.5576593871, 0.10058344096]
      translation_mm: [-2857.55042709, -1650.69047192, 3002.51497408]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 89.8610652867, d_mm: 0.0, a_mm: -1.33716950384}
    mount:
      rotation_deg: [-0.0701654985226, 89.8577754268, -0.0623828595334]
      translation_mm: [-2.09351570652, -3.02249035585, 0.828666391124]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5023, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
- id: cam4
  intrinsics: {alpha: 594.418013033, cx: 254.670201572, cy: 258.900739207, k1: -0.119174099723, k2: 0.0269251262648,
    p1: -6.68134164672e-05, p2: -0.000229367182277, width: 512, height: 512}
  head:
    base:
      rotation_deg: [126.892619309, 127.672436123, 0.00261659029538]
      translation_mm: [-3.01680550206, -3299.21176882, 3002.88540487]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 90.0423560511, d_mm: 0.0, a_mm: 2.00488426109}
    mount:
      rotation_deg: [-0.0653905967859, 89.8915296942, -0.274013361809]
      translation_mm: [-0.128878635554, 1.15702716748, -0.223142597182]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [-0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5024, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
- id: cam5
  intrinsics: {alpha: 598.551230072, cx: 252.165691656, cy: 256.041882562, k1: -0.119204930076, k2: 0.0271470197643,
    p1: -0.000356621062348, p2: -4.38335270119e-05, width: 512, height: 512}
  head:
    base:
      rotation_deg: [47.0838309821, 173.836178375, -0.275632185634]
      translation_mm: [2856.18205577, -1648.76196984, 3002.77902232]
    pan: {theta_offset_deg: 0.0, alpha_deg: 0.0, d_mm: 0.0, a_mm: 0.0}
    tilt: {theta_offset_deg: 0.0, alpha_deg: 89.9261829461, d_mm: 0.0, a_mm: -0.623377101375}
    mount:
      rotation_deg: [-0.221689513867, 89.802055695, 0.0896217003418]
      translation_mm: [1.94392275992, 1.67959482821, 0.523388089765]
    pan_limits_deg: [-170.0, 170.0]
    tilt_limits_deg: [-10.0, 85.0]
  home_deg: [0.0, 31.218403]
  driver: {protocol: tcp, host: 127.0.0.1, port: 5025, serial_device: '', baud: 115200, pan_unit: 1, tilt_unit: 2,
    register_map: default, parity: N, data_bits: 8, stop_bits: 1, response_timeout_ms: 20.0, retries: 1}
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
outputs: {take_dir: takes, flush_every_frames: 262}
register_maps: {}
