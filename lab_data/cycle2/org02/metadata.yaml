design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2027, organism 2, built wrong: cardiac
  layered too deep). picture 1: elevation 47.3, azimuth -114.6, rotation 1.1 deg;
  picture 2: elevation 23.4, azimuth -84.8, rotation 13.1 deg'
um_per_px: 7.9901
images:
- orientation: dorsal (oblique)
  um_per_px: 7.9901
  file: images/org02_1.png
  channels: composite
- orientation: lateral
  um_per_px: 7.377
  file: images/org02_2.png
  channels: composite
tracks:
- file: tracks/org02_upright_1.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: 72.086
- file: tracks/org02_upright_2.csv
  orientation: upright
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: 21.886
- file: tracks/org02_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 1
  body_axis_deg: -11.138
- file: tracks/org02_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: px
  um_per_px: 2.5
  trial: 2
  body_axis_deg: -83.053
