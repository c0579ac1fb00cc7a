# Build schedule template (thesis 7.4 "Realizability Generator", S8.2, Fig. S6,
# S9.1). Times are hours from the mRNA injection (t = 0, day 0). Each step
# starts `offset_h` after the START of step `after` (or at `start_h` when it has
# no `after`).
#
# `method`: stacked | dissociated | both. A protocol follows ONE build method
# and lists only its steps. `both` is for steps that are the same in both
# methods (same time, temperature, medium and instructions; checked when the
# file is loaded). Where the methods differ, each gets its own variant of the
# step under the same `id` (e.g. `culture` and `shaping` below), and `after`
# is resolved among that method's steps.
# `temperature_C`: a number (°C, where the tissue sits during the step) or
# null when the thesis gives none; anything else about the incubation goes in
# `notes`. `instructions` may contain {injections}: the donor cohorts below.
# Edit here, not in code. A null value means "not given in the thesis".
format: xenoloop.schedule/1

# Donor cohorts injected at the 4-cell stage (7.4, S9.1, Video S2). Every
# fluorescence channel of imaging.yaml needs a reporter injected into the
# donors of its tissue (checked when the files are loaded).
injections:
  - cohort: epidermis donors
    tissue: passive
    donor_tissue: animal caps
    mrnas:
      - name: Notch ICD
        dose_pg: 370
        purpose: suppresses multiciliated cells, so no cilia-driven motion (S8.1)
        source: '7.4: "370pg of mRNA for each transcript to all four cells"'
      - name: GFPIII
        dose_pg: 370
        purpose: green lineage tracer of the passive epidermis, imaged in the FITC channel (S9.1)
        source: >-
          S9.1: "GFPIII expressing passive epidermis tissue from a second set of
          donor embryos"; Video S2: "mRNAs encoding lineage tracers (tdTomato
          [red] or GFPIII [green])". Dose not given in the thesis: 370 pg, the
          dose of its other transcripts (7.4), is a lab choice.
    source: >-
      7.4 (Notch ICD cohort, caps at stage 10); S9.1 (GFPIII epidermis donors
      for the structure images). Co-injecting both into one cohort is a lab
      choice: this protocol images and films the same organisms.
  - cohort: cardiac donors
    tissue: contractile
    donor_tissue: presumptive heart fields
    mrnas:
      - name: tdTomato
        dose_pg: 370
        purpose: red lineage tracer of the cardiac progenitor tissue, imaged in the TRITC channel (S9.1)
        source: '7.4: "mRNA for the fluorescent lineage tracer tdTomato ... 370pg of mRNA for each transcript"'
    source: '7.4: "tdTomato injected embryos"; S9.1: "tdTomato expressing cardiac progenitor tissue".'

