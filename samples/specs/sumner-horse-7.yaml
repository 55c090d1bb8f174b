# Marker spec for the Sumner horse gallop (../shared/data/sumner-horse-gallop/): the 7 markers
# of the VHDC horse motion capture (../shared/data/vhdc-horse-markers/), by name, at the vertices
# the data README suggests (0-based). Use with meshsteer train / animate / markers-from-mesh.
markers:              # name in the marker files -> vertex of the mesh (0-based)
  head: 5229
  withers: 2884
  sacrum: 21
  hoof_fl: 2092
  hoof_fr: 2756
  hoof_hl: 6543
  hoof_hr: 7554
reference: [sacrum, withers]       # the nearly rigid reference edge
limbs:                             # simple paths in the marker graph
  - [withers, hoof_fl]
  - [withers, hoof_fr]
  - [sacrum, hoof_hl]
  - [sacrum, hoof_hr]
  - [withers, head]
