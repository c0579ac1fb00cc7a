"""Checkpoints of an evolutionary run (docs/architecture.md: long runs checkpoint and
resume).

One JSON file, ``checkpoint/checkpoint.json``, replaced atomically every k
generations: the AFPO state (population with genomes, ages, scores; ids;
champion; evaluation count), the history rows so far, the run's seed and
config fingerprint, and the random state the next generation starts from.
Every generation's randomness derives from (seed, generation) only
(``afpo.generation_rng``), so resuming redraws exactly what the
uninterrupted run drew; the stored ``rng`` block records it.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import Any, Callable

from pipeline.errors import reraised_as
from pipeline.evolve.afpo import Individual, State, generation_rng
from pipeline.evolve.config import ConfigError
from pipeline.io import load_json, write_json_atomic

FORMAT = "xenoloop.checkpoint/1"
FILENAME = "checkpoint.json"


def _ind_to_dict(ind: Individual, genotype_to_dict: Callable[[Any], dict]) -> dict:
    d = {f.name: getattr(ind, f.name) for f in fields(Individual) if f.name != "genotype"}
    d["genotype"] = genotype_to_dict(ind.genotype)
    return d


def _ind_from_dict(d: dict, genotype_from_dict: Callable[[dict], Any]) -> Individual:
    # fields added later (build_failures) take their default in older checkpoints
    kw = {f.name: d[f.name] for f in fields(Individual) if f.name != "genotype" and f.name in d}
    return Individual(genotype=genotype_from_dict(d["genotype"]), **kw)


def save(directory: str | Path, state: State, history: list[dict], seed: int, fingerprint: dict,
         genotype_to_dict: Callable[[Any], dict]) -> Path:
    """Write a run's checkpoint (``xenoloop.checkpoint/1``) atomically.

    The next generation's random state is stored with it, so a resumed run
    draws exactly what an uninterrupted one would.

    Parameters
    ----------
    directory : str or Path
        The run's checkpoint folder.
    state : State
        AFPO state after the last completed generation.
    history : list of dict
        ``history.csv`` rows so far.
    seed : int
        The run's seed.
    fingerprint : dict
        The settings that must match for a resume (checked by :func:`load`).
    genotype_to_dict : callable
        Serialises one genotype to JSON-ready data.

    Returns
    -------
    Path
        The checkpoint file written.
    """
    nxt = generation_rng(seed, state.generation + 1)
    doc = {
        "format": FORMAT,
        "seed": int(seed),
        "config": fingerprint,
        "generation": state.generation,
        "next_id": state.next_id,
        "evaluations": state.evaluations,
        "population": [_ind_to_dict(i, genotype_to_dict) for i in state.population],
        "best": None if state.best is None else _ind_to_dict(state.best, genotype_to_dict),
        "history": history,
        "rng": {"entropy": int(seed), "spawn_key": [state.generation + 1],
                "bit_generator": nxt.bit_generator.state},
    }
    return write_json_atomic(Path(directory) / FILENAME, doc)


def read_checked(path: Path, fmt: str, seed: int, fingerprint: dict) -> dict:
    """A run's checkpoint document, refused (:class:`ConfigError` naming the
    key) when unreadable, of another format, another seed or another
    configuration: resuming it would mix two runs. Shared by the AFPO and
    PGPE runs.

    Parameters
    ----------
    path : Path
        The checkpoint file.
    fmt : str
        The expected ``format`` (AFPO's or PGPE's).
    seed : int
        This run's seed.
    fingerprint : dict
        This run's configuration as the checkpoint records it (``config``).

    Returns
    -------
    dict
        The checkpoint document.
    """
    with reraised_as(ConfigError):
        doc = load_json(path)
    if not isinstance(doc, dict):
        raise ConfigError(path, "<root>", "not a checkpoint (must be a JSON object)")
    if doc.get("format") != fmt:
        raise ConfigError(path, "format", f"expected {fmt!r}")
    if doc.get("seed") != seed:
        raise ConfigError(path, "seed", f"checkpoint is of seed {doc.get('seed')}, this run is seed {seed}; "
                                        "use another --out")
    old = doc.get("config", {})
    for k in sorted(set(old) | set(fingerprint)):
        if json.dumps(old.get(k)) != json.dumps(fingerprint.get(k)):
            raise ConfigError(path, f"config.{k}", f"checkpoint was made with {old.get(k)!r}, this run has "
                                                   f"{fingerprint.get(k)!r}; use another --out")
    return doc


def load(directory: str | Path, seed: int, fingerprint: dict,
         genotype_from_dict: Callable[[dict], Any]) -> tuple[State, list[dict]] | None:
    """The saved state, or None when there is no checkpoint. A checkpoint of
    another seed or configuration raises :class:`ConfigError` naming the
    differing key (resuming it would mix two runs).

    Parameters
    ----------
    directory : str or Path
        The run's checkpoint folder.
    seed : int
        Expected seed.
    fingerprint : dict
        Expected configuration fingerprint.
    genotype_from_dict : callable
        Rebuilds one genotype from its JSON data.

    Returns
    -------
    (State, list of dict) or None
        The state and the history rows so far, or None.

    Raises
    ------
    ConfigError
        A checkpoint of another format, seed or configuration.
    """
    path = Path(directory) / FILENAME
    if not path.exists():
        return None
    doc = read_checked(path, FORMAT, seed, fingerprint)
    pop = tuple(_ind_from_dict(d, genotype_from_dict) for d in doc["population"])
    best = None if doc["best"] is None else _ind_from_dict(doc["best"], genotype_from_dict)
    state = State(generation=doc["generation"], population=pop, next_id=doc["next_id"],
                  evaluations=doc["evaluations"], best=best)
    return state, list(doc["history"])


__all__ = ["save", "load", "read_checked", "FORMAT", "FILENAME"]
