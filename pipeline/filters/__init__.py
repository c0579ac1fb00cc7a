"""The filters between the generator and the lab (thesis S7, Fig. S4).

* :mod:`pipeline.filters.robustness`   -- S7.1, rank run champions by their
  performance under random phase noise on the contractile voxels.
* :mod:`pipeline.filters.build_filter` -- S7.2, the build filter: every
  design judged by the three build conditionals (B1 contiguous tissue
  regions, B2 stable geometry, B3 mostly passive, written once in
  :mod:`pipeline.build_rules`), the first buildable ones selected.
* :mod:`pipeline.filters.build_record` -- what the build filter hands the
  protocol stage about a selected design (build orientation, fallback).
* :mod:`pipeline.filters.figures`      -- the Fig. S4 table and the score
  distribution plot (Fig. 7.2I style).
* :mod:`pipeline.filters.inputs`       -- reading design lists and the
  robustness order shared by both stages.
"""
