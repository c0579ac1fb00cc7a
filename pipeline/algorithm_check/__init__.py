"""The algorithm check (thesis S5.4, S5.5, Fig. S17): do AFPO and the
policy-gradient baseline find the optimum where it is known? One job per
module: :mod:`~pipeline.algorithm_check.enumeration` (every design of a tiny
workspace, scored), :mod:`~pipeline.algorithm_check.search` (the searches),
:mod:`~pipeline.algorithm_check.check` (both, the summary and the tables)
and :mod:`~pipeline.algorithm_check.figure` (Fig. S17).
"""

from pipeline.algorithm_check.check import PAPER, check_workspace, run_check, table_markdown, table_rows
from pipeline.algorithm_check.enumeration import enumerate_designs, pattern_phases, score_designs
from pipeline.algorithm_check.figure import bootstrap_interval, step_values
from pipeline.algorithm_check.search import ALGORITHMS, SearchResult, afpo_search, pgpe_search, search

__all__ = ["ALGORITHMS", "PAPER", "SearchResult", "afpo_search", "bootstrap_interval", "check_workspace",
           "enumerate_designs", "pattern_phases", "pgpe_search", "run_check", "score_designs", "search",
           "step_values", "table_markdown", "table_rows"]
