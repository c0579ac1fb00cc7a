"""The upscaling filter (thesis S11): which designs to upscale (those that
pass B1-B3 in the build filter's table, best robustness rank first) and
whether the coarse resolution ranks them as the finer ones do (``ranks.csv``,
``ranks.md``, ``ranks.json``: displacement and rank per design and K,
Spearman's rho against K = 1)."""

from __future__ import annotations

import logging
from pathlib import Path

from pipeline.io import load_csv_rows, write_csv_atomic, write_json_atomic, write_text_atomic
from pipeline.upscale import rank_preservation

log = logging.getLogger("xenoloop.upscale")


def passing_in_rank_order(files: list[Path], table: Path, top: int | None) -> list[Path]:
    """The designs that pass B1-B3 in ``table``, best robustness rank first."""
    rows = load_csv_rows(table)
    by_id = {f.name[: -len(".design.json")]: f for f in files}
    ranked = []
    for i, r in enumerate(rows):
        for key in ("id", "rank", "B1", "B2", "B3"):
            if key not in r:
                raise ValueError(f"{table}: row {i + 2}: no column '{key}'")
        if all(r[c] == "pass" for c in ("B1", "B2", "B3")) and r["id"] in by_id:
            ranked.append((int(r["rank"]), by_id[r["id"]]))
    chosen = [f for _, f in sorted(ranked, key=lambda t: t[0])]
    return chosen[:top] if top is not None else chosen


def write_ranks(out: Path, displacement: dict[str, dict[int, float]]) -> dict[int, float | None]:
    """ranks.csv / ranks.md: displacement and rank per design and K, and
    Spearman's rho per K against K = 1 (S11)."""
    ks = sorted({k for row in displacement.values() for k in row})
    ranks: dict[int, dict[str, int]] = {}
    for k in ks:
        order = sorted((d for d in displacement if k in displacement[d]), key=lambda d: -displacement[d][k])
        ranks[k] = {d: i + 1 for i, d in enumerate(order)}
    rho = rank_preservation(displacement)
    cols = ["id"] + [f"displacement_x{k}_m" for k in ks] + [f"rank_x{k}" for k in ks]
    rows = [{"id": d, **{f"displacement_x{k}_m": round(displacement[d][k], 6) if k in displacement[d] else ""
                         for k in ks},
             **{f"rank_x{k}": ranks[k].get(d, "") for k in ks}} for d in displacement]
    out.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(out / "ranks.csv", cols, rows)
    lines = ["| design | " + " | ".join(f"K = {k} (m, rank)" for k in ks) + " |",
             "|---|" + "---|" * len(ks)]
    for r in rows:
        lines.append(f"| {r['id']} | " + " | ".join(
            f"{r[f'displacement_x{k}_m']} ({r[f'rank_x{k}']})" if r[f"rank_x{k}"] != "" else "unstable"
            for k in ks) + " |")
    lines.append("")
    for k, v in rho.items():
        lines.append(f"Spearman's rho, K = 1 vs K = {k}: " + (f"{v:+.3f}" if v is not None else
                     "n/a (fewer than three designs, or ties)") + f" over {len(displacement)} designs.")
    write_text_atomic(out / "ranks.md", "\n".join(lines) + "\n")
    write_json_atomic(out / "ranks.json", {"spearman": {str(k): v for k, v in rho.items()},
                                           "designs": displacement}, indent=1)
    for k, v in rho.items():
        log.info("rank preservation K = 1 vs %d: rho = %s over %d designs", k,
                 "n/a" if v is None else f"{v:+.3f}", len(displacement))
    return rho
