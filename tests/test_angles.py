"""The one angle reader (pipeline.angles): numbers and expressions in pi,
nothing evaluated, errors naming the file and the key."""

from __future__ import annotations

import math

import pytest

from pipeline.angles import parse_angle
from pipeline.errors import InputError


@pytest.mark.parametrize("text,value", [
    ("0.4pi", 0.4 * math.pi), ("0.4*pi", 0.4 * math.pi), ("0.4 * pi", 0.4 * math.pi), ("0.4π", 0.4 * math.pi),
    ("pi/4", math.pi / 4), ("-pi/2", -math.pi / 2), ("+pi/2", math.pi / 2), ("2pi/3", 2 * math.pi / 3),
    ("PI", math.pi), ("pi", math.pi), ("1.2566", 1.2566), ("-1.5", -1.5), ("1e-3", 1e-3), (" 0 ", 0.0),
    (0.5, 0.5), (3, 3.0), ("60", 60.0)])
def test_accepts(text, value):
    assert parse_angle(text) == pytest.approx(value)


@pytest.mark.parametrize("bad", [
    "pi*2", "two", "nan", "inf", "1e999", "", "pi/0", "0.4 pi pi", "--pi", "pi/2/2", "(pi)", "1+1",
    "__import__('os')", "__import__('os').system('true')", "[].__class__", True, None, [1]])
def test_rejects(bad):
    with pytest.raises(InputError):
        parse_angle(bad)


def test_nothing_is_evaluated(monkeypatch):
    import builtins

    def no_eval(*a, **k):
        raise AssertionError("eval called")

    monkeypatch.setattr(builtins, "eval", no_eval)
    assert parse_angle("0.4pi") == pytest.approx(0.4 * math.pi)
    with pytest.raises(InputError):
        parse_angle("__import__('os')")


def test_error_names_file_and_key():
    with pytest.raises(InputError) as info:
        parse_angle("0.4 pie", "config/config.yaml", "robustness.sigma")
    msg = str(info.value)
    assert msg.startswith("config/config.yaml: key 'robustness.sigma': '0.4 pie' is not a number")
    assert "0.4pi" in msg                       # says how to write it
    assert info.value.key == "robustness.sigma" and info.value.source == "config/config.yaml"


def test_transfer_config_uses_it(tmp_path):
    from stages.transfer import TransferConfig

    assert TransferConfig.from_config({"transfer": {"sigma": "0.4pi"}}).sigma == pytest.approx(0.4 * math.pi)
    assert TransferConfig.from_config({"transfer": {"sigma": "pi/2"}}).sigma == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match=r"^cfg.yaml: key 'transfer.sigma': .*not a number"):
        TransferConfig.from_config({"transfer": {"sigma": "__import__('os')"}}, source="cfg.yaml")


def test_robustness_uses_it():
    from pipeline.filters.robustness import parse_sigma

    assert parse_sigma("0.4pi") == pytest.approx(0.4 * math.pi)
    with pytest.raises(InputError, match="must be >= 0"):
        parse_sigma("-0.4pi")
