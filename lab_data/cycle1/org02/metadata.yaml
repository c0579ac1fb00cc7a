design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 2). picture 1: elevation
  9.1, azimuth -69.9, rotation 21.9 deg; picture 2: elevation 15.2, azimuth -73.2,
  rotation 4.7 deg'
um_per_px: 7.9714
images:
- orientation: lateral
  um_per_px: 7.9714
  file: images/org02_1.png
  channels: composite
- orientation: lateral
  um_per_px: 7.1616
  file: images/org02_2.png
  channels: composite
tracks:
- file: tracks/org02_upright_1.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: 31.53
- file: tracks/org02_upright_2.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 137.373
- file: tracks/org02_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: -120.329
- file: tracks/org02_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: -169.205
