design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2026, organism 1). picture 1: elevation
  -18.9, azimuth -83.0, rotation 14.0 deg; picture 2: elevation 25.9, azimuth -67.5,
  rotation 8.3 deg'
um_per_px: 9.6018
images:
- orientation: lateral
  um_per_px: 9.6018
  file: images/org01_1.png
  channels: composite
- orientation: lateral
  um_per_px: 10.2209
  channels: fitc+tritc
  fitc: images/org01_2_fitc.png
  tritc: images/org01_2_tritc.png
tracks:
- file: tracks/org01_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: -20.23
- file: tracks/org01_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -94.263
- file: tracks/org01_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: -151.948
- file: tracks/org01_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: 124.388
