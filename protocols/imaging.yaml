# Imaging and tracking plan (thesis 7.4 "Transferability Filter", S9.1, Fig. S8).
# Produces exactly what the transferability stage reads from
# lab_data/cycle{N}/{organism}/ (layout: pipeline/protocol/imaging_plan.py).
format: xenoloop.imaging/1
organisms:
  value: 6
  source: 'S9.1: "Six reconfigurable organisms were built which embodied this design."'
image_orientations:
  value: [dorsal, ventral, lateral_left, lateral_right]
  source: >-
    S9.1 / Fig. S8: organisms were "imaged in multiple orientations"; the
    structural error was averaged "across all four images of the organism".
    Which four views is not given in the thesis (lab choice).
channels:
  value:
    FITC: {tissue: passive, reporter: GFPIII, colour: green}
    TRITC: {tissue: contractile, reporter: tdTomato, colour: red}
  source: >-
    7.4: "The tdTomato lineage tracer was imaged using a standard TRITC filter
    cube ... GFPIII signal was imaged with a standard FITC filter cube to verify
    epidermal cell location"; S9.1: "Channels were then overlaid in ImageJ".
composite:
  value: true
  source: 'S9.1: "Channels were then overlaid in ImageJ to create the final composite image for analysis."'
image_format:
  value: png
  source: "Not in the thesis (file format chosen for the transfer stage reader)."
track_runs_upright:
  value: 5
  source: 'S9.1: "four organisms were evaluated five times while upright, and five times inverted".'
track_runs_inverted:
  value: 5
  source: 'S9.1 (as above); inverted = "rotated 180° about the transverse plane (placed on its back)".'
track_duration_s:
  value: 600
  source: 'S9.1: "They were imaged live for 10 minutes".'
video_fps:
  value: 30
  source: 'S9.1: "Videos were captured using a Sony IMX234 at a sample rate of 30 fps."'
imaging_temperature_C:
  value: 20
  source: '7.4: "All samples were imaged live in 0.75x MMR at 20°C".'
imaging_medium:
  value: 0.75x MMR
  source: "7.4"
tracking_software:
  value: Noldus Ethovision 14
  source: "7.4; Table S3 item 6"
smoothing_sigma_s:
  value: 30
  source: >-
    S9.1: "smoothed using a one-dimensional gaussian filter with a kernel
    standard deviation of 30 seconds" (applied by the transfer stage; export
    the RAW tracks).
