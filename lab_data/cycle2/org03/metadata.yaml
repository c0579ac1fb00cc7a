design_id: blob-example
date: synthetic
notes: 'SYNTHETIC (xenoloop virtual lab, seed 2027, organism 3, built wrong: cardiac
  layered too deep). picture 1: elevation 17.4, azimuth -114.2, rotation 29.5 deg;
  picture 2: elevation 43.2, azimuth -97.7, rotation 20.2 deg'
um_per_px: 7.9927
images:
- orientation: lateral
  um_per_px: 7.9927
  file: images/org03_1.png
  channels: composite
- orientation: dorsal (oblique)
  um_per_px: 10.2147
  file: images/org03_2.png
  channels: composite
tracks:
- file: tracks/org03_upright_1.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 67.242
- file: tracks/org03_upright_2.csv
  orientation: upright
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -79.315
- file: tracks/org03_inverted_1.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 1
  body_axis_deg: 52.746
- file: tracks/org03_inverted_2.csv
  orientation: inverted
  fps: 5.0
  units: um
  trial: 2
  body_axis_deg: -138.418
