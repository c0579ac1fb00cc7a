design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2027, organism 1, built wrong: cardiac
  layered too deep). picture 1: elevation -34.3, azimuth -95.7, rotation 2.5 deg;
  picture 2: elevation 8.6, azimuth -103.9, rotation 13.5 deg'
um_per_px: 8.9573
images:
- orientation: ventral (oblique)
  um_per_px: 8.9573
  file: images/org01_1.png
  channels: composite
- orientation: lateral
  um_per_px: 8.2131
  channels: fitc+tritc
  fitc: images/org01_2_fitc.png
  tritc: images/org01_2_tritc.png
tracks:
- file: tracks/org01_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 103.559
- file: tracks/org01_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -88.891
- file: tracks/org01_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 84.317
- file: tracks/org01_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -11.276
