# Segments of nimblephysics_c3d_Trimmed_RHJC1.c3d (Motion Analysis Cortex, Stanford-style full
# body, 48 markers named FullBody_dynamic:<marker>). Knees and ankles are extras of the parts
# they join; elbows belong to the upper arm. The left shank has 3 cluster markers, the right 4.
up: z
parts:
  trunk: ["FullBody_dynamic:C7", "FullBody_dynamic:Sternum", "FullBody_dynamic:R_Shoulder", "FullBody_dynamic:L_Shoulder"]
  pelvis: ["FullBody_dynamic:r.ASIS", "FullBody_dynamic:r.PSIS", "FullBody_dynamic:L.ASIS", "FullBody_dynamic:L.PSIS"]
  rupperarm: ["FullBody_dynamic:R_humerus", "FullBody_dynamic:R_elbow_med", "FullBody_dynamic:R_elbow_lat"]
  lupperarm: ["FullBody_dynamic:L_humerus", "FullBody_dynamic:L_elbow_med", "FullBody_dynamic:L_elbow_lat"]
  rforearm: ["FullBody_dynamic:R_forearm", "FullBody_dynamic:R_wrist_radius", "FullBody_dynamic:R_wrist_ulna"]
  lforearm: ["FullBody_dynamic:L_forearm", "FullBody_dynamic:L_wrist_radius", "FullBody_dynamic:L_wrist_ulna"]
  rthigh: ["FullBody_dynamic:r_thigh1", "FullBody_dynamic:r_thigh2", "FullBody_dynamic:r_thigh3", "FullBody_dynamic:r_thigh4", "FullBody_dynamic:r_thigh5"]
  lthigh: ["FullBody_dynamic:L_thigh1", "FullBody_dynamic:L_thigh2", "FullBody_dynamic:L_thigh3", "FullBody_dynamic:L_thigh4"]
  rshank: ["FullBody_dynamic:r_shank_antsup", "FullBody_dynamic:r_sh2", "FullBody_dynamic:r_sh3", "FullBody_dynamic:r_sh4"]
  lshank: ["FullBody_dynamic:L_shank_antsup", "FullBody_dynamic:L_sh2", "FullBody_dynamic:L_sh3"]
  rfoot: ["FullBody_dynamic:r_calc", "FullBody_dynamic:r_5meta", "FullBody_dynamic:r_toe", "FullBody_dynamic:r_band_shoe"]
  lfoot: ["FullBody_dynamic:L_calc", "FullBody_dynamic:L_5meta", "FullBody_dynamic:L_toe", "FullBody_dynamic:L_band_shoe"]
links:
  - [trunk, pelvis]
  - [trunk, rupperarm]
  - [trunk, lupperarm]
  - [rupperarm, rforearm]
  - [lupperarm, lforearm]
  - [pelvis, rthigh]
  - [pelvis, lthigh]
  - [rthigh, rshank]
  - [lthigh, lshank]
  - [rshank, rfoot]
  - [lshank, lfoot]
extras:
  "FullBody_dynamic:r_knee": [rthigh, rshank]
  "FullBody_dynamic:L_knee": [lthigh, lshank]
  "FullBody_dynamic:r_ankle": [rshank, rfoot]
  "FullBody_dynamic:L_ankle": [lshank, lfoot]
