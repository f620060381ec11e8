# Segments of nimblephysics_nick_freeform_001.c3d (Georgia Tech, a Vicon-style 53-marker
# animation set, names prefixed Nick01:). CLAV is never seen in the take and is left out.
# The wrist markers move with the hand (the forearm has only one marker, WRE, near the elbow).
# Shoulder, hip, ankle and WRE markers are extras of the parts they join.
up: y
parts:
  head: ["Nick01:ARIEL", "Nick01:LFHD", "Nick01:LBHD", "Nick01:RFHD", "Nick01:RBHD"]
  trunk: ["Nick01:C7", "Nick01:T10", "Nick01:STRN"]
  pelvis: ["Nick01:LFWT", "Nick01:LMWT", "Nick01:LBWT", "Nick01:RFWT", "Nick01:RMWT", "Nick01:RBWT"]
  lupperarm: ["Nick01:LUPA", "Nick01:LELB", "Nick01:LIEL"]
  rupperarm: ["Nick01:RUPA", "Nick01:RELB", "Nick01:RIEL"]
  lhand: ["Nick01:LOWR", "Nick01:LIWR", "Nick01:LIHAND", "Nick01:LOHAND"]
  rhand: ["Nick01:ROWR", "Nick01:RIWR", "Nick01:RIHAND", "Nick01:ROHAND"]
  lshank: ["Nick01:LSHN", "Nick01:LKNE", "Nick01:LKNI"]
  rshank: ["Nick01:RSHN", "Nick01:RKNE", "Nick01:RKNI"]
  lfoot: ["Nick01:LHEL", "Nick01:LMT5", "Nick01:LMT1", "Nick01:LTOE"]
  rfoot: ["Nick01:RHEL", "Nick01:RMT5", "Nick01:RMT1", "Nick01:RTOE"]
links:
  - [head, trunk]
  - [trunk, pelvis]
  - [trunk, lupperarm]
  - [trunk, rupperarm]
  - [lupperarm, lhand]
  - [rupperarm, rhand]
  - [pelvis, lshank]
  - [pelvis, rshank]
  - [lshank, lfoot]
  - [rshank, rfoot]
extras:
  "Nick01:LFSH": [trunk, lupperarm]
  "Nick01:LBSH": [trunk, lupperarm]
  "Nick01:RFSH": [trunk, rupperarm]
  "Nick01:RBSH": [trunk, rupperarm]
  "Nick01:LWRE": [lupperarm, lhand]
  "Nick01:RWRE": [rupperarm, rhand]
  "Nick01:LHIP": [pelvis, lshank]
  "Nick01:RHIP": [pelvis, rshank]
  "Nick01:LANK": [lshank, lfoot]
  "Nick01:RANK": [rshank, rfoot]
