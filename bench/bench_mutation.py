"""Speed and identity of the generator's mutation step (thesis S4.1): one
AFPO ``ask`` over a parent population as ``bench_generator.py`` builds it.

``--digest`` prints, per configuration, a SHA-256 over every child's
serialised genotype, every ``cppn.mutate`` report (tries, neutral flag,
operators), the raw float outputs of the body CPPN, the phenotype bytes and
the generation RNG's final state; plus a digest of a short seeded
``run_evolution`` (stub simulator) over its checkpoint and history. A
change meant to be a pure speed-up must leave every line unchanged.

``--time`` prints the wall time of ``afpo.ask`` (50 children by default) for
each seed. Usage::

    python bench/bench_mutation.py --digest
    python bench/bench_mutation.py --time --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pipeline.encoding import cppn
from pipeline.evolve import afpo
from pipeline.evolve.config import GeneratorConfig
from pipeline.evolve.run import make_encoding, make_params, run_evolution

#: configurations whose mutation paths differ (phase CPPN, code-style
#: inputs, restart mode, build constraints as validity, the transport mask)
CONFIGS: dict[str, dict] = {
    "default": {},
    "phase_cppn": {"phase_mode": "cppn"},
    "code_style": {"cppn_style": "code"},
    "restart": {"mutation_mode": "restart", "max_neutral_tries": 300},
    "build_B123": {"build_constraints": ("B1", "B2", "B3"), "max_neutral_tries": 300},
    "transport": {"task": "transport", "lattice": (10, 10, 9), "max_neutral_tries": 300},
}


def parents_state(cfg: GeneratorConfig, seed: int):
    """A scored parent population as after generation 0 (as bench_generator.py)."""
    enc, params = make_encoding(cfg), make_params(cfg)
    rng = np.random.default_rng(seed)
    parents = []
    for i in range(cfg.population):
        g = enc.random(rng)
        ph = enc.express(g)
        parents.append(afpo.Individual(i, g, int(rng.integers(0, 20)), None, i, 0, float(rng.random() * 0.05),
                                       int(np.count_nonzero(ph.body)), int(np.count_nonzero(ph.body == 2)),
                                       True, True, True))
    state = afpo.State(generation=0, population=tuple(parents), next_id=cfg.population,
                       evaluations=cfg.population)
    return enc, params, state


def ask_digest(cfg: GeneratorConfig, seed: int) -> str:
    enc, params, state = parents_state(cfg, seed)
    reports: list = []
    orig = cppn.mutate

    def recording(*a, **k):
        child, rep = orig(*a, **k)
        reports.append((rep.tries, rep.neutral, list(rep.operators)))
        return child, rep

    cppn.mutate = recording
    try:
        rng = afpo.generation_rng(seed, 1)
        cands, _ = afpo.ask(rng, state, params, enc)
    finally:
        cppn.mutate = orig
    h = hashlib.sha256()
    h.update(json.dumps(reports).encode())
    h.update(json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode())
    for c in cands:
        g = c.genotype
        h.update(json.dumps(enc.to_dict(g), sort_keys=True).encode())
        for name, arr in cppn.express(g.body, enc.lattice).items():
            h.update(name.encode() + np.ascontiguousarray(arr).tobytes())
        ph = enc.express(g)
        h.update(ph.key() + ph.body.tobytes() + ph.phase.tobytes())
    return h.hexdigest()


@dataclass
class _FakeResult:
    displacement: float
    stable: bool = True
    error: str | None = None


def _fake_simulate(designs, env, seconds=None, settle=None):
    return [_FakeResult(float((d.phase[d.body == 2] > 0).sum() + 0.01 * d.n_voxels)) for d in designs]


def evolve_digest() -> str:
    cfg = replace(GeneratorConfig(), population=8, generations=3, checkpoint_every=1, seconds=0.5, settle=0.2,
                  max_neutral_tries=300)
    h = hashlib.sha256()
    with tempfile.TemporaryDirectory() as d:
        res = run_evolution(cfg, 1, d, simulate_fn=_fake_simulate)
        h.update(json.dumps([{k: v for k, v in r.items() if "second" not in k and "wall" not in k}
                             for r in res.history], sort_keys=True, default=str).encode())
        for p in sorted(Path(d, "checkpoint").iterdir()):
            if p.suffix == ".json":
                data = json.loads(p.read_text())
                h.update(json.dumps(_strip_times(data), sort_keys=True).encode())
    return h.hexdigest()


def _strip_times(x):
    """Drop wall-clock fields (they differ run to run)."""
    if isinstance(x, dict):
        return {k: _strip_times(v) for k, v in x.items() if "second" not in k and "wall" not in k}
    if isinstance(x, list):
        return [_strip_times(v) for v in x]
    return x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--digest", action="store_true")
    ap.add_argument("--time", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--population", type=int, default=50)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--repeat", type=int, default=1, help="timed asks per seed (the minimum is printed)")
    a = ap.parse_args()
    if a.digest:
        for name in a.configs:
            for seed in a.seeds:
                pop = a.population if name == "default" else min(a.population, 12)
                cfg = replace(GeneratorConfig(), population=pop, **CONFIGS[name])
                print(f"{name} seed={seed} pop={pop} {ask_digest(cfg, seed)}", flush=True)
        print(f"run_evolution {evolve_digest()}", flush=True)
    if a.time:
        cfg = replace(GeneratorConfig(), population=a.population)
        total = total_cpu = 0.0
        for seed in a.seeds:
            enc, params, state = parents_state(cfg, seed)
            best = best_cpu = float("inf")
            for _ in range(a.repeat):
                # as after a generation's evaluation: the parents were just expressed, nothing else
                getattr(cppn, "_MEMOS", {}).clear()      # (memos of the optimised code; absent before)
                getattr(cppn, "_BODIES", {}).clear()
                for p in state.population:
                    enc.express(p.genotype)
                rng = afpo.generation_rng(seed, 1)
                t, c = time.perf_counter(), time.process_time()
                afpo.ask(rng, state, params, enc)
                best = min(best, time.perf_counter() - t)
                best_cpu = min(best_cpu, time.process_time() - c)
            total += best
            total_cpu += best_cpu
            print(f"ask seed={seed} children={a.population}: {best:.3f} s wall, {best_cpu:.3f} s CPU "
                  f"(min of {a.repeat})", flush=True)
        print(f"ask total over seeds {a.seeds}: {total:.3f} s wall, {total_cpu:.3f} s CPU", flush=True)


if __name__ == "__main__":
    main()
