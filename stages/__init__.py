"""One module per generator/filter stage; each is a command over files
(``xenoloop <stage> ...``) and the body of a thin Snakemake rule."""
