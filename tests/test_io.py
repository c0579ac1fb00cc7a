"""pipeline/io.py: the one file loader and the one output-path rule."""

import os
import re

import pytest

from pipeline.io import InputFileError, load_json, load_mapping, load_yaml, output_path, read_text


def test_output_path_stays_inside_its_folder(tmp_path):
    assert output_path(tmp_path, "a.npz") == tmp_path / "a.npz"
    assert output_path(tmp_path, "sub/a.npz") == tmp_path / "sub" / "a.npz"
    for bad in ("../a.npz", "../../x/a.npz", "sub/../../a", "/etc/passwd", ""):
        with pytest.raises(InputFileError, match="refusing to write"):
            output_path(tmp_path, bad)


def test_output_path_refuses_a_link_out_of_the_folder(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir(), elsewhere.mkdir()
    os.symlink(elsewhere, out / "link")
    with pytest.raises(InputFileError, match="outside the folder"):
        output_path(out, "link/a.npz")


def test_read_text_names_file_and_problem(tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        read_text(tmp_path / "missing.yaml")
    with pytest.raises(InputFileError, match="is a folder"):
        read_text(tmp_path)
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"a: 1\nname: caf\xe9\n")
    with pytest.raises(InputFileError) as ei:
        read_text(p)
    assert str(p) in str(ei.value) and "line 2" in str(ei.value) and "not UTF-8" in str(ei.value)
    q = tmp_path / "bom.yaml"
    q.write_bytes(b"\xef\xbb\xbfa: 1\n")
    assert read_text(q) == "a: 1\n"


def test_yaml_and_json_errors_name_the_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("a: 1\nb: [1, 2\nc: 3\n")
    with pytest.raises(InputFileError) as ei:
        load_yaml(p)
    assert str(p) in str(ei.value) and "invalid YAML" in str(ei.value) and "line " in ei.value.where
    j = tmp_path / "bad.json"
    j.write_text('{"a": 1,\n "b": }')
    with pytest.raises(InputFileError, match=r"line 2 column \d+: invalid JSON"):
        load_json(j)


def test_load_mapping_wants_a_mapping(tmp_path):
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(InputFileError, match="must be a mapping"):
        load_mapping(p)
    e = tmp_path / "empty.yaml"
    e.write_text("")
    assert load_mapping(e) == {}


def test_exponent_numbers_are_numbers(tmp_path):
    """YAML 1.1 reads 5e6 as a string; the one loader reads it as JSON and
    YAML 1.2 do (a modulus written E: 5e6 is a number), quoted stays text."""
    p = tmp_path / "env.yaml"
    p.write_text('E: 5e6\ndt: 1e-3\nlabel: "5e6"\nname: x1e3\n')
    assert load_yaml(p) == {"E": 5e6, "dt": 1e-3, "label": "5e6", "name": "x1e3"}


# ---------------------------------------------------------------- one reader for every YAML/JSON file
def test_generator_and_protocol_readers_name_the_file_and_line(tmp_path):
    """evolve/config.py and protocol/constants.py read through pipeline.io:
    invalid YAML is their own kind of error, naming the file and the line."""
    from pipeline.errors import InputError
    from pipeline.evolve.config import ConfigError, load_config
    from pipeline.protocol.constants import ProtocolConfigError, load_constants

    bad = tmp_path / "config.yaml"
    bad.write_text("generator:\n  runs: [1, 2\n")
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(bad))}: line \d+ column \d+: invalid YAML") as ei:
        load_config(bad)
    assert isinstance(ei.value, InputError)
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(tmp_path / 'none.yaml'))}: <file>: no such file"):
        load_config(tmp_path / "none.yaml")
    lab = tmp_path / "lab_constants.yaml"
    lab.write_text("format: xenoloop.lab_constants/1\nscale: {body_length_um: {value: 850\n")
    with pytest.raises(ProtocolConfigError, match=rf"^{re.escape(str(lab))}: line \d+ column \d+: invalid YAML"):
        load_constants(lab)


def test_yaml_exponents_are_numbers_in_the_generator_config(tmp_path):
    from pipeline.evolve.config import load_config

    p = tmp_path / "config.yaml"
    p.write_text("generator:\n  min_fill: 5e-1\n")
    assert load_config(p).min_fill == 0.5       # YAML 1.1 would read the string '5e-1'


def test_checkpoint_reader_names_the_file(tmp_path):
    from pipeline.evolve.checkpoint import read_checked
    from pipeline.evolve.config import ConfigError

    p = tmp_path / "checkpoint.json"
    p.write_text('{"format": ')
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(p))}: line 1 column \d+: invalid JSON"):
        read_checked(p, "x", 0, {})
