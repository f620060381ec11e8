# Segments of MOtoNMS_Walking4.c3d (BTS, Padova: anatomical markers only, 30). Thigh: greater
# trochanter and femoral epicondyles; shank: fibula head, tibial tuberosity, malleoli; foot:
# calcaneus and metatarsal heads. L5 joins the pelvis and the trunk. RVMH and RIMH are seen in
# 4-6 of the first 40 % of the frames, too few to fit a right foot: the right foot markers are
# extras of the shank. The thigh and shank markers keep exact distances (0.0 mm range): BTS
# likely rebuilt them from technical clusters.
up: y
parts:
  trunk: [C7, RA, LA]
  pelvis: [RASIS, LASIS, RPSIS, LPSIS]
  lthigh: [LGT, LLE, LME]
  rthigh: [RGT, RLE, RME]
  lshank: [LHF, LTT, LLM, LMM]
  rshank: [RHF, RTT, RLM, RMM]
  lfoot: [LCA, LVMH, LIMH, LIIT]
links:
  - [trunk, pelvis]
  - [pelvis, lthigh]
  - [pelvis, rthigh]
  - [lthigh, lshank]
  - [rthigh, rshank]
  - [lshank, lfoot]
extras:
  L5: [pelvis, trunk]
  RCA: [rshank]
  RIIT: [rshank]
  RVMH: [rshank]
  RIMH: [rshank]
