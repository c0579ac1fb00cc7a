"""The application: one module per generator/filter stage; each is a command
over files (``xenoloop <stage> ...``, dispatched by :mod:`stages.cli`) and
the body of a thin Snakemake rule. A stage parses its options, calls the
library (``pipeline/``) and writes files; the library never imports it
(``tests/test_architecture.py``)."""
