design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 4). picture 1: elevation
  22.5, azimuth -114.4, rotation 6.4 deg; picture 2: elevation 22.4, azimuth -66.9,
  rotation 21.5 deg'
um_per_px: 10.9908
images:
- orientation: lateral
  um_per_px: 10.9908
  file: images/org04_1.png
  channels: composite
- orientation: lateral
  um_per_px: 11.1976
  file: images/org04_2.png
  channels: composite
tracks:
- file: tracks/org04_upright_1.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: -67.833
- file: tracks/org04_upright_2.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 77.071
- file: tracks/org04_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: -38.585
- file: tracks/org04_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: -68.248
