"""The ``build_filter:`` section (thesis S7.2, Fig. S4): its one dataclass
(defaults) and its options (checks, flags), read by the build filter stage,
the generator (its build constraints are judged with the same thresholds)
and the transfer stage (the feedback rules read them).

The rule thresholds and their paper defaults are
:class:`pipeline.filters.build_filter.BuildFilterConfig`'s; this adds the
stage's selection keys.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from pipeline.filters.build_filter import GAP_RULES, BuildFilterConfig
from pipeline.settings import boolean, choice, integer, number, options_from

FALLBACKS = ("none", "top")


@dataclass(frozen=True)
class BuildFilterSection(BuildFilterConfig):
    """The whole section: B1-B3 thresholds plus how many to select."""

    select: int = 1            # passing designs selected for build (first in robustness order)
    fallback: str = "none"     # none: the paper's rule | top: if none pass, pass on the best-ranked one, stamped

    def rules(self) -> BuildFilterConfig:
        return BuildFilterConfig(**{k: getattr(self, k) for k in RULE_KEYS})


#: the rule thresholds (what the generator's build constraints use)
RULE_KEYS = tuple(f.name for f in fields(BuildFilterConfig))
#: the stage's own keys (selection), not rule thresholds
STAGE_KEYS = ("select", "fallback")

OPTIONS = options_from(BuildFilterSection, {
    "min_gap_um": (number(0, lo_open=True), "--min-gap-um"),
    "body_length_um": (number(0, lo_open=True), "--body-length-um"),
    "min_gap_voxels": (integer(1, optional=True), "--min-gap-voxels"),
    "gap_rule": (choice(*GAP_RULES), "--gap-rule"),
    "enclosed_cavities": (boolean(), "--enclosed-cavities"),
    "passive_threshold": (number(0, 1, hi_open=True), "--passive-threshold"),
    "select": (integer(0), "--select"),
    "fallback": (choice(*FALLBACKS), "--fallback"),
})
#: the same options by dotted key, for stages that read the section besides their own
SHARED = {f"build_filter.{k}": o for k, o in OPTIONS.items()}
