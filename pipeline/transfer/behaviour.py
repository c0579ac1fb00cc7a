"""Behaviour step of the transferability filter (thesis S9.1, Fig. 7.4):
the noisy in-silico runs of a design (``silico/{id}.json``) and the three
S9.1 tests of its organisms' lab tracks against them."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from pipeline.behaviour.silico import SilicoBehaviour, simulate_behaviour
from pipeline.behaviour.stats import (TestResult, benjamini_hochberg, displacement_test, heading_test,
                                      pair_silico, pair_vivo)
from pipeline.behaviour.tracks import direction4, mean_heading, summarise
from pipeline.design import Design
from pipeline.io import load_json, output_path, write_json_atomic
from pipeline.transfer.config import TransferConfig

log = logging.getLogger("xenoloop.transfer")

#: the columns of behaviour.csv and silico.csv, in order
BEHAVIOUR_COLUMNS = ["organism", "design", "track", "orientation", "trial", "duration_s", "n_frames",
                     "displacement_um", "heading_deg", "direction", "short_for_smoothing"]
SILICO_COLUMNS = ["design", "run", "orientation", "displacement_um", "dx_um", "dy_um", "heading_deg",
                  "contact_fraction", "stable"]


def silico_for(design: Design, tc: TransferConfig, out: Path) -> SilicoBehaviour:
    """``tc.runs`` noisy runs per orientation of ``design`` (S9.1), written to
    ``out/silico/{id}.json``."""
    log.info("silico: %s, %d noisy runs x 2 orientations x %.1f s", design.id, tc.runs, tc.seconds)
    sb = simulate_behaviour(design, env=tc.environment, runs=tc.runs, seconds=tc.seconds, settle=tc.settle,
                            sigma=tc.sigma, seed=tc.seed, voxel_um=tc.voxel_um, invert_axis=tc.invert_axis,
                            record_hz=tc.record_hz)
    write_json_atomic(output_path(out, f"silico/{design.id}.json"), sb.to_dict())
    return sb


def load_silico(path: Path, tc: TransferConfig) -> SilicoBehaviour | None:
    """The runs stored at ``path`` if they were made with ``tc``'s settings,
    else None (missing or stale: recompute)."""
    if not path.exists():
        return None
    sb = SilicoBehaviour.from_dict(load_json(path))
    if (sb.seed != tc.seed or abs(sb.seconds - tc.seconds) > 1e-9 or abs(sb.sigma - tc.sigma) > 1e-12
            or len(sb.of("upright")) != tc.runs or abs(sb.um_per_m - tc.voxel_um / _voxel_size(tc)) > 1e-6):
        return None  # made with other settings: recompute
    return sb


def _voxel_size(tc: TransferConfig) -> float:
    from pipeline.sim import load_environment

    return float(load_environment(tc.environment).voxel_size)


def behaviour_stats(design_id: str, organisms: list, silico: SilicoBehaviour | None,
                    tc: TransferConfig) -> tuple[dict, list[dict]]:
    """The three S9.1 tests for one design + per-track rows."""
    rows = []
    predicted = None
    if silico is not None:   # an unstable run predicts nothing (its displacement is not 0 but unknown)
        up = [r for r in silico.of("upright") if r.stable]
        predicted = mean_heading(np.array([[r.dx_um, r.dy_um] for r in up])) if up else None
    k = n = 0
    vivo_pairs: list[tuple[float, float]] = []
    per_org = {}
    for org in organisms:
        sums = [summarise(t, tc.smooth_sigma_s) for t in org.tracks]
        ups = [s for s in sums if s.orientation == "upright"]
        invs = [s for s in sums if s.orientation == "inverted"]
        org_dir = None
        if ups and predicted is not None:
            vec = np.array([[s.displacement_um * math.cos(math.radians(s.heading_deg)),
                             s.displacement_um * math.sin(math.radians(s.heading_deg))] for s in ups])
            org_dir = direction4(mean_heading(vec), predicted)
            n += 1
            k += org_dir == "forward"
        pairs = pair_vivo([(s.trial, s.displacement_um) for s in ups], [(s.trial, s.displacement_um) for s in invs])
        vivo_pairs += pairs
        per_org[org.name] = {"upright_tracks": len(ups), "inverted_tracks": len(invs), "direction": org_dir,
                             "pairs": len(pairs)}
        for s in sums:
            rows.append({"organism": org.name, "design": design_id, "track": s.name, "orientation": s.orientation,
                         "trial": s.trial, "duration_s": round(s.duration_s, 3), "n_frames": s.n_frames,
                         "displacement_um": round(s.displacement_um, 3), "heading_deg": round(s.heading_deg, 2),
                         "direction": direction4(s.heading_deg, predicted) if predicted is not None else "",
                         "short_for_smoothing": s.short, "_xy": s.xy_um})
    tests = [heading_test(k, n),
             displacement_test("displacement upright vs inverted, in vivo",
                               [u for u, _ in vivo_pairs], [v for _, v in vivo_pairs])]
    if silico is not None:
        pairs, excluded = pair_silico([(r.displacement_um, r.stable) for r in silico.of("upright")],
                                      [(r.displacement_um, r.stable) for r in silico.of("inverted")])
        t3 = displacement_test("displacement upright vs inverted, in silico",
                               [u for u, _ in pairs], [v for _, v in pairs])
        t3.detail["excluded_unstable_pairs"] = excluded
        t3.detail["unstable_runs"] = sum(not r.stable for r in silico.runs)
        if excluded:
            t3.note = "; ".join(x for x in (f"{excluded} of {len(pairs) + excluded} pairs excluded "
                                            "(a run of the pair went unstable)", t3.note) if x)
        tests.append(t3)
    else:
        tests.append(TestResult("displacement upright vs inverted, in silico", "scipy.stats.wilcoxon", 0, None,
                                note="no simulation"))
    benjamini_hochberg(tests)
    stable_up = [r for r in silico.of("upright") if r.stable] if silico else []
    contact_silico = float(np.mean([r.contact_fraction for r in stable_up])) if stable_up else None
    given = [o.contact_fraction for o in organisms if o.contact_fraction is not None]
    contact_vivo = float(np.mean(given)) if given else 1.0
    out = {"design": design_id, "organisms": sorted(o.name for o in organisms),
           "predicted_heading_deg": predicted, "tests": [t.to_dict() for t in tests],
           "fdr": "Benjamini-Hochberg over the tests with a p-value: "
                  'scipy.stats.false_discovery_control(p, method="bh")',
           "per_organism": per_org,
           "contact": {"silico_upright_mean": contact_silico, "vivo": contact_vivo,
                       "vivo_source": "metadata contact_fraction" if given else
                       "assumed 1.0: deciliated organisms always keep their ventral surface on the dish (S6)"},
           "displacement": {
               "silico_upright_median_um": float(np.median([r.displacement_um for r in stable_up]))
               if stable_up else None,
               "silico_seconds": silico.seconds if silico else None,
               "vivo_upright_median_um": float(np.median([r["displacement_um"] for r in rows
                                                          if r["orientation"] == "upright"]))
               if any(r["orientation"] == "upright" for r in rows) else None}}
    return out, rows



def silico_rows(design_id: str, sb: SilicoBehaviour) -> list[dict]:
    """One design's rows of silico.csv: every noisy run (S9.1)."""
    return [{"design": design_id, "run": r.run, "orientation": r.orientation,
             "displacement_um": round(r.displacement_um, 3), "dx_um": round(r.dx_um, 3),
             "dy_um": round(r.dy_um, 3), "heading_deg": round(r.heading_deg, 2),
             "contact_fraction": round(r.contact_fraction, 4), "stable": r.stable} for r in sb.runs]
