# Marker spec for the paper's Figure 1 with the procedural horse (`meshsteer synth --preset
# horse-gallop-mesh`, 10k vertices, creature seed 0): two people walking one behind the other
# (`meshsteer synth --preset two-performers-3cam`) steer it. The front performer's head, upper
# back and feet steer the horse's head, withers and forelegs; the rear performer's lower back
# and feet its sacrum and hind legs (left foot -> left hoof). Vertices are the horse's named
# markers (its marker_spec.yaml); samples/scene/scene_world.h TwoPerformerHorseSpecYaml writes
# this file, and scene_two_performers_test checks that it still matches the horse.
# Use with: meshsteer train --mesh GALLOP/mesh --markers TAKE/markers.csv --spec THIS_FILE ...
markers:   # performer marker (two-performer scene) -> horse vertex (0-based)
  front_head: 9129   # the horse's head
  front_upper_back: 5865   # the horse's withers
  rear_pelvis: 2741   # the horse's sacrum
  front_foot_l: 7182   # the horse's hoof_fl
  front_foot_r: 7177   # the horse's hoof_fr
  rear_foot_l: 2248   # the horse's hoof_hl
  rear_foot_r: 2153   # the horse's hoof_hr
reference: [rear_pelvis, front_upper_back]   # sacrum - withers, nearly rigid
limbs:
  - [front_upper_back, front_foot_l]
  - [front_upper_back, front_foot_r]
  - [rear_pelvis, rear_foot_l]
  - [rear_pelvis, rear_foot_r]
  - [front_upper_back, front_head]
