# Build schedule template (thesis 7.4 "Realizability Generator", S8.2, Fig. S6,
# S9.1). Times are hours from the mRNA injection (t = 0, day 0). Each step
# starts `offset_h` after the START of step `after` (or at `start_h` when it has
# no `after`). `temperature_C` is where the tissue sits during the step.
# `method`: both | stacked | dissociated (which build method uses the step).
# Edit here, not in code. A null value means "not given in the thesis".
format: xenoloop.schedule/1
steps:
  - id: inject
    title: mRNA microinjection at the 4-cell stage
    start_h: 0
    duration_h: null
    temperature_C: null
    stage: "4-cell"
    method: both
    medium: 3% Ficoll solution
    instructions: >-
      Cohort A (cardiac donors): tdTomato lineage-tracer mRNA. Cohort B
      (epidermis donors): Notch ICD mRNA (suppresses multiciliated cells).
      Pulled capillary, 370 pg of mRNA per transcript, delivered to all four cells.
    source: >-
      7.4: "microinjected with one of two synthetic mRNAs at the four cell
      stage ... Injections were performed in 3% Ficoll solution using a pulled
      capillary to deliver 370pg of mRNA for each transcript to all four cells."
  - id: rear
    title: Rear injected embryos
    after: inject
    offset_h: 0
    duration_h: 24
    temperature_C: "tdTomato 22; Notch ICD 14"
    stage: "to st. 10 (Notch ICD) / st. 23-24 (tdTomato)"
    method: both
    medium: 0.1x MMR, pH 7.8
    instructions: >-
      tdTomato (cardiac donor) embryos at 22 °C; Notch ICD (cap donor) embryos at 14 °C.
    source: >-
      7.4: "tdTomato microinjected embryos were reared for at 22°C while Notch
      ICD injected embryos were reared at 14°C"; eggs "reared in a 0.1X, p.H.
      7.8, Marc's Modified Ringers solution (MMR)".
  - id: animal_caps
    title: Excise animal caps (Notch ICD embryos, stage 9-10)
    after: inject
    offset_h: 24
    duration_h: null
    temperature_C: null
    stage: "9-10"
    method: both
    medium: 0.75x MMR in a 1% agarose-coated petri dish
    instructions: >-
      Move stage 10 Notch ICD embryos to a 1% agarose-coated petri dish with
      0.75x MMR; cut animal caps manually with surgery forceps (Dumont
      11241-30 #4). Dissociated method: transfer caps to Ca/Mg-free medium for
      five minutes, remove and discard the outer ectoderm, agitate the inner
      layer until fully dissociated.
    source: >-
      7.4: "Twenty four hours after injection, stage 10 Notch ICD injected
      embryos were moved to a 1% agarose coated petri dish containing 0.75x
      MMR, and animal caps were manually cut using surgery forceps"; shaping
      experiments cut caps "at St. 9" and used "Calcium and Magnesium free
      medium for five minutes".
  - id: heart_fields
    title: Excise presumptive heart fields (tdTomato embryos, stage 23-24)
    after: inject
    offset_h: 24
    duration_h: null
    temperature_C: null
    stage: "23-24"
    method: both
    medium: 0.75x MMR (same dish as the caps)
    instructions: >-
      Transfer stage 23-24 tdTomato embryos to the same dish, excise the
      presumptive heart field, remove and discard its outer layer of ectoderm.
    source: >-
      7.4: "stage 23-24 tdTomato injected embryos were transferred to the same
      dish and the presumptive heart-field was excised with the outer layer of
      ectoderm then removed and discarded."
  - id: layering
    title: Layer tissues ventral to dorsal (see layering plan)
    after: inject
    offset_h: 24
    duration_h: null
    temperature_C: 22
    stage: null
    method: both
    medium: 0.75x MMR
    instructions: >-
      Stacked method: ventral epidermis (animal cap), cardiac progenitor tissue
      where the design is contractile, dorsal epidermis (animal cap), as in the
      layer table. Dissociated method: place cells into the 1 mm well slice by
      slice, as in the placement maps. Heal 1 h at 22 °C between layers.
    source: >-
      7.4: "Presumptive heart tissue was then placed between two Notch ICD
      injected animal caps"; S8.2: "transferred to a 1mm depression and the
      tissues were layered according to the desired in silico design"; Fig. S6 B-C.
  - id: heal
    title: Heal the layered tissue
    after: layering
    offset_h: 0
    duration_h: 1
    temperature_C: 22
    stage: null
    method: both
    medium: 0.75x MMR
    instructions: Leave the assembled layers undisturbed for 1 h at 22 °C.
    source: '7.4: "the three layers were allowed to heal for one hour at 22°C"; Fig. S6C.'
  - id: aggregate
    title: Re-aggregate into a sphere
    after: heal
    offset_h: 1
    duration_h: 24
    temperature_C: 14
    stage: null
    method: both
    medium: 0.75x MMR (welled dish)
    instructions: >-
      Leave 24 h at 14 °C; the tissue rounds up into a spherical re-aggregate.
      Dissociated method: in the welled dish with 0.75x MMR. Stacked method:
      the thesis moves the healed layers straight to the culture dish (10 ml
      0.75x MMR + 5 µl gentamicin, 1% agarose) at 14 °C.
    source: >-
      7.4: "Material from five animal caps was pooled and transferred to a
      welled dish containing 0.75x MMR. After 24H at 14°C, the spherical
      re-aggregate was moved ..."; stacked: "Following healing, the tissue was
      moved to clean 1% agarose coated dish containing 10ml 0.75x MMR and 5μl
      gentamicin and raised at 14°C."
  - id: culture
    title: Move to culture dish
    after: aggregate
    offset_h: 24
    duration_h: 24
    temperature_C: 14
    stage: null
    method: both
    medium: 10 ml 0.75x MMR + 5 µl gentamicin on 1% agarose
    instructions: >-
      Move the re-aggregate to a clean 1% agarose-coated dish with 10 ml 0.75x
      MMR and 5 µl gentamicin; raise at 14 °C until shaping.
    source: >-
      7.4: "the spherical re-aggregate was moved to a clean 1% agarose coated
      dish containing 10ml 0.75x MMR and 5μl gentamicin (ThermoFisher
      Scientific, 15710072)".
  - id: shaping
    title: Shape by cautery (see cautery plan)
    after: heal
    offset_h: 49
    duration_h: 3
    temperature_C: null
    stage: null
    method: both
    medium: 0.75x MMR
    instructions: >-
      48 h after re-aggregation, carve the aggregate with microsurgery forceps
      and the MC-2010 micro cautery (13 µm wire electrode) following the cut
      list; reshape as necessary for about three hours.
    source: >-
      7.4: "Forty eight hours after tissue re-aggregation the resulting tissue
      ... was shaped using a combination of microsurgery forceps and a MC-2010
      micro cautery instrument with 13 micron wire electrodes ... Tissue was
      reshaped as necessary for three hours"; S8.2: "After two days of further
      development, final shaping was performed".
  - id: raise
    title: Raise the shaped organisms
    after: shaping
    offset_h: 3
    duration_h: null
    temperature_C: 14
    stage: null
    method: both
    medium: 10 ml 0.75x MMR + 5 µl gentamicin on 1% agarose
    instructions: >-
      Move to a clean 1% agarose-coated dish with 10 ml 0.75x MMR and 5 µl
      gentamicin and raise at 14 °C.
    source: >-
      7.4: "after which it was moved to a clean 1% agarose coated dish
      containing 10ml 0.75x MMR and 5μl gentamicin and raised at 14°C."
  - id: imaging
    title: Image and track (see imaging plan)
    after: shaping
    offset_h: 24
    duration_h: null
    temperature_C: 20
    stage: null
    method: both
    medium: 0.75x MMR
    instructions: >-
      Image live in 0.75x MMR at 20 °C (FITC and TRITC stills, several
      orientations); film 10-minute runs at 30 fps upright and inverted.
    source: >-
      7.4 / S9.1: "imaged live for 10 minutes in 0.75x MMR at 20°C using a
      Nikon SMZ-1500 microscope"; "Videos were captured using a Sony IMX234 at
      a sample rate of 30 fps". The DAY of imaging after shaping is not given in
      the thesis (organisms measured 850±100 μm "after four days of healing",
      S7.2); offset_h here (24 h after shaping) is a lab choice - edit it.