steps:
  # --- both methods: donors --------------------------------------------------
  - id: inject
    title: mRNA microinjection at the 4-cell stage
    start_h: 0
    duration_h: null
    temperature_C: null
    stage: "4-cell"
    method: both
    medium: 3% Ficoll solution
    instructions: >-
      Pulled capillary, each transcript delivered to all four cells. {injections}
    notes: Injection temperature not given in the thesis.
    source: >-
      7.4: "microinjected with one of two synthetic mRNAs at the four cell
      stage ... Injections were performed in 3% Ficoll solution using a pulled
      capillary to deliver 370pg of mRNA for each transcript to all four cells."
  - id: rear_epidermis_donors
    title: Rear the epidermis donors (Notch ICD + GFPIII) to stage 10
    after: inject
    offset_h: 0
    duration_h: 24
    temperature_C: 14
    stage: "to st. 10"
    method: both
    medium: 0.1x MMR, pH 7.8
    instructions: Rear the epidermis-donor embryos at 14 °C for 24 h.
    notes: ""
    source: >-
      7.4: "Notch ICD injected embryos were reared at 14°C"; "Twenty four hours
      after injection, stage 10 Notch ICD injected embryos..."; eggs "reared in
      a 0.1X, p.H. 7.8, Marc's Modified Ringers solution (MMR)".
  - id: rear_cardiac_donors
    title: Rear the cardiac donors (tdTomato) to stage 23-24
    after: inject
    offset_h: 0
    duration_h: 24
    temperature_C: 22
    stage: "to st. 23-24"
    method: both
    medium: 0.1x MMR, pH 7.8
    instructions: Rear the cardiac-donor embryos at 22 °C (they develop faster than the 14 °C cohort).
    notes: ""
    source: >-
      7.4: "tdTomato microinjected embryos were reared for at 22°C"; "stage
      23-24 tdTomato injected embryos were transferred to the same dish".
  - id: animal_caps
    title: Excise animal caps (epidermis donors, stage 9-10)
    after: inject
    offset_h: 24
    duration_h: null
    temperature_C: null
    stage: "9-10"
    method: both
    medium: 0.75x MMR in a 1% agarose-coated petri dish
    instructions: >-
      Move the stage 10 epidermis-donor embryos to a 1% agarose-coated petri
      dish with 0.75x MMR; remove the vitelline membrane and cut the animal
      caps manually with microsurgery forceps (Dumont 11241-30 #4).
    notes: Dish temperature during surgery not given in the thesis.
    source: >-
      7.4: "Twenty four hours after injection, stage 10 Notch ICD injected
      embryos were moved to a 1% agarose coated petri dish containing 0.75x
      MMR, and animal caps were manually cut using surgery forceps"; Video S2
      (vitelline membrane removed with forceps).
  - id: heart_fields
    title: Excise presumptive heart fields (cardiac donors, stage 23-24)
    after: inject
    offset_h: 24
    duration_h: null
    temperature_C: null
    stage: "23-24"
    method: both
    medium: 0.75x MMR (same dish as the caps)
    instructions: >-
      Transfer the stage 23-24 cardiac-donor embryos to the same dish, excise
      the presumptive heart field, remove and discard its outer layer of
      ectoderm.
    notes: ""
    source: >-
      7.4: "stage 23-24 tdTomato injected embryos were transferred to the same
      dish and the presumptive heart-field was excised with the outer layer of
      ectoderm then removed and discarded."
  # --- stacked tissue layers (S8.2 second method; 7.4 movement experiments) ---
  - id: stack
    title: Stack the layers (see layering (a))
    after: animal_caps
    offset_h: 0
    duration_h: null
    temperature_C: null
    stage: null
    method: stacked
    medium: 0.75x MMR
    instructions: >-
      Ventral animal cap, presumptive heart tissue where the design is
      contractile (in the centre), dorsal animal cap, as in the layer table of
      layering (a).
    notes: Temperature while stacking not given in the thesis.
    source: >-
      7.4: "Presumptive heart tissue was then placed between two Notch ICD
      injected animal caps"; S8.2: "layers of tissue were stacked on top of one
      another, with the cardiomyocyte layers in the center"; Fig. S6 B-C.
  - id: heal
    title: Heal the stacked layers
    after: stack
    offset_h: 0
    duration_h: 1
    temperature_C: 22
    stage: null
    method: stacked
    medium: 0.75x MMR
    instructions: Leave the three layers undisturbed for 1 h at 22 °C.
    notes: ""
    source: '7.4: "the three layers were allowed to heal for one hour at 22°C"; Fig. S6C.'
  - id: culture
    title: Move the healed stack to the culture dish
    after: heal
    offset_h: 1
    duration_h: 47
    temperature_C: 14
    stage: null
    method: stacked
    medium: 10 ml 0.75x MMR + 5 µl gentamicin on 1% agarose
    instructions: >-
      Move the healed tissue to a clean 1% agarose-coated dish with 10 ml 0.75x
      MMR and 5 µl gentamicin; raise at 14 °C until shaping.
    notes: ""
    source: >-
      7.4: "Following healing, the tissue was moved to clean 1% agarose coated
      dish containing 10ml 0.75x MMR and 5μl gentamicin and raised at 14°C."
  - id: shaping
    title: Shape by cautery (see the shaping plan)
    after: stack
    offset_h: 48
    duration_h: 3
    temperature_C: null
    stage: null
    method: stacked
    medium: 0.75x MMR
    instructions: >-
      Carve the healed stack with the MC-2010 micro cautery (13 µm wire
      electrode) and microsurgery forceps, cut by cut as in the shaping plan;
      reshape as necessary for about three hours.
    notes: >-
      When the stacked tissue was shaped is not given in the thesis ("sculpted
      as above"); 48 h after assembly, as for the dissociated method, is a lab
      choice. Shaping temperature not given in the thesis.
    source: >-
      7.4: "For shaping, resultant tissue was sculpted as above using a
      combination of microsurgery forceps and a MC-2010 micro cautery
      instrument"; S8.2: "Shaping occurred in exactly the same manner".
  # --- dissociated cells (S8.2 first method; 7.4 shaping experiments) --------
  - id: dissociate
    title: Dissociate caps and heart fields
    after: animal_caps
    offset_h: 0
    duration_h: null
    temperature_C: null
    stage: null
    method: dissociated
    medium: Cell dissociation medium (Ca/Mg free)
    instructions: >-
      Transfer caps and heart fields to Ca/Mg-free medium for five minutes;
      remove and discard the outer ectoderm layer, agitate the inner layer
      until fully dissociated; keep the two donor tissues apart.
    notes: ""
    source: >-
      7.4: "transferred to Calcium and Magnesium free medium for five minutes
      ... The outer ectoderm layer was manually removed and discarded, while the
      inner layer was agitated until fully dissociated"; S8.2: "presumptive
      cardiomyocyte and epidermal cells were extracted from embryos and
      dissociated in calcium free magnesium free medium".
  - id: place_cells
    title: Place the cells in the 1 mm well (see layering (b))
    after: dissociate
    offset_h: 0
    duration_h: null
    temperature_C: null
    stage: null
    method: dissociated
    medium: 0.75x MMR (welled dish)
    instructions: >-
      Pool the cells with a micropipette and place them slice by slice, ventral
      first, by design location as in the placement maps of layering (b).
    notes: Temperature while placing not given in the thesis.
    source: >-
      S8.2: "Dissociated cells were then transferred to a 1mm depression and
      the tissues were layered according to the desired in silico design";
      7.4: "transferred to a welled dish containing 0.75x MMR"; Video S2.
  - id: reaggregate
    title: Re-aggregate into a sphere
    after: place_cells
    offset_h: 0
    duration_h: 24
    temperature_C: 14
    stage: null
    method: dissociated
    medium: 0.75x MMR (welled dish)
    instructions: Leave 24 h at 14 °C; the cells re-adhere into a spherical re-aggregate.
    notes: ""
    source: '7.4: "After 24H at 14°C, the spherical re-aggregate was moved ..."'
  - id: culture
    title: Move the re-aggregate to the culture dish
    after: reaggregate
    offset_h: 24
    duration_h: 24
    temperature_C: 14
    stage: null
    method: dissociated
    medium: 10 ml 0.75x MMR + 5 µl gentamicin on 1% agarose
    instructions: >-
      Move the re-aggregate to a clean 1% agarose-coated dish with 10 ml 0.75x
      MMR and 5 µl gentamicin; raise at 14 °C until shaping.
    notes: ""
    source: >-
      7.4: "the spherical re-aggregate was moved to a clean 1% agarose coated
      dish containing 10ml 0.75x MMR and 5μl gentamicin (ThermoFisher
      Scientific, 15710072)".
  - id: shaping
    title: Shape by cautery (see the shaping plan)
    after: reaggregate
    offset_h: 48
    duration_h: 3
    temperature_C: null
    stage: null
    method: dissociated
    medium: 0.75x MMR
    instructions: >-
      Carve the re-aggregate with the MC-2010 micro cautery (13 µm wire
      electrode) and microsurgery forceps, cut by cut as in the shaping plan;
      reshape as necessary for about three hours.
    notes: Shaping temperature not given in the thesis.
    source: >-
      7.4: "Forty eight hours after tissue re-aggregation the resulting tissue
      ... was shaped using a combination of microsurgery forceps and a MC-2010
      micro cautery instrument with 13 micron wire electrodes ... Tissue was
      reshaped as necessary for three hours"; S8.2: "After two days of further
      development, final shaping was performed".
  # --- both methods: after shaping -------------------------------------------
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
    notes: ""
    source: >-
      7.4: "after which it was moved to a clean 1% agarose coated dish
      containing 10ml 0.75x MMR and 5μl gentamicin and raised at 14°C."
  - id: imaging
    title: Image and track (see the imaging plan)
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
    notes: >-
      The day of imaging after shaping is not given in the thesis (organisms
      measured 850±100 μm "after four days of healing", S7.2); 24 h after
      shaping is a lab choice - edit offset_h.
    source: >-
      7.4 / S9.1: "imaged live for 10 minutes in 0.75x MMR at 20°C using a
      Nikon SMZ-1500 microscope"; "Videos were captured using a Sony IMX234 at
      a sample rate of 30 fps".
