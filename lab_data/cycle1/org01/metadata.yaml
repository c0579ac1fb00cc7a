design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 1). picture 1: elevation
  -18.9, azimuth -83.0, rotation 14.0 deg; picture 2: elevation 52.9, azimuth -74.4,
  rotation 12.8 deg'
um_per_px: 9.6018
images:
- orientation: lateral
  um_per_px: 9.6018
  file: images/org01_1.png
  channels: composite
- orientation: dorsal (oblique)
  um_per_px: 10.0403
  channels: fitc+tritc
  fitc: images/org01_2_fitc.png
  tritc: images/org01_2_tritc.png
tracks:
- file: tracks/org01_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 17.645
- file: tracks/org01_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: 134.121
- file: tracks/org01_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 79.081
- file: tracks/org01_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -23.6
