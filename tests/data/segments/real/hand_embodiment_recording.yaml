# Segments of hand_embodiment_recording.tsv (DFKI, Qualisys QTM: a glove and a pillow). The back
# of the hand and the back plate are parts; the fingers (tip and middle each), elbow and
# shoulder are extras. The pillow's three markers are a prop: a rigid part with no links.
up: z
parts:
  hand: [hand_top, hand_left, hand_right]
  back: [back_top, back_left, back_right]
  pillow: [pillow_top, pillow_left, pillow_right]
extras:
  thumb_tip: [hand]
  thumb_middle: [hand]
  index_tip: [hand]
  index_middle: [hand]
  middle_tip: [hand]
  middle_middle: [hand]
  ring_tip: [hand]
  ring_middle: [hand]
  little_tip: [hand]
  little_middle: [hand]
  right_elbow: [hand, back]
  right_shoulder: [back]
