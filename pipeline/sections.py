"""Every config section's options in one table: which dataclass holds the
defaults of which section (docs/settings.md). The workflow reads a default
from here when the config leaves a key out (``workflow/rules/common.smk``
``setting``), and tests/test_settings.py checks the schema's ``default:``
entries against it."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from pipeline.settings import ENVIRONMENT, SIMULATOR, Option


@lru_cache(maxsize=None)
def section_options() -> dict[str, dict[str, Option]]:
    """Section name -> its options by key ('' : the shared top-level keys)."""
    from pipeline.evolve.config import OPTIONS as GENERATOR
    from pipeline.filters.settings import OPTIONS as BUILD_FILTER
    from pipeline.filters.settings import ROBUSTNESS_OPTIONS
    from pipeline.protocol.settings import OPTIONS as PROTOCOL
    from pipeline.upscale import OPTIONS as UPSCALE
    from pipeline.viewer.prepare import OPTIONS as VIEWER
    from pipeline.transfer.config import OPTIONS as TRANSFER

    return {"": dict(ENVIRONMENT), "simulator": {k.split(".", 1)[1]: o for k, o in SIMULATOR.items()},
            "generator": GENERATOR, "robustness": ROBUSTNESS_OPTIONS,
            "build_filter": BUILD_FILTER, "protocol": PROTOCOL, "transfer": TRANSFER, "upscale": UPSCALE,
            "viewer": VIEWER}


def default(section: str, key: str) -> Any:
    """The one default of ``section.key`` (its dataclass's)."""
    return section_options()[section][key].default
