design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2027, organism 4, built wrong: cardiac
  layered too deep). picture 1: elevation -17.2, azimuth -107.9, rotation 5.4 deg;
  picture 2: elevation 33.7, azimuth -67.6, rotation 7.4 deg'
um_per_px: 9.1821
images:
- orientation: lateral
  um_per_px: 9.1821
  file: images/org04_1.png
  channels: composite
- orientation: lateral
  um_per_px: 10.2948
  file: images/org04_2.png
  channels: composite
tracks:
- file: tracks/org04_upright_1.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: -49.041
- file: tracks/org04_upright_2.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: -77.232
- file: tracks/org04_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: 99.864
- file: tracks/org04_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 60.219
