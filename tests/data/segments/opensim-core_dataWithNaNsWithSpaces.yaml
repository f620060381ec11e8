# Segments of opensim-core_dataWithNaNsWithSpaces.trc (Stanford running set, 42 markers).
# Elbow epicondyles are extras of the upper arm and forearm.
up: y
parts:
  trunk: [LACR, RACR, CLAV, C7]
  pelvis: [LASI, RASI, LPSI, RPSI]
  rupperarm: [RUA1, RUA2, RUA3]
  lupperarm: [LUA1, LUA2, LUA3]
  rforearm: [RFAsuperior, RFAradius, RFAulna]
  lforearm: [LFAsuperior, LFAradius, LFAulna]
  rthigh: [RTH1, RTH2, RTH3]
  lthigh: [LTH1, LTH2, LTH3]
  rshank: [RTB1, RTB2, RTB3]
  lshank: [LTB1, LTB2, LTB3]
  rfoot: [RCAL, RTOE, RMT5]
  lfoot: [LCAL, LTOE, LMT5]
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
  RLEL: [rupperarm, rforearm]
  RMEL: [rupperarm, rforearm]
  LLEL: [lupperarm, lforearm]
  LMEL: [lupperarm, lforearm]
