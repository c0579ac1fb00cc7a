"""The filters' config sections, ``build_filter:`` and ``robustness:``.

The ``build_filter:`` section (thesis S7.2, Fig. S4): its one dataclass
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
from pipeline.filters.robustness import (DEFAULT_COPIES, DEFAULT_PHASE_RANGE, DEFAULT_SIGMA, SEED_MODES,
                                         RobustnessConfig)
from pipeline.settings import angle, boolean, choice, integer, number, options_from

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


# -- the robustness: section (thesis S7.1) -----------------------------------
@dataclass(frozen=True)
class RobustnessSection:
    """The robustness filter's keys; the noise defaults are
    :mod:`pipeline.filters.robustness`'s (the paper's)."""

    copies: int = DEFAULT_COPIES                 # noisy copies per design (S7.1: 20)
    first_seed: int = 1                          # copy k uses seed first_seed + k - 1
    sigma: float = DEFAULT_SIGMA                 # phase noise s.d. (rad), 0.4 pi
    seed_mode: str = "common"                    # common (paper) | design
    clip: bool = True                            # clip noisy phases to [phase_min, phase_max]
    phase_min: float = DEFAULT_PHASE_RANGE[0]    # -pi/2
    phase_max: float = DEFAULT_PHASE_RANGE[1]    # pi/2
    seconds: float | None = None                 # evaluation time (s); null = the environment's (10 s), a scene task's: the thesis's
    settle: float | None = None                  # settle time (s); null = the environment's (1 s)

    def config(self) -> RobustnessConfig:
        return RobustnessConfig(copies=self.copies, sigma=self.sigma, seed_mode=self.seed_mode, clip=self.clip,
                                phase_range=(self.phase_min, self.phase_max), first_seed=self.first_seed)


ROBUSTNESS_OPTIONS = options_from(RobustnessSection, {
    "copies": (integer(1), "--copies"),
    "first_seed": (integer(0), "--first-seed"),
    "sigma": (angle(), "--sigma"),
    "seed_mode": (choice(*SEED_MODES), "--seed-mode"),
    "clip": (boolean(), "--clip"),
    "phase_min": (angle(), "--phase-min"),
    "phase_max": (angle(), "--phase-max"),
    "seconds": (number(0, lo_open=True, optional=True), "--seconds"),
    "settle": (number(0, optional=True), "--settle"),
})
