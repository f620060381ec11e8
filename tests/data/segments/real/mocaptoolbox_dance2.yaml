# Segments of mocaptoolbox_dance2.trc (Qualisys, Jyvaskyla: 28 markers, no upper-arm or thigh
# markers). Forearm: elbow and the two wrist markers; foot: ankle, little and big toe. The
# forearms link to the trunk and the feet to the pelvis across the missing segment; knees and
# fingers are extras.
up: z
parts:
  head: [Head_FL, Head_FR, Head_BL, Head_BR]
  trunk: [Shoulder_L, Shoulder_R, Spine, Sternum]
  pelvis: [Hip_FL, Hip_FR, Hip_BL, Hip_BR]
  lforearm: [Elbow_L, Radius_L, Ulna_L]
  rforearm: [Elbow_R, Radius_R, Ulna_R]
  lfoot: [Ankle_L, Pinkie_L, BigToe_L]
  rfoot: [Ankle_R, Pinkie_R, BigToe_R]
links:
  - [head, trunk]
  - [trunk, pelvis]
  - [trunk, lforearm]
  - [trunk, rforearm]
  - [pelvis, lfoot]
  - [pelvis, rfoot]
extras:
  Finger_L: [lforearm]
  Finger_R: [rforearm]
  Knee_L: [pelvis, lfoot]
  Knee_R: [pelvis, rfoot]
