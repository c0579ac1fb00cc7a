"""Bad input files get one named error line (file, place, problem) from
every command, never a traceback: all reads go through pipeline/io.py."""

from pathlib import Path

import pytest

from stages.cli import main

ROOT = Path(__file__).parents[1]
BLOB = ROOT / "examples/designs/blob-example.design.json"
BAD_YAML = "constraints:\n  - key: [1, 2\n"


def _run(capsys, argv):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("command", [
    lambda t, f: ["build-filter", BLOB, "--out", t / "bf.csv", "--selected-dir", t / "sel", "--constraints", f],
    lambda t, f: ["protocol", BLOB, "--out", t / "proto", "--constraints", f],
    lambda t, f: ["transfer", ROOT / "lab_data/cycle1", "--designs", BLOB, "--out", t / "tr", "--config", f],
    lambda t, f: ["build-filter", BLOB, "--out", t / "bf.csv", "--selected-dir", t / "sel", "--config", f],
    lambda t, f: ["simulate", BLOB, "--env", f],
], ids=["build-filter --constraints", "protocol --constraints", "transfer --config", "build-filter --config",
        "simulate --env"])
@pytest.mark.parametrize("content,words", [
    (BAD_YAML.encode(), "invalid YAML"),
    (b"base: water\nname: caf\xe9\n", "not UTF-8"),
], ids=["invalid-yaml", "not-utf8"])
def test_bad_yaml_and_non_utf8_files_are_named_errors(capsys, tmp_path, command, content, words):
    f = tmp_path / "input.yaml"
    f.write_bytes(content)
    code, err = _run(capsys, command(tmp_path, f))
    assert code != 0
    line = next(ln for ln in err.splitlines() if "error:" in ln)
    assert str(f) in line and words in line and "line " in line
    assert "Traceback" not in err
    assert not (tmp_path / "tr" / "constraints.yaml").exists()


def test_non_utf8_json_environment_file(capsys, tmp_path):
    f = tmp_path / "env.json"
    f.write_bytes(b'{"base": "water", "name": "\xff"}')
    code, err = _run(capsys, ["simulate", BLOB, "--env", f])
    assert code == 1 and str(f) in err and "not UTF-8" in err


def test_non_utf8_robustness_table_for_build_filter(capsys, tmp_path):
    f = tmp_path / "robustness.csv"
    f.write_bytes(b"id,rank\nblob-example,1\xe9\n")
    code, err = _run(capsys, ["build-filter", BLOB, "--robustness", f, "--out", tmp_path / "bf.csv",
                              "--selected-dir", tmp_path / "sel"])
    assert code == 1 and str(f) in err and "not UTF-8" in err and "Traceback" not in err
