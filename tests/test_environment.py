"""Environment files and the time step (thesis S3, S6; Voxelyze stable step):
an explicit dt above the stable step is refused unless overridden."""

from __future__ import annotations

import logging

import pytest

from pipeline.sim import load_environment
from pipeline.sim.environment import EnvironmentError_


@pytest.mark.parametrize("preset", ["land", "water"])
def test_presets_run_at_or_below_the_stable_step(preset):
    env = load_environment(preset)
    assert env.time_step <= env.recommended_dt


def test_explicit_dt_above_the_stable_step_is_refused_naming_key_and_limit(tmp_path):
    water = load_environment("water")
    with pytest.raises(EnvironmentError_) as ei:
        water.with_(dt=1.4 * water.recommended_dt)
    msg = str(ei.value)
    assert ei.value.key == "dt" and "stable step 0.00355881 s" in msg and "allow_unstable_dt" in msg
    f = tmp_path / "fast.yaml"
    f.write_text("base: water\ndt: 0.005\n")
    with pytest.raises(EnvironmentError_, match=str(f)):
        load_environment(f)
    # the limit follows the material: stiffer voxels lower it
    with pytest.raises(EnvironmentError_, match="'dt'"):
        load_environment("water").with_(E=4 * water.E, dt=0.0032)
    assert water.with_(dt=water.recommended_dt).dt == water.recommended_dt   # the limit itself is fine


def test_override_accepts_it_with_a_loud_warning(tmp_path, caplog):
    f = tmp_path / "fast.yaml"
    f.write_text("base: water\ndt: 0.005\nallow_unstable_dt: true\n")
    with caplog.at_level(logging.WARNING, logger="xenoloop.sim"):
        env = load_environment(f)
    assert env.dt == 0.005
    assert any("above the stable step" in r.getMessage() and str(f) in r.getMessage() for r in caplog.records)


def test_why_it_is_refused_an_oversized_dt_looks_stable_but_moves_wrongly(example_design):
    """S3: the bar's displacement at 1.4 x the stable step is far from the
    one at the preset's dt, while the run still says stable."""
    from pipeline.sim import simulate

    bar = example_design("bar422-wave")
    water = load_environment("water")
    good, = simulate([bar], water, seconds=4.0)
    bad, = simulate([bar], water.with_(dt=0.005, allow_unstable_dt=True), seconds=4.0)
    assert good.stable and bad.stable
    assert abs(bad.displacement - good.displacement) > 0.25 * good.displacement
