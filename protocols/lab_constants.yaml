# xenoloop lab constants for the realizability generator (thesis ch. 7, 7.4
# "Realizability Generator", S8, Fig. S6, S18, Tables S1-S3).
#
# A lab edits THIS file (or a copy passed with --constants), not code.
# Every entry is {value, unit, source}; `source` quotes or cites the thesis
# (Kriegman 2020, "Design for an Increasingly Protean Machine", ch. 7).
# Where the thesis gives no number the entry says so in `source` and the value
# is either null (the protocol then prints "not set") or an explicitly marked
# lab choice / derived value with its derivation.
format: xenoloop.lab_constants/1

scale:
  body_length_um:
    value: 750
    unit: um
    source: >-
      S7.2: "the organisms typically have body diameters in the range 750±100 μm
      at the time of initial cutting and 850±100 μm after four days of healing".
      The protocol scales the design so its longest axis is this length at cutting.
  body_length_range_um:
    value: [750, 850]
    unit: um
    source: "S7.2 (at initial cutting 750±100 μm; after four days 850±100 μm)."
  min_concavity_um:
    value: 100
    unit: um
    source: >-
      7.4 Build Filter / S7.2, Fig. S7: "concavities with a width of 100μm or
      greater ... produced stable long term deformations".
  concavity_warn_factor:
    value: 1.5
    unit: "-"
    source: >-
      Not in the thesis (lab choice): a remaining concavity narrower than
      factor × min_concavity_um is flagged "near the limit".

cells:
  cell_diameter_um:
    value: 30
    unit: um
    source: >-
      Video S2: "the outer ectodermal layer ... is manually separated from the
      inner cell layers (approximately 30μm in diameter)".
  packing_fraction:
    value: 0.64
    unit: "-"
    source: >-
      Not stated in the thesis. Derived: 10,000 cells (Fig. S18) of 30 μm
      (Video S2) filling a sphere of 750 μm (the upper end of the 650-750 μm
      aggregate diameter at shaping, Video S2) gives 0.64, which is also random
      close packing of spheres. Cells per volume = packing_fraction / (π/6 d³).
  aggregate_cells:
    value: 10000
    unit: cells
    source: 'Fig. S18: "the organisms were carved in vivo from a 10000 cell sphere".'
  final_body_cells:
    value: 5000
    unit: cells
    source: 'Fig. S18: "their final geometries contain about 5000 cells".'
  aggregate_diameter_range_um:
    value: [650, 750]
    unit: um
    source: 'Video S2: "define the rough shape of the transferred design (650μm- 750μm in diameter)".'

donors:
  animal_caps_pooled:
    value: 5
    unit: caps
    source: '7.4: "Material from five animal caps was pooled" (shaping experiments).'
  cells_per_animal_cap:
    value: 2000
    unit: cells
    source: >-
      Not stated in the thesis. Derived: five pooled caps (7.4) make the
      ~10,000-cell aggregate (Fig. S18), so 10,000 / 5 = 2,000 cells per cap.
  animal_caps_per_stacked_organism:
    value: 2
    unit: caps
    source: >-
      7.4: "Presumptive heart tissue was then placed between two Notch ICD
      injected animal caps".
  heart_fields_per_stacked_organism:
    value: 1
    unit: heart fields
    source: '7.4: the presumptive heart-field of a stage 23-24 tdTomato embryo, placed between two caps.'
  cells_per_heart_field:
    value: 2500
    unit: cells
    source: >-
      Not stated in the thesis; replace it with your lab's count. Derived: the
      stacked recipe uses one presumptive heart field per organism (7.4), whose
      final body holds about 5,000 cells (Fig. S18) and is at most 50 %
      contractile (build filter B3, S7.2), so one heart field supplies about
      5,000 x 0.5 = 2,500 cardiac cells. Set it to null to plan one heart field
      per organism regardless of the cardiac volume.
  safety_margin:
    value: 0.5
    unit: fraction
    source: >-
      Not in the thesis (lab choice): extra donor embryos/caps/heart fields to
      cover failed injections, damaged caps and failed builds (0.5 = +50 %).
  organisms_per_design:
    value: 6
    unit: organisms
    source: 'S9.1: "Six reconfigurable organisms were built which embodied this design."'

build:
  well_diameter_um:
    value: 1000
    unit: um
    source: 'S8.2: "Dissociated cells were then transferred to a 1mm depression".'
  healing_time_h:
    value: 1
    unit: h
    source: '7.4: "the three layers were allowed to heal for one hour at 22°C".'
  healing_temperature_C:
    value: 22
    unit: °C
    source: '7.4: "allowed to heal for one hour at 22°C".'
  shaping_duration_h:
    value: 3
    unit: h
    source: '7.4: "Tissue was reshaped as necessary for three hours".'
  electrode_tip_um:
    value: 13
    unit: um
    source: '7.4 / Table S2: "MC-2010 micro cautery instrument with 13 micron wire electrodes".'
  upsample:
    value: 1
    unit: "sub-voxels per voxel edge"
    source: >-
      Not in the thesis (plan resolution): the cautery plan is computed at
      design resolution (1) or on a finer lattice (k sub-voxels per edge);
      Fig. S18 notes designs can be upscaled while preserving geometry.

# Tools of the cautery plan and their settings (7.4, Table S2, Video S2). The
# rough shape is trimmed with the cautery, the final features with forceps.
shaping:
  cautery_tool:
    value: MC-2010 micro cautery with a 13-Y1 13 µm wire-tip electrode (Protech International)
    unit: ""
    source: >-
      7.4: "MC-2010 micro cautery instrument with 13 micron wire electrodes
      (Protech International Inc., MC-2010, 13-Y1 wire tip cautery
      electrode)"; Table S2 items 3-4; Video S2: "a microcautery device is
      utilized to define the rough shape of the transferred design".
  cautery_setting:
    value: null
    unit: ""
    source: >-
      Not in the thesis: the MC-2010's output setting is not given. Set the
      lowest setting that cuts cleanly, write it here, and it is printed with
      every cautery cut.
  forceps_tool:
    value: "Dumont 11241-30 #4 microsurgery forceps"
    unit: ""
    source: >-
      7.4: "microsurgery forceps (Dumont, 11241-30 #4)"; Table S2 item 1;
      Video S2: "microsurgery forceps are then used to sculpt the final
      features".
  forceps_setting:
    value: tips freshly sharpened on the forceps sharpening stone (Fine Science Tools 29008-22)
    unit: ""
    source: "Table S2 item 2 (forceps sharpening stone); how often to sharpen is not in the thesis."
