"""The realizability generator (thesis ch. 7, 7.4 "Realizability Generator",
S8, Fig. S6, Tables S1-S3): turn a selected design into instructions a lab
can follow to build it from Xenopus laevis tissue.

Modules: ``constants`` (lab constants and templates from ``protocols/``),
``buildability`` (B1/B3 checks, build-filter verdict), ``scale`` (µm per
voxel, volumes, cell counts, donor material), ``layering`` (stacked layers
and dissociated-cell placement), ``shaping`` (cautery plan), ``schedule``,
``imaging_plan`` (what to image/track and the ``lab_data/`` layout),
``plan`` (assembly + CSVs), ``figures`` and ``pdf`` (rendering).
"""

from pipeline.protocol.constants import LabConstants, ProtocolConfigError, load_constants
from pipeline.protocol.plan import ProtocolPlan, make_plan, write_csvs

__all__ = ["LabConstants", "ProtocolConfigError", "ProtocolPlan", "load_constants", "make_plan", "write_csvs"]
