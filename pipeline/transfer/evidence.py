"""The evidence the transferability filter gives the feedback rules
(thesis S9.1 -> S6, Fig. 7.1): contact gap, behaviour transfer, concavity
fill, contractile excess and structural error, each with the organisms it
comes from (:mod:`pipeline.feedback.constraints` turns it into constraints)."""

from __future__ import annotations

import numpy as np

from pipeline.feedback.constraints import Evidence


def transfer_evidence(stats: dict, struct_all: list[tuple[str, dict]]) -> dict[str, Evidence]:
    """Evidence by name from ``stats.json``'s per-design statistics and
    every scored picture's declared-design score ``(organism, score)``."""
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

