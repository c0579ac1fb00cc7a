design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 2). picture 1: elevation
  9.1, azimuth -69.9, rotation 21.9 deg; picture 2: elevation -16.4, azimuth -66.1,
  rotation 7.2 deg'
um_per_px: 7.9714
images:
- orientation: lateral
  um_per_px: 7.9714
  file: images/org02_1.png
  channels: composite
- orientation: lateral
  um_per_px: 7.9443
  file: images/org02_2.png
  channels: composite
tracks:
- file: tracks/org02_upright_1.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: 131.659
- file: tracks/org02_upright_2.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 153.949
- file: tracks/org02_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: 51.81
- file: tracks/org02_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 11.214
