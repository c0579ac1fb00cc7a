"""The transferability filter (thesis 7.4, S9, Fig. 7.4, Fig. S8): how well
the lab's organisms match their designs in structure and behaviour, and the
evidence it gives the next cycle's constraints (Fig. 7.1, S6).

One job per module: :mod:`~pipeline.transfer.config` (the ``transfer:``
settings), :mod:`~pipeline.transfer.designs` (candidate designs by id),
:mod:`~pipeline.transfer.structure` (pictures vs designs, S9.1),
:mod:`~pipeline.transfer.behaviour` (silico runs and the three S9.1 tests),
:mod:`~pipeline.transfer.evidence` (evidence for the feedback rules),
:mod:`~pipeline.transfer.report` (report.md) and
:mod:`~pipeline.transfer.gather` (all of it into the output folder of
``xenoloop transfer``).
"""

from pipeline.transfer.behaviour import behaviour_stats, load_silico, silico_for
from pipeline.transfer.config import TransferConfig
from pipeline.transfer.designs import find_designs
from pipeline.transfer.gather import gather
from pipeline.transfer.structure import score_organism

__all__ = ["TransferConfig", "behaviour_stats", "find_designs", "gather", "load_silico", "score_organism",
           "silico_for"]
