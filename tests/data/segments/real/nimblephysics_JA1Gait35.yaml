# Segments of nimblephysics_JA1Gait35.c3d (AIS sprint, AIS-MUProject set, 51 markers). Elbows are
# shared by upper arm and forearm; epicondyles, patellae and malleoli are extras. The two
# unlabeled *52/*53 are not used.
up: z
parts:
  trunk: [C7, T7, MAN]
  pelvis: [RASI, LASI, SACR, P1, P2, P3]
  lupperarm: [LSH, LARM, LELB]
  rupperarm: [RSH, RARM, RELB]
  lforearm: [LELB, LFOREARM, LWR]
  rforearm: [RELB, RFOREARM, RWR]
  lthigh: [LTHLP, LTHLD, LTHAP, LTHAD]
  rthigh: [RTHLP, RTHLD, RTHAP, RTHAD]
  lshank: [LTIAP, LTIAD, LTILAT]
  rshank: [RTIAP, RTIAD, RTILAT]
  lfoot: [LHEEL, LMFS, LMFL, LP1MT, LP5MT, LTOE]
  rfoot: [RHEEL, RMFS, RMFL, RP1MT, RP5MT, RTOE]
links:
  - [trunk, pelvis]
  - [trunk, lupperarm]
  - [trunk, rupperarm]
  - [lupperarm, lforearm]
  - [rupperarm, rforearm]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  LLEPI: [lthigh, lshank]
  RLEPI: [rthigh, rshank]
  LPAT: [lthigh, lshank]
  RPAT: [rthigh, rshank]
  LLMAL: [lshank, lfoot]
  RLMAL: [rshank, rfoot]
