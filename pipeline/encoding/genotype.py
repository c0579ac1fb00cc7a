"""A whole genotype: body CPPN plus phase offsets, and the encoding that
creates, mutates and expresses it for the generator (thesis S4.1, S5.1, S6).

:class:`CPPNEncoding` is what AFPO (``pipeline.evolve.afpo``) talks to; the
algorithm check uses :class:`DirectEncoding` (one gene per cell, S5.4)
through the same three calls ``random``, ``mutate`` and ``express``.

Serialised genotypes (``xenoloop.genome/1``) live in the design file's extra
field ``genome``::

    {"format": "xenoloop.genome/1", "encoding": "cppn", "lattice": [8, 8, 7],
     "phase_mode": "random" | "cppn", "phase_range": [-1.5708, 1.5708],
     "body": {xenoloop.cppn/1}, "phase_genome": {xenoloop.cppn/1} | null,
     "phase": [[[...]]] | null}

In ``random`` mode the per-cell offsets are stored in ``phase`` (identical to
the design's ``phase`` field); re-expression and upscaling need nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.build_rules import MIN_CONTRACTILE, MIN_FILL, BuildFilterConfig, validity_problem
from pipeline.design import CONTRACTILE, EMPTY, Design, make_design
from pipeline.encoding import cppn
from pipeline.encoding.cppn import Genome, GenomeError
from pipeline.encoding.phases import (PHASE_HIGH, PHASE_LOW, PHASE_MODES, PHASE_OUTPUTS,
                                      phases_from_cppn, random_phases, upscale_phases)
from pipeline.lattice import largest_component

GENOME_FORMAT = "xenoloop.genome/1"


@dataclass(frozen=True)
class Validity:
    """Which designs are simulated at all (SPEC: published-code validity),
    optionally with the build filter's conditionals as build constraints.

    ``min_fill``: share of the lattice's cells that the design (largest
    component) must fill (0.5 pass 2, 0.25 pass 1); ``min_contractile``:
    at least this many contractile voxels; ``build``: build filter
    conditionals (S7.2: any of ``"B1"``, ``"B2"``, ``"B3"``) the design must
    pass, judged by the build filter's own rules
    (:func:`pipeline.build_rules.validity_problem`) under
    ``build_rules`` (its thresholds). ``build=()`` is the thesis's
    unconstrained search."""

    min_fill: float = MIN_FILL
    min_contractile: int = MIN_CONTRACTILE
    build: tuple[str, ...] = ()
    build_rules: BuildFilterConfig = field(default_factory=BuildFilterConfig)

    def check(self, body: np.ndarray) -> str | None:
        """None if valid, else the reason (S4.1; :mod:`pipeline.build_rules`)."""
        return validity_problem(body, self.min_fill, self.min_contractile, self.build, self.build_rules)


@dataclass
class Genotype:
    """Body CPPN + phase offsets (random per cell, or a phase CPPN)."""

    body: Any                         # cppn.Genome, or int8 cells for the direct encoding
    phase: np.ndarray | None = None   # random mode: (X, Y, Z) radians
    phase_genome: Genome | None = None

    def copy(self) -> "Genotype":
        b = self.body.copy()
        return Genotype(b, None if self.phase is None else self.phase,  # offsets are shared, never mutated
                        None if self.phase_genome is None else self.phase_genome.copy())


@dataclass(frozen=True)
class Phenotype:
    """What the simulator sees: body and phases on the lattice."""

    body: np.ndarray
    phase: np.ndarray

    def key(self) -> bytes:
        """Identity for neutrality tests: body, plus phases where it matters
        (contractile cells)."""
        ph = np.where(self.body == CONTRACTILE, self.phase, 0.0)
        return self.body.tobytes() + ph.tobytes()


@dataclass
class CPPNEncoding:
    """The generator's encoding (S4.1) with its phase mode (S6).

    Parameters mirror ``generator:`` config keys (see
    ``pipeline.evolve.config``)."""

    lattice: tuple[int, int, int] = (8, 8, 7)
    phase_mode: str = "random"
    phase_range: tuple[float, float] = (PHASE_LOW, PHASE_HIGH)
    style: str = "thesis"
    max_tries: int = cppn.MAX_NEUTRAL_TRIES
    mutation_mode: str = "accumulate"
    retry_invalid: bool = True
    max_random_tries: int = 1000
    validity: Validity = field(default_factory=Validity)
    name: str = "cppn"
    #: cells the design must leave empty whatever the CPPN says (thesis S10.2: "a mask was placed on
    #: the design", the transport task's pouch); cleared before the largest component is taken
    empty_cells: tuple[tuple[int, int, int], ...] = ()

    def __post_init__(self) -> None:
        if self.phase_mode not in PHASE_MODES:
            raise ValueError(f"phase_mode must be one of {PHASE_MODES}, got {self.phase_mode!r}")
        self.lattice = tuple(int(s) for s in self.lattice)  # type: ignore[assignment]

    # -- expression ----------------------------------------------------------
    def express(self, g: Genotype, upscale: int = 1) -> Phenotype:
        if self.empty_cells:
            body = cppn.express_body(g.body, self.lattice, upscale, keep_largest=False)
            mask = np.zeros(self.lattice, bool)
            mask[tuple(np.asarray(self.empty_cells).T)] = True
            if upscale != 1:     # a coarse cell is a k^3 block of fine cells
                mask = mask.repeat(upscale, 0).repeat(upscale, 1).repeat(upscale, 2)
            body[mask] = EMPTY
            if body.any():
                body[~largest_component(body > 0)] = EMPTY
        else:
            body = cppn.express_body(g.body, self.lattice, upscale)
        if self.phase_mode == "random":
            phase = g.phase if upscale == 1 else upscale_phases(g.phase, upscale)
        else:
            lo, hi = self.phase_range
            phase = phases_from_cppn(g.phase_genome, self.lattice, upscale, lo, hi)
        return Phenotype(body, np.asarray(phase, float))

    def invalid_reason(self, ph: Phenotype) -> str | None:
        return self.validity.check(ph.body)

    # -- variation -----------------------------------------------------------
    def random(self, rng: np.random.Generator) -> Genotype:
        """A new random individual (S4.1 initialisation). It is redrawn up to
        ``max_random_tries`` times until valid (as the published code does),
        else the last draw is returned (and scored invalid)."""
        g = None
        for _ in range(max(1, self.max_random_tries)):
            body = cppn.random_genome(rng, cppn.BODY_OUTPUTS, self.style)
            if self.phase_mode == "random":
                lo, hi = self.phase_range
                g = Genotype(body, random_phases(self.lattice, rng, lo, hi), None)
            else:
                g = Genotype(body, None, cppn.random_genome(rng, PHASE_OUTPUTS, self.style))
            if self.invalid_reason(self.express(g)) is None:
                return g
        return g  # type: ignore[return-value]

    def mutate(self, g: Genotype, rng: np.random.Generator) -> Genotype:
        """S4.1 mutation with neutral retries. In ``cppn`` phase mode each of
        the two networks is chosen with probability 1/2 (one at random if
        neither was), as the published code chooses networks."""
        nets = ["body"] if self.phase_mode == "random" else ["body", "phase_genome"]
        if len(nets) > 1:
            pick = rng.random(len(nets)) < 1.0 / len(nets)
            if not pick.any():
                pick[int(rng.integers(len(nets)))] = True
            nets = [n for n, p in zip(nets, pick) if p]
        # as g.copy(), but a network about to be replaced by its mutated copy is not copied first
        child = Genotype(g.body if "body" in nets else g.body.copy(), g.phase,
                         g.phase_genome if "phase_genome" in nets or g.phase_genome is None
                         else g.phase_genome.copy())
        for net in nets:
            seen: dict[tuple[bytes, bytes], tuple[bytes, bool]] = {}   # most tries are neutral

            def phen(genome: Genome, _net: str = net, _seen: dict = seen) -> tuple[bytes, bool]:
                # (phenotype bytes, valid?): equal keys imply equal validity
                trial = Genotype(genome if _net == "body" else child.body, child.phase,
                                 genome if _net == "phase_genome" else child.phase_genome)
                ph = self.express(trial)
                # random phases: the child's own array, the same on every try
                cells = (ph.body.tobytes(), b"" if ph.phase is child.phase else ph.phase.tobytes())
                out = _seen.get(cells)
                if out is None:
                    out = _seen[cells] = (ph.key(), self.invalid_reason(ph) is None)
                return out

            new, _ = cppn.mutate(getattr(child, net), rng, phenotype=phen,
                                 accept=(lambda k: k[1]) if self.retry_invalid else None,
                                 max_tries=self.max_tries, mode=self.mutation_mode)
            setattr(child, net, new)
        return child

    # -- serialisation -------------------------------------------------------
    def to_dict(self, g: Genotype) -> dict[str, Any]:
        d = {
            "format": GENOME_FORMAT, "encoding": "cppn", "lattice": list(self.lattice),
            "phase_mode": self.phase_mode, "phase_range": [float(v) for v in self.phase_range],
            "body": g.body.to_dict(),
            "phase_genome": None if g.phase_genome is None else g.phase_genome.to_dict(),
            "phase": None if g.phase is None else np.asarray(g.phase, float).tolist(),
        }
        if self.empty_cells:     # only masked genomes carry the key (older genomes read unchanged)
            d["empty_cells"] = [list(c) for c in self.empty_cells]
        return d


def genotype_from_dict(data: Any, source: str | None = None) -> tuple[CPPNEncoding, Genotype]:
    """Rebuild encoding settings and genotype from a design's ``genome`` field."""
    if not isinstance(data, dict) or data.get("format") != GENOME_FORMAT:
        raise GenomeError(source, "genome.format", f"expected {GENOME_FORMAT!r}")
    if data.get("encoding") != "cppn":
        raise GenomeError(source, "genome.encoding", f"expected 'cppn', got {data.get('encoding')!r}")
    try:
        lattice = tuple(int(v) for v in data["lattice"])
        assert len(lattice) == 3 and min(lattice) >= 1
    except (KeyError, TypeError, ValueError, AssertionError):
        raise GenomeError(source, "genome.lattice", "must be three positive integers") from None
    mode = data.get("phase_mode")
    if mode not in PHASE_MODES:
        raise GenomeError(source, "genome.phase_mode", f"must be one of {PHASE_MODES}, got {mode!r}")
    pr = data.get("phase_range", [PHASE_LOW, PHASE_HIGH])
    body = Genome.from_dict(data.get("body"), source=f"{source or '<genome>'}: genome.body")
    try:
        empty = tuple(tuple(int(v) for v in c) for c in data.get("empty_cells", []))
        assert all(len(c) == 3 and all(0 <= v < n for v, n in zip(c, lattice)) for c in empty)
    except (TypeError, ValueError, AssertionError):
        raise GenomeError(source, "genome.empty_cells", "must be a list of [x, y, z] cells inside the lattice") from None
    enc = CPPNEncoding(lattice=lattice, phase_mode=mode, phase_range=(float(pr[0]), float(pr[1])),
                       style=body.style, empty_cells=empty)
    if mode == "random":
        ph = data.get("phase")
        try:
            phase = np.array(ph, dtype=float)
        except (TypeError, ValueError):
            raise GenomeError(source, "genome.phase", "must be a nested list of numbers") from None
        if phase.shape != lattice:
            raise GenomeError(source, "genome.phase", f"shape {phase.shape} != lattice {lattice}")
        return enc, Genotype(body, phase, None)
    pg = Genome.from_dict(data.get("phase_genome"), source=f"{source or '<genome>'}: genome.phase_genome")
    return enc, Genotype(body, None, pg)


