# Media, biological reagents, shaping tools and imaging equipment (thesis 7.4
# "Realizability Generator" and "Transferability Filter", Tables S1-S3).
# Compositions are quoted from the thesis text. Where the thesis gives no
# value (e.g. the gentamicin stock concentration) the entry says so.
format: xenoloop.reagents/1
items:
  # --- media -------------------------------------------------------------
  - category: medium
    item: Standard Xenopus media (Marc's Modified Ringers, MMR), 10x stock
    supplier: prepared in lab
    catalog: ""
    composition: "1M NaCl, 20mM KCl, 10mM MgSO4, 20mM CaCl2 dihydrate, 20mM HEPES, pH 7.4"
    amount: ""
    source: "Table S1 item 2"
  - category: medium
    item: 0.1x MMR, pH 7.8 (rearing fertilized eggs)
    supplier: prepared in lab
    catalog: ""
    composition: "10x stock diluted 1:100 (dilution arithmetic, not quoted); pH 7.8"
    amount: ""
    source: '7.4: "reared in a 0.1X, p.H. 7.8, Marc''s Modified Ringers solution (MMR)"'
  - category: medium
    item: 0.75x MMR ("0.75x Xenobot media")
    supplier: prepared in lab
    catalog: ""
    composition: "Diluted from 10x Stock Xenopus media (7.5 ml 10x stock per 100 ml; dilution arithmetic, not quoted)"
    amount: "10 ml per culture dish"
    source: 'Table S1 item 3; 7.4: "1% agarose coated dish containing 10ml 0.75x MMR"'
  - category: medium
    item: Cell dissociation medium (Calcium and Magnesium free)
    supplier: prepared in lab
    catalog: ""
    composition: "50.3 mM NaCl, 0.7 mM KCl, 9.2 mM Na2HPO4, 0.9 mM KH2PO4, 2.4 mM NaHCO3, 1.0 mM EDTA, pH 7.3"
    amount: "caps incubated five minutes"
    source: '7.4 ("transferred to Calcium and Magnesium free medium for five minutes (50.3 mM NaCl, ...)"); Table S1 item 4'
  - category: medium
    item: 3% Ficoll solution (injection medium)
    supplier: not given in the thesis
    catalog: ""
    composition: "3% Ficoll (solvent not given in the thesis)"
    amount: ""
    source: '7.4: "Injections were performed in 3% Ficoll solution"'
  - category: medium
    item: Gentamicin
    supplier: ThermoFisher Scientific
    catalog: "15710072"
    composition: "stock concentration not given in the thesis (use the supplier's stock)"
    amount: "5 µl per 10 ml 0.75x MMR"
    source: '7.4: "10ml 0.75x MMR and 5μl gentamicin (ThermoFisher Scientific, 15710072)"; Table S1 item 11'
  - category: substrate
    item: 1% agarose substrate (coats culture and imaging dishes)
    supplier: VWR
    catalog: "EM-2125"
    composition: "1% agarose (solvent not given in the thesis)"
    amount: ""
    source: "Table S1 item 8; 7.4"
  - category: substrate
    item: Petri dish, 60 mm x 15 mm polystyrene
    supplier: Fisher
    catalog: "FB0875713A"
    composition: ""
    amount: ""
    source: "Table S1 item 9"
  # --- biological reagents -----------------------------------------------
  - category: biological
    item: Xenopus frogs and embryos
    supplier: Nasco
    catalog: "LM00490, LM00531, LM00456"
    composition: "eggs 1.15-1.2 mm in diameter (Video S2)"
    amount: ""
    source: "Table S1 item 1"
  - category: biological
    item: tdTomato lineage tracer mRNA (cardiac donors)
    supplier: "Waldner C, Roose M, Ryffel GU. 2009. BMC Dev Bio. 9(1):37"
    catalog: ""
    composition: "370 pg mRNA per embryo, delivered to all four cells at the 4-cell stage"
    amount: "370 pg per embryo"
    source: "Table S1 item 5; 7.4"
  - category: biological
    item: NotchICD cilia-inhibiting construct mRNA (epidermis donors)
    supplier: "Deblandre GA, et al. 1999. Development. 1;126(21):4715-28"
    catalog: ""
    composition: "370 pg mRNA per embryo, delivered to all four cells at the 4-cell stage (with GFPIII)"
    amount: "370 pg per embryo"
    source: "Table S1 item 7; 7.4"
  - category: biological
    item: GFPIII lineage tracer mRNA (epidermis donors, for the FITC images)
    supplier: "Zernicka-Goetz M, et al. 1996. Development. 1;122(12):3719-24"
    catalog: ""
    composition: "co-injected with Notch ICD into the epidermis donors at the 4-cell stage, all four cells; dose not given in the thesis (370 pg, the dose of the other transcripts, is a lab choice)"
    amount: "370 pg per embryo (lab choice)"
    source: "Table S1 item 6; S9.1 (GFPIII expressing passive epidermis tissue, imaged with the FITC filter set); Video S2"
  - category: biological
    item: mMESSAGE mRNA transcription kit
    supplier: ThermoFisher Scientific
    catalog: "AM1340"
    composition: ""
    amount: ""
    source: '7.4: "synthesized using mMESSAGE transcription kits (TheromoFisher Scientific, AM1340)"'
  - category: biological
    item: Carmine dye (debris-aggregation assays only)
    supplier: Sigma-Aldrich
    catalog: "C1022-5G"
    composition: "stock 0.01 g per 10 ml 0.75x MMR; working 1:10 (0.001 g per 10 ml)"
    amount: ""
    source: "Table S1 item 10; S10.4"
  # --- shaping tools (Table S2) ------------------------------------------
  - category: tool
    item: Microsurgery forceps
    supplier: Dumont
    catalog: "11241-30 #4"
    composition: ""
    amount: ""
    source: "Table S2 item 1; 7.4"
  - category: tool
    item: Forceps sharpening stone
    supplier: Fine Science Tools
    catalog: "29008-22"
    composition: ""
    amount: ""
    source: "Table S2 item 2"
  - category: tool
    item: Microcautery device
    supplier: Protech International Inc.
    catalog: "MC-2010"
    composition: ""
    amount: ""
    source: "Table S2 item 3; 7.4"
  - category: tool
    item: 13 micron cautery electrode (wire tip)
    supplier: Protech International
    catalog: "13-Y1"
    composition: ""
    amount: ""
    source: "Table S2 item 4; 7.4"
  - category: tool
    item: Binocular dissecting microscope
    supplier: VWR
    catalog: "19000-852"
    composition: ""
    amount: ""
    source: "Table S2 item 5"
  # --- imaging (Table S3, 7.4 Transferability Filter) ---------------------
  - category: imaging
    item: Fluorescent microscope (top and substage illumination)
    supplier: Nikon
    catalog: "SMZ-1500"
    composition: "FITC filter cube (GFPIII, epidermis); TRITC filter cube (tdTomato, cardiac)"
    amount: ""
    source: "Table S3 item 1; 7.4"
  - category: imaging
    item: Microscope camera (still images)
    supplier: QImaging
    catalog: "Retiga 2000R CCD"
    composition: ""
    amount: ""
    source: "Table S3 item 2; 7.4"
  - category: imaging
    item: Video camera sensor (movement videos, 30 fps)
    supplier: Sony
    catalog: "IMX234"
    composition: ""
    amount: ""
    source: '7.4: "videos were captured using a Sony IMX234 at a sample rate of 30fps"'
  - category: imaging
    item: iPod touch for time-lapse imaging
    supplier: Apple Inc.
    catalog: ""
    composition: ""
    amount: ""
    source: "Table S3 item 3"
  - category: imaging
    item: iPod microscope mount
    supplier: Gosky
    catalog: "Binocular adapter B013D2ULO6"
    composition: ""
    amount: ""
    source: "Table S3 item 4"
  - category: imaging
    item: ImageJ image analysis software (channel overlay)
    supplier: National Institutes of Health
    catalog: ""
    composition: ""
    amount: ""
    source: "Table S3 item 5; S9.1"
  - category: imaging
    item: Motion tracking software
    supplier: Noldus
    catalog: "Ethovision 14"
    composition: ""
    amount: ""
    source: "Table S3 item 6; 7.4"
