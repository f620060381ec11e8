# Segments of pyCGM_Movement_trial.c3d (Plug-in Gait full body, 39 markers). Joint markers are
# shared: LELB/RELB by upper arm and forearm, LANK/RANK by shank and foot. Thigh wands and
# fingers are extras. The *NNN unlabeled trajectories and virtual points are not used.
up: z
parts:
  head: [LFHD, RFHD, LBHD, RBHD]
  trunk: [C7, T10, CLAV, STRN, RBAK]
  pelvis: [LASI, RASI, LPSI, RPSI]
  lupperarm: [LSHO, LUPA, LELB]
  rupperarm: [RSHO, RUPA, RELB]
  lforearm: [LELB, LFRM, LWRA, LWRB]
  rforearm: [RELB, RFRM, RWRA, RWRB]
  lshank: [LKNE, LTIB, LANK]
  rshank: [RKNE, RTIB, RANK]
  lfoot: [LANK, LHEE, LTOE]
  rfoot: [RANK, RHEE, RTOE]
links:
  - [head, trunk]
  - [trunk, pelvis]
  - [trunk, lupperarm]
  - [trunk, rupperarm]
  - [lupperarm, lforearm]
  - [rupperarm, rforearm]
  - [pelvis, lshank]
  - [pelvis, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  LTHI: [pelvis, lshank]
  RTHI: [pelvis, rshank]
  LFIN: [lforearm]
  RFIN: [rforearm]