def design_from_genotype(enc: CPPNEncoding, g: Genotype, id: str, provenance: dict | None = None,
                         upscale: int = 1) -> Design:
    """The design a genotype expresses, with the genome in ``extra``."""
    ph = enc.express(g, upscale)
    d = make_design(ph.body, ph.phase, id=id, provenance=provenance or {})
    d.extra["genome"] = enc.to_dict(g)
    if upscale != 1:
        d.extra["upscale"] = int(upscale)
    return d


def upscale_design(design: Design, k: int, id: str | None = None) -> Design:
    """Re-express a design's genome on a k-times finer lattice (Fig. S18)."""
    if "genome" not in design.extra:
        raise GenomeError(design.source, "genome", "design has no genome to upscale")
    enc, g = genotype_from_dict(design.extra["genome"], design.source)
    out = design_from_genotype(enc, g, id or f"{design.id}-x{k}", dict(design.provenance), upscale=k)
    return out


# ---------------------------------------------------------------------------
# direct encoding (algorithm check, S5.4)
# ---------------------------------------------------------------------------
@dataclass
class DirectEncoding:
    """One gene per cell, values {0, 1, 2}; fixed per-cell phases (S5.4).

    Mutation: every cell is redrawn from {0, 1, 2} with probability
    1/n_cells (the published DirectEncoding); rounds repeat until the design
    (largest component) changes and is valid, up to ``max_tries``."""

    phase: np.ndarray
    validity: Validity = field(default_factory=lambda: Validity(min_fill=0.0, min_contractile=1))
    max_tries: int = cppn.MAX_NEUTRAL_TRIES
    max_random_tries: int = 1000
    name: str = "direct"

    @property
    def lattice(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.phase.shape)  # type: ignore[return-value]

    def express(self, g: Genotype, upscale: int = 1) -> Phenotype:
        cells = np.asarray(g.body, np.int8)
        body = cells.copy()
        if (cells > 0).any():
            body[~largest_component(cells > 0)] = EMPTY
        return Phenotype(body, self.phase)

    def invalid_reason(self, ph: Phenotype) -> str | None:
        return self.validity.check(ph.body)

    def random(self, rng: np.random.Generator) -> Genotype:
        g = None
        for _ in range(max(1, self.max_random_tries)):
            g = Genotype(rng.integers(0, 3, size=self.lattice).astype(np.int8))
            if self.invalid_reason(self.express(g)) is None:
                return g
        return g  # type: ignore[return-value]

    def mutate(self, g: Genotype, rng: np.random.Generator) -> Genotype:
        parent = self.express(g).key()
        n = int(np.prod(self.lattice))
        cells = np.asarray(g.body, np.int8)
        for _ in range(self.max_tries):
            sel = rng.random(self.lattice) < 1.0 / n
            change = rng.integers(0, 3, size=self.lattice).astype(np.int8)
            trial = np.where(sel, change, cells).astype(np.int8)
            ph = self.express(Genotype(trial))
            if ph.key() != parent and self.invalid_reason(ph) is None:
                return Genotype(trial)
        return Genotype(cells.copy())

    def to_dict(self, g: Genotype) -> dict[str, Any]:
        return {"format": GENOME_FORMAT, "encoding": "direct", "cells": np.asarray(g.body).tolist()}


def body_key(body: np.ndarray) -> bytes:
    return np.asarray(body, np.int8).tobytes()


__all__ = ["CPPNEncoding", "DirectEncoding", "Genotype", "Phenotype", "Validity", "GENOME_FORMAT",
           "genotype_from_dict", "design_from_genotype", "upscale_design", "body_key"]
