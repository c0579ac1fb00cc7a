"""The ``protocol:`` section (thesis 7.4, S8): its one dataclass (defaults)
and options (checks, flags), read by the realizability generator
(``stages/protocol.py``) and the transfer stage (the feedback rules'
``protocol.*`` keys, e.g. S1 ``build_method``)."""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.protocol.plan import BUILD_METHODS
from pipeline.settings import boolean, choice, integer, number, options_from, text


@dataclass(frozen=True)
class ProtocolSection:
    """null overrides: the lab constants' own value (``protocols/``)."""

    constants: str | None = None        # protocols/ dir or a lab_constants.yaml; null = the shipped protocols/
    body_length_um: float | None = None  # null: scale.body_length_um (750 um at cutting, S7.2)
    upsample: int | None = None          # null: build.upsample (1 = cautery plan at design resolution)
    organisms: int | None = None         # null: donors.organisms_per_design (6, S9.1)
    force: bool = False                  # print stamped protocols even for designs failing B1/B3
    build_method: str = "stacked"        # stacked (S8.2, the thesis's method) | dissociated


OPTIONS = options_from(ProtocolSection, {
    "constants": (text(optional=True), "--constants"),
    "body_length_um": (number(0, lo_open=True, optional=True), "--body-length-um"),
    "upsample": (integer(1, optional=True), "--upsample"),
    "organisms": (integer(1, optional=True), "--organisms"),
    "force": (boolean(), "--force"),
    "build_method": (choice(*BUILD_METHODS), "--build-method"),
})
SHARED = {f"protocol.{k}": o for k, o in OPTIONS.items()}
