"""Which build method the protocol follows and why (thesis S8.2: stacked
tissue layers by default, dissociated cells when a constraint fed back by the
previous cycle's transfer stage asks for precise tissue placement), from the
protocol stage's resolved settings; the front page prints the reason."""

from __future__ import annotations

from pipeline.feedback.constraints import evidence_text
from pipeline.protocol.plan import MethodChoice
from pipeline.settings import Settings


def method_choice(s: Settings) -> MethodChoice:
    """The build method and why, for the front page."""
    method, source = s.values["build_method"], s.sources["build_method"]
    rec = next((r for r in s.constraints if r["applied"] and r["key"] == "protocol.build_method"), None)
    if rec is not None:
        return MethodChoice(method, "constraint", constraint_id=rec["id"], rule=rec.get("rule") or "",
                            rationale=str(rec.get("rationale") or ""), evidence=evidence_text(rec.get("evidence")),
                            file=s.constraints_file or "")
    overridden = [r for r in s.constraints if r["key"] == "protocol.build_method" and not r["applied"]]
    note = "; ".join(f"constraint {r['id']} (protocol.build_method = {r['value']}) {r['status']}" for r in overridden)
    if source == "default":
        return MethodChoice(method, "default", note=note)
    if source.startswith("command line"):
        return MethodChoice(method, "command line", detail="--build-method", note=note)
    return MethodChoice(method, "config", detail=source, note=note)
