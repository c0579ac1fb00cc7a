design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 3). picture 1: elevation
  -33.5, azimuth -101.9, rotation 1.4 deg; picture 2: elevation 17.1, azimuth -68.4,
  rotation 6.5 deg'
um_per_px: 8.34
images:
- orientation: ventral (oblique)
  um_per_px: 8.34
  file: images/org03_1.png
  channels: composite
- orientation: lateral
  um_per_px: 11.0804
  file: images/org03_2.png
  channels: composite
tracks:
- file: tracks/org03_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 103.826
- file: tracks/org03_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -30.628
- file: tracks/org03_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: -25.079
- file: tracks/org03_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: 17.916
