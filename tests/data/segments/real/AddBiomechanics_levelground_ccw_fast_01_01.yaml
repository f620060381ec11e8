# Segments of AddBiomechanics_levelground_ccw_fast_01_01.trc (Camargo et al. 2021, Georgia Tech:
# lower body, 28 markers, 3-marker thigh and shank clusters; the file is in metres). Lateral knee
# and ankle markers are extras of the parts they join.
up: y
parts:
  pelvis: [L_ASIS, R_ASIS, L_PSIS, R_PSIS]
  lthigh: [L_Thigh_Upper, L_Thigh_Front, L_Thigh_Rear]
  rthigh: [R_Thigh_Upper, R_Thigh_Front, R_Thigh_Rear]
  lshank: [L_Shank_Upper, L_Shank_Front, L_Shank_Rear]
  rshank: [R_Shank_Upper, R_Shank_Front, R_Shank_Rear]
  lfoot: [L_Heel, L_Toe_Lat, L_Toe_Med, L_Toe_Tip]
  rfoot: [R_Heel, R_Toe_Lat, R_Toe_Med, R_Toe_Tip]
links:
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  L_Knee_Lat: [lthigh, lshank]
  R_Knee_Lat: [rthigh, rshank]
  L_Ankle_Lat: [lshank, lfoot]
  R_Ankle_Lat: [rshank, rfoot]
