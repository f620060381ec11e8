# Segments of opensim-core_constraintTest.trc (treadmill running, 42 physical markers; the
# computed R_HJC/L_HJC are not used). Elbows are shared by upper arm and forearm; knees and
# ankles are extras.
up: y
parts:
  trunk: [R.Clavicle, L.Clavicle, L.Scapula]
  pelvis: [R.ASIS, R.PSIS, S2, L.PSIS, L.ASIS]
  rupperarm: [R.Shoulder, R.Bicep, R.Elbow]
  lupperarm: [L.Shoulder, L.Bicep, L.Elbow]
  rforearm: [R.Elbow, R.Forearm, R.Wrist]
  lforearm: [L.Elbow, L.Forearm, L.Wrist]
  rthigh: [R.TH1, R.TH2, R.TH3]
  lthigh: [L.TH1, L.TH2, L.TH3, L.TH4]
  rshank: [R.SH1, R.SH2, R.SH3, R.SH4]
  lshank: [L.SH1, L.SH2, L.SH3]
  rfoot: [R.Heel, R.MT1, R.MT5]
  lfoot: [L.Heel, L.MT1, L.MT5]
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
  R.Knee: [rthigh, rshank]
  L.Knee: [lthigh, lshank]
  R.Ankle: [rshank, rfoot]
  L.Ankle: [lshank, lfoot]
