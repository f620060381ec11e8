# Segments of MOtoNMS_Cross-Overs_2.c3d (UWA, FullLowerBody_Triad_ExtraPel_Par: triads on the
# upper arms, forearms, thighs and shanks, an acromion triad per shoulder, hand markers). The
# subject is in view in a third of the frames; T10, RPSI, the left forearm and hand and the right
# shank triad are not seen in the first 40 % of those frames, so a model fitted there cannot hold
# them: they are left out, the right foot links to the right thigh. The 32 unlabeled *NN
# trajectories are not used (the evaluation feeds them as distractors).
up: z
parts:
  trunk: [C7, CLAV, STRN]
  pelvis: [LASI, RASI, LPSI, SACR]
  lshoulder: [LACR, LASH, LPSH]
  rshoulder: [RACR, RASH, RPSH]
  lupperarm: [LUA1, LUA2, LUA3]
  rupperarm: [RUA1, RUA2, RUA3]
  rforearm: [RFA1, RFA2, RFA3]
  rhand: [RCAR, RHNR, RHNU]
  lthigh: [LTH1, LTH2, LTH3]
  rthigh: [RTH1, RTH2, RTH3]
  lshank: [LTB1, LTB2, LTB3]
  lfoot: [LCAL, LMT1, LMT5]
  rfoot: [RCAL, RMT1, RMT5]
links:
  - [trunk, pelvis]
  - [trunk, lshoulder]
  - [trunk, rshoulder]
  - [lshoulder, lupperarm]
  - [rshoulder, rupperarm]
  - [rupperarm, rforearm]
  - [rforearm, rhand]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rfoot]
  - [lshank, lfoot]
