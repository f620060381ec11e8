# Segments of opensim-core_walking2.c3d (FULLBODY_2009: head, trunk, pelvis, 3-marker thigh and
# shank clusters, feet). All 30 physical markers; the 14 virtual points are not used.
up: z
parts:
  head: [LFHD, RFHD, LBHD, RBHD]
  trunk: [C7, T10, CLAV, STRN]
  pelvis: [LASI, RASI, LPSI, RPSI]
  lthigh: [LTH1, LTH2, LTH3]
  rthigh: [RTH1, RTH2, RTH3]
  lshank: [LTB1, LTB2, LTB3]
  rshank: [RTB1, RTB2, RTB3]
  lfoot: [LCAL, LMT1, LMT2]
  rfoot: [RCAL, RMT1, RMT2]
links:
  - [head, trunk]
  - [trunk, pelvis]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
