"""Evolutionary design (thesis S5): AFPO (``afpo``), Pareto selection
(``pareto``), configuration (``config``), checkpoints (``checkpoint``),
history and plots (``history``) and one whole run (``run``)."""
