"""``xenoloop transfer``: the transferability filter (thesis 7.4, S9,
Fig. 7.4, Fig. S8) and the constraints it feeds back (Fig. 7.1, S6).

Reads a lab cycle folder (``lab_data/cycle{N}``, layout in
``lab_data/README.md``) and the designs the organisms embody, and writes
into ``--out``:

``structure.csv``      per picture: structural error (um, fraction of the
                       diameter), best pose, per-tissue Hausdorff and IoU,
                       the best-matching candidate design
``behaviour.csv``      per lab track: smoothed net displacement, heading
                       (design frame), direction (forward/left/backward/right)
``silico.csv``         per noisy simulation: displacement, heading, contact
``stats.json``         the three S9.1 tests with the test named, BH-adjusted
``plots/fig74_{design}.png``  silico vs vivo trajectories (Fig. 7.4 C, F)
``overlays/{organism}/{picture}.png``  Hausdorff worst points (Fig. S8)
``constraints.yaml``   constraints for the next cycle with their evidence
``next_cycle.yaml``    the environment/generator/build_filter/protocol settings
                       with the enabled constraints applied (a preview; the
                       next cycle's generator, build filter and protocol
                       stage read constraints.yaml themselves)
``report.md``, ``errors.json``  what was read, what could not be and why

Steps (Snakemake runs them as separate jobs so new pictures rescore only
their organism): ``--step structure --organism NAME`` writes
``organisms/NAME/structure.json``; ``--step silico --design-id ID`` writes
``silico/ID.json``; ``--step gather`` builds everything else from those
(computing any that are missing). ``--step all`` (default) does all of it.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.behaviour.silico import SilicoBehaviour, simulate_behaviour
from pipeline.behaviour.stats import (TestResult, benjamini_hochberg, displacement_test, heading_test,
                                      pair_silico, pair_vivo)
from pipeline.behaviour.tracks import direction4, mean_heading, summarise
from pipeline.design import Design, DesignError, load_design
from pipeline.feedback.constraints import (Evidence, apply_review, build_filter_evidence, derive_constraints,
                                           evidence_text,
                                           write_constraints, write_next_config)
from pipeline.imaging.autocrop import AutocropError
from pipeline.imaging.structure import PoseGrid, save_overlay, score_picture
from pipeline.io import (load_json, load_mapping, load_yaml, output_path, write_csv_atomic, write_json_atomic,
                         write_text_atomic)
from pipeline.labdata.loader import LabFileError, load_cycle, load_organism, organism_folders
from pipeline.settings import (ENVIRONMENT, Problem, Settings, angle, boolean, choice, integer, number,
                               options_from, text)

log = logging.getLogger("xenoloop.transfer")


@dataclass(frozen=True)
class TransferConfig:
    """The ``transfer:`` section of config/config.yaml (paper values noted)."""

    runs: int = 25                    # S9.1: 25 noisy evaluations per orientation
    seconds: float = 60.0             # S9.1: 18750 steps = 60 s
    settle: float | None = None       # null: the environment's (1 s = 312 steps)
    sigma: float = 0.4 * math.pi      # S9.1 phase noise s.d. (rad)
    seed: int = 0                     # noise seed of the silico runs
    smooth_sigma_s: float = 30.0      # S9.1 Gaussian smoothing of lab tracks (s)
    invert_axis: str = "x"            # 180 deg about the transverse plane
    record_hz: float = 2.0            # silico trajectory sampling for the plot
    threshold: float = 10.0           # S9.1 autocrop threshold (/255)
    use_colour: bool = True           # channel convention constrains label matching
    score_all_candidates: bool = True # rank every known design for every picture
    pose_grid: dict | str = field(default_factory=dict)   # preset (all-rotations | paper) and/or
                                                          # elevation, azimuth, rotation [lo, hi], step, mirror
    body_length_um: float | None = None   # null: build_filter.body_length_um (850)
    environment: str | None = None    # null: the top-level environment
    overlays: bool = True
    lab_dir: str = "lab_data"         # used by the Snakemake rules
    designs: list = field(default_factory=list)   # extra design paths (Snakemake rules)
    from_build_filter: bool = True    # Snakemake rules: search the build filter's selection too

    @classmethod
    def from_config(cls, cfg: dict | None, source: str = "config") -> "TransferConfig":
        """From a whole config mapping (every key the stage reads checked once,
        by :func:`transfer_settings`' options)."""
        s = transfer_settings()
        s.update(dict(cfg or {}), source)
        return cls.from_settings(s)

    @classmethod
    def from_settings(cls, s: Settings) -> "TransferConfig":
        kw = s.section_values("transfer")
        if kw["body_length_um"] is None:
            kw["body_length_um"] = s.values["build_filter.body_length_um"]
        if kw["environment"] is None:
            kw["environment"] = s.values["environment"]
        return cls(**kw)

    @property
    def voxel_um(self) -> float:
        return float(self.body_length_um or 850.0) / 8.0


def _pose_grid(v: Any) -> Any:
    try:
        PoseGrid.from_dict(v)
    except (TypeError, ValueError) as exc:
        raise Problem(str(exc)) from None
    return v


def _paths(v: Any) -> list:
    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        raise Problem(f"must be a list of paths, got {v!r}")
    return v


#: the transfer section's options (defaults: TransferConfig)
OPTIONS = options_from(TransferConfig, {
    "runs": integer(0), "seconds": number(0, lo_open=True), "settle": number(0, optional=True),
    "sigma": angle(), "seed": integer(0), "smooth_sigma_s": number(0, lo_open=True),
    "invert_axis": choice("x", "y"), "record_hz": number(0, lo_open=True), "threshold": number(0, 255),
    "use_colour": boolean(), "score_all_candidates": boolean(), "pose_grid": _pose_grid,
    "body_length_um": number(0, lo_open=True, optional=True), "environment": text(optional=True),
    "overlays": boolean(), "lab_dir": text(), "designs": _paths, "from_build_filter": boolean(),
})


def transfer_settings() -> Settings:
    """The transfer stage reads its section, the top-level environment and
    the generator, build filter and protocol sections (the feedback rules
    compare their values; next_cycle.yaml previews them), each key checked
    by the option of the stage that owns it."""
    from pipeline.evolve.config import OPTIONS as GENERATOR
    from pipeline.filters.settings import SHARED as BUILD_FILTER
    from pipeline.protocol.settings import SHARED as PROTOCOL

    return Settings("transfer", OPTIONS, {**ENVIRONMENT, **BUILD_FILTER, **PROTOCOL,
                                          **{f"generator.{k}": o for k, o in GENERATOR.items()}})


# -- designs -----------------------------------------------------------------
def find_designs(paths: list[Path]) -> tuple[dict[str, Design], list[LabFileError]]:
    """Designs by id from files and folders (searched recursively)."""
    found: dict[str, Design] = {}
    errors: list[LabFileError] = []
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            files += sorted(p.rglob("*.design.json"))
        elif p.exists():
            files.append(p)
        else:
            errors.append(LabFileError(p, "designs", "does not exist"))
    for f in files:
        try:
            d = load_design(f)
        except DesignError as exc:
            errors.append(LabFileError(f, exc.field, exc.problem))
            continue
        if d.id in found and not np.array_equal(found[d.id].body, d.body):
            log.warning("design id %s appears twice with different bodies; keeping %s", d.id, found[d.id].source)
            continue
        found.setdefault(d.id, d)
    return found, errors


# -- structure ---------------------------------------------------------------
def score_organism(folder: Path, designs: dict[str, Design], tc: TransferConfig, out: Path,
                   cache: dict | None = None) -> dict:
    """Score every picture of one organism; the result is also written to
    ``out/organisms/{name}/structure.json``."""
    org, errs = load_organism(folder, designs.keys())
    cache = {} if cache is None else cache   # each design is rendered once for all of its pictures
    result: dict[str, Any] = {"organism": folder.name, "design_id": org.design_id if org else None,
                              "images": [], "errors": [e.to_dict() for e in errs],
                              "warnings": list(org.warnings) if org else []}
    if org is not None:
        grid = PoseGrid.from_dict(tc.pose_grid)
        declared = designs[org.design_id]
        cands = [declared] + ([d for i, d in sorted(designs.items()) if i != org.design_id]
                              if tc.score_all_candidates else [])
        for im in org.images:
            try:
                pic, scores = score_picture(im.rgb, cands, um_per_px=im.um_per_px, grid=grid,
                                            body_length_um=tc.body_length_um or 850.0, threshold=tc.threshold,
                                            use_colour=tc.use_colour, cache=cache)
            except AutocropError as exc:
                result["errors"].append({"file": im.path, "field": "pixels", "problem": str(exc)})
                continue
            own = next(s for s in scores if s.design == org.design_id)
            if own.pose_on_edge:
                log.warning("%s: best pose on the edge of the searched range: %s (widen transfer.pose_grid)",
                            im.path, "; ".join(own.pose_on_edge))
            entry = {"image": im.name, "file": im.path, "orientation": im.orientation,
                     "declared": own.to_dict(), "ranking": [s.to_dict() for s in scores]}
            if tc.overlays:
                op = output_path(out, f"overlays/{org.name}/{Path(im.name).stem}.png")
                save_overlay(op, pic, own, title=f"{org.name} / {im.name}")
                entry["overlay"] = str(op.relative_to(out))
            result["images"].append(entry)
    write_json_atomic(output_path(out, f"organisms/{folder.name}/structure.json"), result, indent=1)
    return result


# -- behaviour ---------------------------------------------------------------
def silico_for(design: Design, tc: TransferConfig, out: Path) -> SilicoBehaviour:
    log.info("silico: %s, %d noisy runs x 2 orientations x %.1f s", design.id, tc.runs, tc.seconds)
    sb = simulate_behaviour(design, env=tc.environment, runs=tc.runs, seconds=tc.seconds, settle=tc.settle,
                            sigma=tc.sigma, seed=tc.seed, voxel_um=tc.voxel_um, invert_axis=tc.invert_axis,
                            record_hz=tc.record_hz)
    write_json_atomic(output_path(out, f"silico/{design.id}.json"), sb.to_dict())
    return sb


def load_silico(path: Path, tc: TransferConfig) -> SilicoBehaviour | None:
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


# -- gather ------------------------------------------------------------------
def gather(lab_dir: Path, designs: dict[str, Design], design_errors: list[LabFileError], tc: TransferConfig,
           out: Path, cfg: dict, cycle: int | None, review: Path | None, compute_missing: bool = True,
           reuse: bool = True, build_filter: Path | None = None) -> int:
    """Everything from the per-organism and per-design results (reused from
    ``out`` when ``reuse``, else recomputed), then the tables, statistics,
    constraints and report (S9). A lab folder that is missing, holds no
    organism or none that can be read is a :class:`LabFileError`.
    ``build_filter`` (this cycle's build_filter.csv) adds its verdicts to the
    evidence for the next cycle's constraints."""
    from pipeline.behaviour.plot import plot_transfer

    folders = organism_folders(lab_dir)   # missing or empty: an error, not an empty constraints.yaml
    lab = load_cycle(lab_dir, designs.keys())
    if not lab.organisms:
        first = lab.errors[0] if lab.errors else "no metadata.yaml could be read"
        raise LabFileError(lab_dir, "organisms", f"none of its {len(folders)} organism folder(s) could be read "
                                                 f"({len(lab.errors)} error(s); first: {first})")
    errors = [e.to_dict() for e in design_errors] + [e.to_dict() for e in lab.errors]
    warnings = [w for o in lab.organisms for w in o.warnings]
    for w in warnings:
        log.warning("%s", w)
    cache: dict = {}
    structure_rows, struct_all = [], []
    for folder in folders:
        sp = out / "organisms" / folder.name / "structure.json"
        res = load_json(sp) if reuse and sp.exists() else (
            score_organism(folder, designs, tc, out, cache) if compute_missing else None)
        if res is None:
            continue
        for e in res.get("errors", []):
            if e not in errors and not any(e["file"] == x["file"] and e["problem"] == x["problem"] for x in errors):
                errors.append(e)
        for im in res["images"]:
            d = im["declared"]
            best = im["ranking"][0]
            struct_all.append((res["organism"], d))
            structure_rows.append({
                "organism": res["organism"], "design": d["design"], "image": im["image"],
                "orientation": im["orientation"], "structural_error_um": d["structural_error_um"],
                "error_fraction": d["error_fraction"], "elevation": d["pose"]["elevation"],
                "azimuth": d["pose"]["azimuth"], "rotation": d["pose"]["rotation"],
                "mirrored": d["pose"].get("mirrored", False), "pose_on_edge": "; ".join(d.get("pose_on_edge", [])),
                "hausdorff_passive_um": d["hausdorff_um"]["passive"],
                "hausdorff_contractile_um": d["hausdorff_um"]["contractile"],
                "iou_passive": d["iou"]["passive"], "iou_contractile": d["iou"]["contractile"],
                "missing_tissue": ";".join(d["missing_tissue"]), "um_per_px": d["um_per_px"],
                "scale_source": d["scale_source"], "diameter_um": d["diameter_um"],
                "concavity_fill": "" if d["concavity_fill"] is None else d["concavity_fill"],
                "contractile_share_vivo": d["contractile_share"]["vivo"],
                "contractile_share_silico": d["contractile_share"]["silico"],
                "best_candidate": best["design"], "best_candidate_error_um": best["structural_error_um"],
                "overlay": im.get("overlay", "")})
    s_header = ["organism", "design", "image", "orientation", "structural_error_um", "error_fraction", "elevation",
                "azimuth", "rotation", "mirrored", "pose_on_edge", "hausdorff_passive_um", "hausdorff_contractile_um",
                "iou_passive", "iou_contractile", "missing_tissue", "um_per_px", "scale_source", "diameter_um", "concavity_fill",
                "contractile_share_vivo", "contractile_share_silico", "best_candidate", "best_candidate_error_um",
                "overlay"]
    write_csv_atomic(out / "structure.csv", s_header, structure_rows)

    by_design: dict[str, list] = {}
    for org in lab.organisms:
        by_design.setdefault(org.design_id, []).append(org)
    stats: dict[str, Any] = {"lab_dir": str(lab_dir), "smooth_sigma_s": tc.smooth_sigma_s, "designs": {}}
    beh_rows, silico_rows = [], []
    for did, orgs in sorted(by_design.items()):
        sb = load_silico(output_path(out, f"silico/{did}.json"), tc) if reuse else None
        if sb is None and compute_missing and tc.runs > 0:
            sb = silico_for(designs[did], tc, out)
        st, rows = behaviour_stats(did, orgs, sb, tc)
        stats["designs"][did] = st
        beh_rows += rows
        if sb is not None:
            for r in sb.runs:
                silico_rows.append({"design": did, "run": r.run, "orientation": r.orientation,
                                    "displacement_um": round(r.displacement_um, 3), "dx_um": round(r.dx_um, 3),
                                    "dy_um": round(r.dy_um, 3), "heading_deg": round(r.heading_deg, 2),
                                    "contact_fraction": round(r.contact_fraction, 4), "stable": r.stable})
        plot_transfer(output_path(out, f"plots/fig74_{did}.png"),
                      [r.xy_um for r in sb.of("upright")] if sb else [],
                      [r.xy_um for r in sb.of("inverted")] if sb else [],
                      [r["_xy"] for r in rows if r["orientation"] == "upright"],
                      [r["_xy"] for r in rows if r["orientation"] == "inverted"],
                      title=f"{did}: silico ({sb.seconds:.0f} s runs) vs vivo (smoothed sigma {tc.smooth_sigma_s:g} s)"
                      if sb else f"{did}: vivo tracks (no simulation)")
    b_header = ["organism", "design", "track", "orientation", "trial", "duration_s", "n_frames", "displacement_um",
                "heading_deg", "direction", "short_for_smoothing"]
    write_csv_atomic(out / "behaviour.csv", b_header, beh_rows)
    write_csv_atomic(out / "silico.csv", ["design", "run", "orientation", "displacement_um", "dx_um", "dy_um",
                                          "heading_deg", "contact_fraction", "stable"], silico_rows)

    # -- evidence -> constraints
    evidence = _evidence(stats, struct_all)
    if build_filter is not None:   # the cycle's build filter verdicts (S7.2) -> generator constraints
        evidence["unbuildable_share"] = build_filter_evidence(build_filter)
    constraints, quiet = derive_constraints(evidence, cfg)
    rv = None
    if review is not None and review.exists():
        rv = load_yaml(review)
        constraints = apply_review(constraints, rv, str(review))
    stats["evidence"] = {k: {"value": v.value, "organisms": v.organisms, "detail": v.detail}
                         for k, v in evidence.items()}
    write_json_atomic(out / "stats.json", _clean(stats), indent=1)
    write_constraints(out / "constraints.yaml", constraints, quiet, cycle=cycle,
                      sources={"lab_dir": str(lab_dir), "review": str(review) if rv else None})
    write_next_config({k: cfg.get(k) for k in ("environment", "generator", "build_filter", "protocol")
                       if k in cfg}, out / "constraints.yaml", out / "next_cycle.yaml")
    write_json_atomic(out / "errors.json", errors, indent=1)
    for e in errors:   # not only in report.md: what was skipped is said where the command runs
        log.error("not used: %s: %s: %s", e["file"], e["field"], e["problem"])
    _report(out / "report.md", lab, structure_rows, stats, constraints, errors, warnings)
    log.info("transfer: %d organisms, %d pictures scored, %d tracks, %d bad files, %d constraints -> %s",
             len(lab.organisms), len(structure_rows), len(beh_rows), len(errors), len(constraints), out)
    return 0


def _evidence(stats: dict, struct_all: list[tuple[str, dict]]) -> dict[str, Evidence]:
    ev: dict[str, Evidence] = {}
    gaps, ps, orgs = [], [], []
    for did, st in stats["designs"].items():
        c = st["contact"]
        if c["silico_upright_mean"] is not None:
            gaps.append(c["vivo"] - c["silico_upright_mean"])
        tests = {t["name"]: t for t in st["tests"]}
        # a test too small to ever reach p < 0.05 is no evidence of failure:
        # binomial needs n >= 3 (0.25^3 = 0.016), signed-rank n >= 6 (2/2^6 = 0.031)
        for name, n_min in (("heading in vivo vs in silico", 3), ("displacement upright vs inverted, in vivo", 6)):
            t = tests.get(name, {})
            if t.get("p_bh") is not None and t.get("n", 0) >= n_min:
                ps.append(t["p_bh"])
        orgs += st["organisms"]
    ev["contact_gap"] = Evidence("contact_gap", max(gaps) if gaps else None, sorted(set(orgs)),
                                 "vivo contact fraction minus mean silico contact fraction (upright)")
    ev["behaviour_transfer_p"] = Evidence("behaviour_transfer_p", max(ps) if ps else None, sorted(set(orgs)),
                                          "largest BH-adjusted p of the heading (n >= 3 organisms) and in-vivo "
                                          "displacement (n >= 6 pairs) tests; smaller tests cannot reach 0.05")
    min_px = 0.03 * 50 * 50
    fills = [(o, d["concavity_fill"]) for o, d in struct_all
             if d["concavity_fill"] is not None and d["concavity_px"] >= min_px]
    ev["concavity_fill"] = Evidence("concavity_fill", float(np.mean([f for _, f in fills])) if fills else None,
                                    sorted({o for o, _ in fills}),
                                    f"mean over {len(fills)} pictures with a concavity >= 3 % of the frame")
    ex = [(o, d["contractile_share"]["vivo"] - d["contractile_share"]["silico"]) for o, d in struct_all]
    ev["contractile_excess"] = Evidence("contractile_excess", float(np.mean([e for _, e in ex])) if ex else None,
                                        sorted({o for o, _ in ex}), f"mean over {len(ex)} pictures")
    fr = [(o, d["error_fraction"]) for o, d in struct_all if d["error_fraction"] is not None]
    ev["structural_error_fraction"] = Evidence("structural_error_fraction",
                                               float(np.mean([f for _, f in fr])) if fr else None,
                                               sorted({o for o, _ in fr}), f"mean over {len(fr)} pictures")
    return ev


def _clean(o: Any) -> Any:
    """JSON-safe: NaN/inf -> None, numpy -> python."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items() if not str(k).startswith("_")}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def _report(path: Path, lab, structure_rows: list[dict], stats: dict, constraints: list[dict],
            errors: list[dict], warnings: list[str] = ()) -> None:
    L = ["# Transferability filter report (thesis S9)", "",
         f"Lab folder: `{lab.root}`; organisms read: {len(lab.organisms)}; pictures scored: "
         f"{len(structure_rows)}; tracks: {sum(len(o.tracks) for o in lab.organisms)}.", ""]
    L += ["## Bad files (not used; everything else was scored)", ""]
    if errors:
        L += ["| file | field | problem |", "|---|---|---|"]
        L += [f"| `{e['file']}` | {e['field']} | {e['problem'].replace('|', '/')} |" for e in errors]
    else:
        L.append("None.")
    if warnings:
        L += ["", "## Files not listed in metadata.yaml (not scored)", ""]
        L += [f"- `{w.split(': ', 1)[0]}`" for w in warnings]
    L += ["", "## Structure (S9.1, Fig. S8)", ""]
    if structure_rows:
        errs = [r["structural_error_um"] for r in structure_rows]
        L.append(f"Mean structural error {np.mean(errs):.0f} um over {len(errs)} pictures "
                 f"({100 * np.mean([r['error_fraction'] for r in structure_rows]):.0f} % of the diameter; "
                 f"paper: 323 um, 38 %).")
        edge = [r for r in structure_rows if r["pose_on_edge"]]
        if edge:
            L.append(f"{len(edge)} picture(s) scored best on the edge of the searched perspectives (the true "
                     "one may lie outside; widen `transfer.pose_grid`): "
                     + ", ".join(f"{r['organism']}/{r['image']} ({r['pose_on_edge']})" for r in edge) + ".")
        mism = [r for r in structure_rows if r["best_candidate"] != r["design"]]
        if mism:
            L.append(f"{len(mism)} picture(s) match another candidate design better than the declared one: "
                     + ", ".join(f"{r['organism']}/{r['image']} -> {r['best_candidate']}" for r in mism) + ".")
    L += ["", "## Behaviour (S9.1, Fig. 7.4)", ""]
    for did, st in stats["designs"].items():
        L.append(f"Design `{did}` (organisms: {', '.join(st['organisms'])}):")
        for t in st["tests"]:
            p = "n/a" if t["p"] is None else f"{t['p']:.3g}"
            pb = "n/a" if t["p_bh"] is None else f"{t['p_bh']:.3g}"
            L.append(f"- {t['name']}: `{t['test']}`, n = {t['n']}, p = {p}, BH p = {pb}"
                     + (f" ({t['note']})" if t.get("note") else ""))
        c = st["contact"]
        if c["silico_upright_mean"] is not None:
            L.append(f"- floor contact: silico {100 * c['silico_upright_mean']:.1f} % vs vivo "
                     f"{100 * c['vivo']:.0f} % ({c['vivo_source']})")
        L.append("")
    L += ["## Constraints for the next cycle", ""]
    if constraints:
        L += [f"- `{c['key']}: {c['value']}` ({c['id']}, rule {c['rule']}, "
              f"{evidence_text(c['evidence'], organisms=False)})"
              f"{' VETOED' if not c['enabled'] else (': no change (already in force)' if c.get('already_satisfied') else '')}"
              for c in constraints]
    else:
        L.append("None triggered.")
    write_text_atomic(path, "\n".join(L) + "\n")


# -- command -----------------------------------------------------------------
def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("transfer", help="transferability filter: score lab data, write constraints (S9)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("lab_dir", type=Path, help="lab cycle folder, e.g. lab_data/cycle1")
    p.add_argument("--designs", nargs="+", type=Path, required=True,
                   help="design files and/or folders searched for *.design.json (e.g. results/cycle1)")
    p.add_argument("--out", type=Path, required=True, help="output folder, e.g. results/cycle1/transfer")
    p.add_argument("--config", type=Path, default=None,
                   help="workflow config YAML (its transfer: section, environment, generator:, build_filter:, "
                        "protocol:)")
    p.add_argument("--settings", "--config-json", dest="settings", default=None, metavar="JSON",
                   help="settings document as JSON (the workflow passes one): transfer, environment, "
                        "generator, build_filter, protocol; above --config (docs/settings.md)")
    p.add_argument("--step", choices=("all", "structure", "silico", "gather"), default="all")
    p.add_argument("--organism", default=None, help="with --step structure: the organism folder name")
    p.add_argument("--design-id", default=None, help="with --step silico: the design id")
    p.add_argument("--cycle", type=int, default=None, help="cycle number (default: from LAB_DIR name)")
    p.add_argument("--review", type=Path, default=None,
                   help="a person's decisions on constraints (default LAB_DIR/constraints.review.yaml)")
    p.add_argument("--build-filter", type=Path, default=None,
                   help="the cycle's build_filter.csv: its B1-B3 verdicts are evidence for the next cycle's "
                        "generator constraints (rule F1)")
    p.set_defaults(func=main)


def _load_cfg(args: argparse.Namespace) -> tuple[dict, Settings]:
    """The config as given (``--config`` file, then the ``--settings``
    document over it, section by section) and its resolved, checked
    settings: defaults < --config < --settings (pipeline/settings.py)."""
    cfg: dict = {}
    s = transfer_settings()
    if args.config is not None:
        cfg = load_mapping(args.config)   # missing or malformed: an error naming the file
        s.update(cfg, str(args.config))
    if args.settings:
        try:
            over = json.loads(args.settings)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--settings: invalid JSON: {exc}") from None
        s.update(over, "--settings", layer=2)
        for k, v in over.items():
            if isinstance(v, dict) and isinstance(cfg.get(k), dict):
                cfg[k] = {**cfg[k], **v}
            else:
                cfg[k] = v
    return cfg, s


def main(args: argparse.Namespace) -> int:
    cfg, settings = _load_cfg(args)
    tc = TransferConfig.from_settings(settings)
    designs, derr = find_designs(list(args.designs))
    if args.step != "silico":
        organism_folders(args.lab_dir)   # missing or empty lab folder: error before anything is written
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    cycle = args.cycle
    if cycle is None:
        name = args.lab_dir.name
        cycle = int(name[5:]) if name.startswith("cycle") and name[5:].isdigit() else None
    if args.step == "structure":
        if not args.organism:
            raise ValueError("--step structure needs --organism NAME")
        folder = next((f for f in organism_folders(args.lab_dir) if f.name == args.organism), None)
        if folder is None:
            raise LabFileError(args.lab_dir / args.organism, "folder", "is not an organism folder of "
                                                                       f"{args.lab_dir}")
        score_organism(folder, designs, tc, out)
        return 0
    if args.step == "silico":
        if not args.design_id or args.design_id not in designs:
            raise ValueError(f"--step silico needs --design-id, one of: {', '.join(sorted(designs)) or '(none)'}")
        silico_for(designs[args.design_id], tc, out)
        return 0
    review = args.review or (args.lab_dir / "constraints.review.yaml")
    # step all recomputes everything; earlier per-organism and silico results
    # are replaced file by file (atomically), never deleted up front
    return gather(args.lab_dir, designs, derr, tc, out, cfg, cycle, review, reuse=args.step != "all",
                  build_filter=args.build_filter)
