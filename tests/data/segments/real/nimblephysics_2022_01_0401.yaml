# Segments of nimblephysics_2022_01_0401.c3d (Vicon Nexus 2.12, 40 markers: 4-marker thigh and
# shank clusters). Femoral epicondyles and malleoli are extras of the parts they join.
up: z
parts:
  trunk: [C7, CLAV, LSHL, RSHL]
  pelvis: [LASI, RASI, LPSI, RPSI]
  lthigh: [LTH1, LTH2, LTH3, LTH4]
  rthigh: [RTH1, RTH2, RTH3, RTH4]
  lshank: [LSH1, LSH2, LSH3, LSH4]
  rshank: [RSH1, RSH2, RSH3, RSH4]
  lfoot: [LCAL, LCUN, LMT5, LTOE]
  rfoot: [RCAL, RCUN, RMT5, RTOE]
links:
  - [trunk, pelvis]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  LLKN: [lthigh, lshank]
  LMKN: [lthigh, lshank]
  RLKN: [rthigh, rshank]
  RMKN: [rthigh, rshank]
  LLAK: [lshank, lfoot]
  LMAK: [lshank, lfoot]
  RLAK: [rshank, rfoot]
  RMAK: [rshank, rfoot]
