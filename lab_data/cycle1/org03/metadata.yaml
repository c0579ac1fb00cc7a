design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 3). picture 1: elevation
  -33.5, azimuth -101.9, rotation 1.4 deg; picture 2: elevation 1.9, azimuth -110.5,
  rotation 21.0 deg'
um_per_px: 8.34
images:
- orientation: ventral (oblique)
  um_per_px: 8.34
  file: images/org03_1.png
  channels: composite
- orientation: lateral
  um_per_px: 11.6578
  file: images/org03_2.png
  channels: composite
tracks:
- file: tracks/org03_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 173.401
- file: tracks/org03_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: 26.745
- file: tracks/org03_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 74.44
- file: tracks/org03_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: 29.072
