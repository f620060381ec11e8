# Segments of MOtoNMS_Walking4.c3d (BTS, Padova: anatomical markers only, 30). Thigh: greater
# trochanter and femoral epicondyles; shank: fibula head, tibial tuberosity, malleoli; foot:
# calcaneus and metatarsal heads. L5 joins the pelvis and the trunk.
up: y
parts:
  trunk: [C7, RA, LA]
  pelvis: [RASIS, LASIS, RPSIS, LPSIS]
  lthigh: [LGT, LLE, LME]
  rthigh: [RGT, RLE, RME]
  lshank: [LHF, LTT, LLM, LMM]
  rshank: [RHF, RTT, RLM, RMM]
  lfoot: [LCA, LVMH, LIMH, LIIT]
  rfoot: [RCA, RVMH, RIMH, RIIT]
links:
  - [trunk, pelvis]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  L5: [pelvis, trunk]
