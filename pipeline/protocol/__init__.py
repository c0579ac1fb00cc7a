"""The realizability generator (thesis ch. 7, 7.4 "Realizability Generator",
S8, Fig. S6, Tables S1-S3): turn a selected design into instructions a lab
can follow to build it from Xenopus laevis tissue.

Modules: ``constants`` (lab constants and templates from ``protocols/``),
``buildability`` (B1/B3 checks, build-filter verdict), ``scale`` (µm per
voxel, volumes, cell counts, donor material of one build method),
``layering`` (stacked layers and dissociated-cell placement), ``shaping``
(cautery plan: trims, features, landmarks), ``surgery`` (the cuts as
instructions with tools and settings), ``start`` (the tissue when cautery
begins, per method), ``schedule`` (one method's timeline and the day-0
injections), ``imaging_plan`` (what to image/track and the ``lab_data/``
layout), ``provenance`` (a design's provenance as readable lines), ``plan``
(assembly + CSVs), ``figures`` and ``pdf`` (rendering).
"""

from pipeline.protocol.constants import LabConstants, ProtocolConfigError, load_constants
from pipeline.protocol.plan import ProtocolPlan, make_plan, write_csvs

__all__ = ["LabConstants", "ProtocolConfigError", "ProtocolPlan", "load_constants", "make_plan", "write_csvs"]
