"""The design viewer (``xenoloop view``): a viser web app over the results of
a design cycle (docs/architecture.md "Look and feel"; thesis Fig. 7.1-7.2, S7, S9).

- :mod:`pipeline.viewer.scene`   pure geometry: surface meshes per tissue,
  colours, phase colour map, layer bands, floor, trajectory frames, export
- :mod:`pipeline.viewer.catalog` which candidates exist and what the filters
  said about them (cycle, run, robustness rank, B1-B3, selected, lab scores)
- :mod:`pipeline.viewer.app`     the viser server and its GUI
"""

from pipeline.viewer.catalog import Candidate, Catalog, CatalogError, build_catalog
from pipeline.viewer.scene import export_design

__all__ = ["Candidate", "Catalog", "CatalogError", "build_catalog", "export_design"]
