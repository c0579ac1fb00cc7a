"""The one error type for bad input (pipeline.errors): "file: key: problem"."""

from __future__ import annotations

import pytest

from pipeline.design import DesignError
from pipeline.encoding.cppn import GenomeError
from pipeline.errors import InputError
from pipeline.evolve.config import ConfigError
from pipeline.evolve.pgpe import PGPEError
from pipeline.imaging.autocrop import AutocropError
from pipeline.io import InputFileError
from pipeline.labdata.loader import LabFileError
from pipeline.protocol.constants import ProtocolConfigError
from pipeline.settings import SettingError
from pipeline.sim.backend import BackendError
from pipeline.sim.environment import EnvironmentError_
from pipeline.tracking.video import VideoError
from pipeline.viewer.catalog import CatalogError
from pipeline.viewer.scene import TrajectoryError

KINDS = (DesignError, GenomeError, ConfigError, AutocropError, InputFileError, LabFileError,
         ProtocolConfigError, SettingError, BackendError, EnvironmentError_, VideoError, CatalogError,
         TrajectoryError)


def test_format_file_key_problem():
    e = InputError("config/config.yaml", "generator.runs", "must be >= 1, got 0")
    assert str(e) == "config/config.yaml: key 'generator.runs': must be >= 1, got 0"
    assert (e.source, e.key, e.problem) == ("config/config.yaml", "generator.runs", "must be >= 1, got 0")
    assert e.path == e.source and e.field == e.where == e.key
    assert isinstance(e, ValueError)


def test_key_and_source_are_optional():
    assert str(InputError("a.yaml", None, "no such file")) == "a.yaml: no such file"
    assert str(InputError(problem="nothing given")) == "nothing given"
    # positions and placeholders are not quoted as keys
    assert str(InputError("a.yaml", "line 3 column 2", "invalid YAML")) == "a.yaml: line 3 column 2: invalid YAML"
    assert str(InputError("a.yaml", "<file>", "no such file")) == "a.yaml: <file>: no such file"


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_is_an_input_error_without_formatting_of_its_own(kind):
    assert issubclass(kind, InputError) and issubclass(kind, ValueError)
    assert "__init__" not in vars(kind) and "__str__" not in vars(kind)
    e = kind("f.yaml", "k", "bad")
    assert str(e).startswith("f.yaml: ") and str(e).endswith(": bad") and "k" in str(e)


def test_kinds_keep_their_wording():
    assert str(DesignError("d.json", "body", "x")) == "d.json: field 'body': x"
    assert str(DesignError(None, "body", "x")) == "<design>: field 'body': x"
    assert str(ConfigError(None, "generator.runs", "x")) == "<config>: key 'generator.runs': x"
    assert str(ProtocolConfigError("s.yaml", "steps[3].after", "x")) == "s.yaml: field 'steps[3].after': x"
    assert str(LabFileError("m.yaml", "um_per_px", "x")) == "m.yaml: um_per_px: x"
    assert str(PGPEError("sigma_init", "x")) == "pgpe: sigma_init: x"
    assert LabFileError("m.yaml", "um_per_px", "x").to_dict() == {"file": "m.yaml", "field": "um_per_px",
                                                                  "problem": "x"}


def test_catch_by_kind():
    with pytest.raises(ConfigError):
        raise ConfigError("c.yaml", "k", "bad")
    with pytest.raises(InputError, match=r"^c.yaml: key 'k': bad$"):
        raise ConfigError("c.yaml", "k", "bad")
