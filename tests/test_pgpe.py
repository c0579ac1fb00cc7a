"""PGPE + Adam, the gradient baseline of thesis S5.5: the estimate against
numerical gradients, the published update, restarts, determinism and
resuming."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.evolve import pgpe


def smooth(x: np.ndarray) -> np.ndarray:
    """A smooth, non-quadratic toy objective, per row."""
    x = np.atleast_2d(x)
    return np.sin(2 * x[:, 0]) + np.cos(x[:, 1]) * x[:, 2] - 0.5 * (x ** 2).sum(1) + 0.3 * x[:, 3] * x[:, 4]


def numerical_grad(f, x, h=1e-5):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (f(x + e)[0] - f(x - e)[0]) / (2 * h)
    return g


def test_mean_gradient_estimate_matches_numerical_gradient():
    rng = np.random.default_rng(0)
    mu = np.array([0.3, -0.7, 0.5, 1.1, -0.2])
    sigma = np.full(5, 0.02)          # small spread: grad J(mu, sigma) ~ grad f(mu)
    eps = rng.standard_normal((20000, 5)) * sigma
    g, _ = pgpe.gradient_estimate(eps, smooth(mu + eps), smooth(mu - eps), sigma, baseline=0.0)
    ref = numerical_grad(smooth, mu)
    np.testing.assert_allclose(g, ref, atol=0.02 * np.abs(ref).max())
    # and it is not trivially close: a wrong sign or a missing 1/(2 sigma^2) fails
    assert np.linalg.norm(g - ref) < 0.05 * np.linalg.norm(ref)


def test_sigma_gradient_estimate_matches_the_smoothed_objective():
    # f = sum a x^2 + c.x: J(mu, sigma) = f(mu) + sum a sigma^2, dJ/dsigma = 2 a sigma
    a = np.array([-1.0, 0.5, -2.0])
    c = np.array([0.3, -0.2, 0.1])

    def f(x):
        return (a * x ** 2).sum(-1) + x @ c

    def J(mu, sigma):
        return f(mu) + (a * sigma ** 2).sum()

    mu, sigma = np.array([0.2, 0.1, -0.4]), np.array([0.3, 0.2, 0.5])
    eps = np.random.default_rng(1).standard_normal((200000, 3)) * sigma
    rp, rm = f(mu + eps), f(mu - eps)
    b = float(np.mean(np.concatenate([rp, rm])))
    _, gs = pgpe.gradient_estimate(eps, rp, rm, sigma, b)
    h = 1e-6
    num = np.array([(J(mu, sigma + h * e) - J(mu, sigma - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(gs, num, rtol=0.05)


def test_tell_is_the_published_update():
    """One tell by hand: centred ranks - weight decay, Adam(beta1 0.99) on
    sum (r+ - r-) eps, clipped sigma step, sigma decay."""
    P = pgpe.Params(population_size=6)
    s = pgpe.init(4, P)
    x, s1 = pgpe.ask(np.random.default_rng(3), s, P)
    f = np.array([3.0, 1.0, 2.0, 0.5, 4.0, -1.0])
    s2, _ = pgpe.tell(x, f, s1, P)
    r = pgpe.centered_ranks(f) - 0.01 * np.mean(x ** 2, 1)
    np.testing.assert_allclose(pgpe.centered_ranks(f), [0.3, -0.1, 0.1, -0.3, 0.5, -0.5])
    eps = s1.epsilon
    g = (r[:3] - r[3:]) @ eps
    m, v = 0.01 * g, 0.001 * g * g
    step = 0.01 * np.sqrt(1 - 0.999) / (1 - 0.99) * m / (np.sqrt(v) + 1e-8)
    np.testing.assert_allclose(s2.mu, step)
    S = (eps ** 2 - 0.01) / 0.1
    ds = ((r[:3] + r[3:]) / 2 - r.mean()) @ S / 6
    sig = 0.1 + np.clip(0.2 * ds, -0.02, 0.02)
    sig[sig > 0.01] *= 0.999
    np.testing.assert_allclose(s2.sigma, sig)
    assert s2.adam_t == 1 and s2.evaluations == 6 and s2.epsilon is None


def test_ascends_a_toy_problem():
    P = pgpe.Params(population_size=20, learning_rate=0.05, learning_rate_limit=0.05, weight_decay=0.0)
    target = np.array([0.5, -0.3, 0.2, 0.8])
    s = pgpe.init(4, P)
    for gen in range(300):
        x, s = pgpe.ask(pgpe.generation_rng(7, gen), s, P)
        s, _ = pgpe.tell(x, -((x - target) ** 2).sum(1), s, P)
    assert np.abs(s.mu - target).max() < 0.1


def test_restart_resets_the_state_every_n_evaluations():
    P = pgpe.Params(population_size=10, restart_every=30)
    s = pgpe.init(3, P)
    seen = []
    for gen in range(7):
        x, s = pgpe.ask(pgpe.generation_rng(1, gen), s, P)
        s, m = pgpe.tell(x, x.sum(1), s, P)
        seen.append(m["restarted"])
    # 10 evaluations per generation: restarts after generations 3 and 6
    assert seen == [False, False, True, False, False, True, False]
    assert s.restarts == 2 and s.evaluations == 70 and s.evaluations_at_restart == 60
    x, s_before = pgpe.ask(pgpe.generation_rng(1, 7), s, P)
    s_before, _ = pgpe.tell(x, x.sum(1), s_before, P, n_evaluations=10)
    r = pgpe.restart(s_before, P)
    fresh = pgpe.init(3, P)
    for k in ("mu", "sigma", "adam_m", "adam_v"):
        np.testing.assert_array_equal(getattr(r, k), getattr(fresh, k))
    assert r.adam_t == 0 and r.learning_rate == P.learning_rate
    assert r.best_fitness == s_before.best_fitness and r.evaluations == s_before.evaluations
    # without restarts the state drifts away from the start
    P0 = pgpe.Params(population_size=10)
    s0 = pgpe.init(3, P0)
    for gen in range(7):
        x, s0 = pgpe.ask(pgpe.generation_rng(1, gen), s0, P0)
        s0, _ = pgpe.tell(x, x.sum(1), s0, P0)
    assert s0.restarts == 0 and np.abs(s0.mu).min() > 0


def test_ternary_thresholds():
    cells = pgpe.ternary(np.array([-0.2, -0.05, 0.0, 0.05, 0.06, -0.051]))
    np.testing.assert_array_equal(cells, [0, 2, 2, 2, 1, 0])
    assert pgpe.ternary(np.zeros((2, 8)), shape=(2, 2, 2)).shape == (2, 2, 2, 2)
    # the published start (mu 0, sigma 0.1) holds all three tissues
    x = np.random.default_rng(0).standard_normal(100000) * 0.1
    frac = np.bincount(pgpe.ternary(x), minlength=3) / x.size
    np.testing.assert_allclose(frac, [0.3085, 0.3085, 0.3829], atol=0.01)


def test_deterministic_and_resumable(tmp_path):
    P = pgpe.Params(population_size=8, restart_every=40)

    def run(s, g0, g1):
        for gen in range(g0, g1):
            x, s = pgpe.ask(pgpe.generation_rng(5, gen), s, P)
            s, _ = pgpe.tell(x, np.sin(x).sum(1), s, P)
        return s

    full = run(pgpe.init(6, P), 0, 12)
    half = run(pgpe.init(6, P), 0, 5)
    pgpe.save(tmp_path / "ck.json", half, 5, P)
    back = pgpe.load(tmp_path / "ck.json", 5, P)
    resumed = run(back, back.generation + 1, 12)
    for k in ("mu", "sigma", "adam_m", "adam_v", "best_x"):
        np.testing.assert_array_equal(getattr(resumed, k), getattr(full, k))
    assert resumed.best_fitness == full.best_fitness and resumed.restarts == full.restarts == 2
    with pytest.raises(pgpe.PGPEError, match="seed"):
        pgpe.load(tmp_path / "ck.json", 6, P)
    with pytest.raises(pgpe.PGPEError, match="params.restart_every"):
        pgpe.load(tmp_path / "ck.json", 5, pgpe.Params(population_size=8))
    assert pgpe.load(tmp_path / "none.json", 5, P) is None


def test_bad_input_is_named():
    with pytest.raises(pgpe.PGPEError, match="population_size"):
        pgpe.Params(population_size=51)
    with pytest.raises(pgpe.PGPEError, match="restart_every"):
        pgpe.Params(restart_every=0)
    P = pgpe.Params(population_size=4)
    s = pgpe.init(2, P)
    with pytest.raises(pgpe.PGPEError, match="ask"):
        pgpe.tell(np.zeros((4, 2)), np.zeros(4), s, P)
    x, s = pgpe.ask(np.random.default_rng(0), s, P)
    with pytest.raises(pgpe.PGPEError, match="finite"):
        pgpe.tell(x, np.array([1.0, np.nan, 0, 0]), s, P)
    with pytest.raises(pgpe.PGPEError, match="fitness"):
        pgpe.tell(x, np.zeros(3), s, P)


# -- a whole PGPE trial on the workspace (S5.5, Fig. S16) ----------------------
def _fake_simulate(designs, env, seconds=None, settle=None):
    from types import SimpleNamespace
    return [SimpleNamespace(displacement=float((d.phase[d.body == 2] > 0).sum() + 0.1 * (d.body == 1).sum()),
                            stable=True) for d in designs]


def _cfg(**kw):
    from dataclasses import replace
    from pipeline.evolve.config import GeneratorConfig
    base = dict(population=10, generations=6, checkpoint_every=2, seconds=0.5, settle=0.2, min_fill=0.0)
    return replace(GeneratorConfig(), **{**base, **kw})


def test_pgpe_trial_outputs_resume_and_determinism(tmp_path):
    from pipeline.design import load_design
    from pipeline.evolve.pgpe_run import run_pgpe

    full = run_pgpe(_cfg(), 3, tmp_path / "a", simulate_fn=_fake_simulate, restart_every=30)
    d = load_design(tmp_path / "a" / "champion.design.json")
    assert d.provenance["algorithm"] == "pgpe" and d.provenance["fitness"] == full.state.best_fitness
    assert "genome" not in d.extra and np.array(d.extra["policy"]["mu"]).shape == (8, 8, 7)
    # the champion's score is what the (fake) simulator gives its design
    assert _fake_simulate([d], None)[0].displacement == pytest.approx(d.provenance["fitness"])
    assert len(full.history) == 7 and full.state.restarts >= 1
    # killed after generation 3, started again: the same run
    run_pgpe(_cfg(), 3, tmp_path / "b", simulate_fn=_fake_simulate, restart_every=30, stop_after=3)
    res = run_pgpe(_cfg(), 3, tmp_path / "b", simulate_fn=_fake_simulate, restart_every=30)
    assert res.resumed_from == 2          # the last checkpoint (every 2 generations)
    np.testing.assert_array_equal(res.state.mu, full.state.mu)
    assert load_design(tmp_path / "b" / "champion.design.json").body.tolist() == d.body.tolist()
    from pipeline.evolve.config import ConfigError
    with pytest.raises(ConfigError, match="restart_every"):
        run_pgpe(_cfg(generations=8), 3, tmp_path / "b", simulate_fn=_fake_simulate, restart_every=None)


def test_pgpe_trial_refuses_what_it_cannot_do(tmp_path):
    from pipeline.evolve.config import ConfigError
    from pipeline.evolve.pgpe_run import run_pgpe

    with pytest.raises(ConfigError, match="population"):
        run_pgpe(_cfg(population=9), 1, tmp_path, simulate_fn=_fake_simulate)
    with pytest.raises(ConfigError, match="phase_mode"):
        run_pgpe(_cfg(phase_mode="cppn"), 1, tmp_path, simulate_fn=_fake_simulate)


def test_generator_algorithm_switch(tmp_path):
    """generator.algorithm: pgpe runs the S5.5 baseline through the same
    entry point as AFPO; a bad value is a named error."""
    from pipeline.design import load_design
    from pipeline.evolve.config import ConfigError, generator_config
    from pipeline.evolve.run import run_evolution

    cfg = generator_config({"algorithm": "pgpe-restart", "population": 10, "generations": 3, "min_fill": 0.0,
                            "seconds": 0.5, "settle": 0.2, "checkpoint_every": 1}, "test.yaml")
    res = run_evolution(cfg, 2, tmp_path / "r", simulate_fn=_fake_simulate)
    d = load_design(tmp_path / "r" / "champion.design.json")
    assert d.id == "c1-r002" and d.provenance["algorithm"] == "pgpe" and d.provenance["restart_every"] == 1000
    assert (tmp_path / "r" / "checkpoint" / "pgpe.json").exists() and len(res.history) == 4
    afpo_cfg = generator_config({"population": 4, "generations": 1, "seconds": 0.5, "settle": 0.2}, "t.yaml")
    assert afpo_cfg.algorithm == "afpo" and "algorithm" not in afpo_cfg.fingerprint()
    with pytest.raises(ConfigError, match="generator.algorithm"):
        generator_config({"algorithm": "sgd"}, "test.yaml")
