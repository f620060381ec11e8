# Segments of trc-data-reader_test_file_03.trc (Motion Analysis TRC of a game-animation crouch
# run, 46 markers). The four Floor markers are a static frame on the floor: a rigid part with no
# links. Thigh, knee and single back/belly markers are extras.
up: y
parts:
  head: [HeadTop, ForeHead, LFrontHead, RFrontHead]
  trunk: [TopSpine, Sternum, Scapula, MiddleBack]
  pelvis: [Root, Pelvis, LBackWaist, RBackWaist, LFrontWaist, RFrontWaist]
  lupperarm: [LShoulder, LBicep, LOuterElbow]
  rupperarm: [RShoulder, RBicep, ROuterElbow]
  lhand: [LHand, LWristPinky, LWristThumb]
  rhand: [RHand, RWristPinky, RWristThumb]
  lfoot: [LAnkle, LHeel, LOuterMeta, LToe]
  rfoot: [RAnkle, RHeel, ROuterMeta, RToe]
  floor: [Floor1, Floor2, Floor3, Floor4]
links:
  - [head, trunk]
  - [trunk, pelvis]
  - [trunk, lupperarm]
  - [trunk, rupperarm]
  - [lupperarm, lhand]
  - [rupperarm, rhand]
  - [pelvis, lfoot]
  - [pelvis, rfoot]
extras:
  LFShoulder: [trunk, lupperarm]
  RFShoulder: [trunk, rupperarm]
  LowerBack: [trunk, pelvis]
  Bellymarker: [pelvis]
  LThigh: [pelvis, lfoot]
  RThigh: [pelvis, rfoot]
  LOuterKnee: [pelvis, lfoot]
  ROuterKnee: [pelvis, rfoot]
