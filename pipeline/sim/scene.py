"""Scenes: several bodies and free objects in one simulated environment
(thesis S10: object manipulation, transport, expulsion, collective
behaviour; docs/scenes.md).

File format ``xenoloop.scene/1`` (JSON, ``*.scene.json``)::

    {"format": "xenoloop.scene/1",
     "bodies":  [{"id": "bot", "design": "bar.design.json", "offset": [0, 0, 0],
                  "rotation": 90}],
     "objects": [{"id": "pill", "shape": [2, 2, 2], "offset": [5, 0, 0]},
                 {"id": "field", "debris": {"shape": [2, 2, 1], "grid": [15, 15],
                                            "spacing": 3}, "offset": [-20, -20, 0]}]}

A body is a design (a path relative to the scene file, or an inline design
document), placed at an integer voxel ``offset`` after an optional
``rotation`` about z (0, 90, 180 or 270 degrees, counter-clockwise seen from
above). An object is a free block of passive voxels of its own material
(``E``, ``density``, ``friction``), a box (``shape``) or a lattice of equal
particles (``debris``: particle ``shape``, ``grid`` [nx, ny], ``spacing``
the pitch in voxels between neighbouring particles' origins). Each body,
box and debris particle is one *component*: bonded within itself only.
Components of a scene collide with each other (:mod:`pipeline.sim.contacts`).

Thesis S10 gives the object's size (2x2x2 voxels; 2x2x1 debris particles)
and says it is "lightweight" in water (S10.2) but gives no material values,
so an object's ``E``, ``density`` and friction default to the tissue's (the
environment's ``E``, ``density``, ``mu_static``, ``mu_kinetic``).
"""

from __future__ import annotations

import copy
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.design import (FORMAT as DESIGN_FORMAT, PASSIVE, Design, DesignError, design_from_dict,
                             load_design, validate_design_id)
from pipeline.io import InputFileError, read_text, where_text
from pipeline.sim.materials import TISSUE, Material, design_materials  # noqa: F401  (re-exported)

FORMAT = "xenoloop.scene/1"
SCENE_SUFFIX = ".scene.json"
ROTATIONS = (0, 90, 180, 270)
_TOP_KEYS = {"format", "bodies", "objects", "id"}
_BODY_KEYS = {"id", "design", "offset", "rotation"}
_OBJECT_KEYS = {"id", "shape", "debris", "offset", "E", "density", "friction"}
_DEBRIS_KEYS = {"shape", "grid", "spacing"}


class SceneError(ValueError):
    """A scene file or value is malformed; the message names the file and key."""

    def __init__(self, source: str | os.PathLike | None, key: str, problem: str):
        self.source = str(source) if source is not None else "<scene>"
        self.key, self.problem = key, problem
        super().__init__(f"{self.source}: {where_text(key)}: {problem}")




@dataclass
class Component:
    """One bonded piece of a scene: a placed body or one object block."""

    id: str
    kind: str                 # "body" | "object"
    design: Design            # lattice cells (objects: all passive, zero phase)
    offset: tuple[int, int, int]
    material: Material = TISSUE


@dataclass
class Scene:
    id: str
    components: list[Component] = field(default_factory=list)
    source: str | None = None


# ---------------------------------------------------------------- validation
def _int_vec(v: Any, n: int, src, key: str, *, positive: bool = False) -> tuple[int, ...]:
    if (not isinstance(v, list) or len(v) != n
            or not all(isinstance(a, int) and not isinstance(a, bool) for a in v)):
        raise SceneError(src, key, f"must be a list of {n} integers, got {v!r}")
    if positive and any(a < 1 for a in v):
        raise SceneError(src, key, f"entries must be >= 1, got {v!r}")
    return tuple(v)


def _positive(v: Any, src, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise SceneError(src, key, f"must be a positive number, got {v!r}")
    return float(v)


def _friction(v: Any, src, key: str) -> tuple[float | None, float | None]:
    """A number (static = kinetic) or {"static": .., "kinetic": ..}."""
    def num(x, k):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise SceneError(src, k, f"must be a number >= 0, got {x!r}")
        return float(x)
    if isinstance(v, dict):
        _unknown(v, {"static", "kinetic"}, src, key)
        return (num(v["static"], f"{key}.static") if "static" in v else None,
                num(v["kinetic"], f"{key}.kinetic") if "kinetic" in v else None)
    mu = num(v, key)
    return mu, mu


def _unknown(d: dict, known: set[str], src, where: str) -> None:
    from pipeline.io import closest_key
    for k in d:
        if k not in known:
            hint = closest_key(k, known)
            raise SceneError(src, f"{where}.{k}" if where else k,
                             "unknown key" + (f" (did you mean '{hint}'?)" if hint else
                                              f"; known: {', '.join(sorted(known))}"))


def _rotate(d: Design, rotation: int) -> Design:
    """Turn a design about z by ``rotation`` degrees (counter-clockwise from above)."""
    k = rotation // 90
    if not k:
        return d
    body = np.rot90(d.body, k, axes=(0, 1)).copy()
    phase = np.rot90(d.phase, k, axes=(0, 1)).copy()
    out = d.with_body(body, phase)
    if d.fixed:                          # clamped cells move with the body
        cell = np.arange(d.body.size).reshape(d.body.shape)
        where = np.rot90(cell, k, axes=(0, 1))
        out.fixed = [tuple(int(v) for v in np.argwhere(where == cell[c])[0]) for c in d.fixed]
    return out


def _box(cid: str, shape: tuple[int, ...]) -> Design:
    body = np.full(shape, PASSIVE, np.int8)
    return Design(id=cid, body=body, phase=np.zeros(shape))


def _body(entry: Any, k: int, base: Path, src) -> Component:
    key = f"bodies[{k}]"
    if not isinstance(entry, dict):
        raise SceneError(src, key, "must be an object with 'design' and 'offset'")
    _unknown(entry, _BODY_KEYS, src, key)
    if "design" not in entry:
        raise SceneError(src, f"{key}.design", "missing (a design file path or an inline design)")
    spec = entry["design"]
    if isinstance(spec, str):
        path = Path(spec) if os.path.isabs(spec) else base / spec
        try:
            design = load_design(path)
        except DesignError as exc:       # names the design file and its field
            raise SceneError(src, f"{key}.design", str(exc)) from None
    elif isinstance(spec, dict):
        try:
            design = design_from_dict(spec)
        except DesignError as exc:
            raise SceneError(src, f"{key}.design.{exc.field}", exc.problem) from None
    else:
        raise SceneError(src, f"{key}.design", f"must be a path or a {DESIGN_FORMAT} object, got {spec!r}")
    cid = entry.get("id", design.id)
    try:
        validate_design_id(cid)
    except DesignError as exc:
        raise SceneError(src, f"{key}.id", exc.problem) from None
    offset = _int_vec(entry.get("offset", [0, 0, 0]), 3, src, f"{key}.offset")
    rot = entry.get("rotation", 0)
    if isinstance(rot, bool) or rot not in ROTATIONS:
        raise SceneError(src, f"{key}.rotation",
                         f"must be one of {list(ROTATIONS)} (degrees about z), got {rot!r}")
    design = _rotate(design, int(rot))
    design.id = cid
    return Component(cid, "body", design, offset)  # type: ignore[arg-type]


def _objects(entry: Any, k: int, src) -> list[Component]:
    key = f"objects[{k}]"
    if not isinstance(entry, dict):
        raise SceneError(src, key, "must be an object with 'shape' or 'debris', and 'offset'")
    _unknown(entry, _OBJECT_KEYS, src, key)
    if "id" not in entry:
        raise SceneError(src, f"{key}.id", "missing")
    cid = entry["id"]
    try:
        validate_design_id(cid)
    except DesignError as exc:
        raise SceneError(src, f"{key}.id", exc.problem) from None
    E = _positive(entry["E"], src, f"{key}.E") if "E" in entry else None
    rho = _positive(entry["density"], src, f"{key}.density") if "density" in entry else None
    mus, muk = _friction(entry["friction"], src, f"{key}.friction") if "friction" in entry else (None, None)
    mat = Material(E, rho, mus, muk)
    offset = _int_vec(entry.get("offset", [0, 0, 0]), 3, src, f"{key}.offset")
    if ("shape" in entry) == ("debris" in entry):
        raise SceneError(src, key, "give exactly one of 'shape' (a box) or 'debris' (a lattice of particles)")
    if "shape" in entry:
        shape = _int_vec(entry["shape"], 3, src, f"{key}.shape", positive=True)
        return [Component(cid, "object", _box(cid, shape), offset, mat)]  # type: ignore[arg-type]
    deb = entry["debris"]
    dkey = f"{key}.debris"
    if not isinstance(deb, dict):
        raise SceneError(src, dkey, "must be an object with 'shape', 'grid' and 'spacing'")
    _unknown(deb, _DEBRIS_KEYS, src, dkey)
    for need in ("shape", "grid", "spacing"):
        if need not in deb:
            raise SceneError(src, f"{dkey}.{need}", "missing")
    shape = _int_vec(deb["shape"], 3, src, f"{dkey}.shape", positive=True)
    grid = _int_vec(deb["grid"], 2, src, f"{dkey}.grid", positive=True)
    sp = deb["spacing"]
    if isinstance(sp, bool) or not isinstance(sp, int) or sp < max(shape[0], shape[1]):
        raise SceneError(src, f"{dkey}.spacing", f"must be an integer pitch (voxels) >= the particle's "
                                                 f"x and y size {max(shape[0], shape[1])}, got {sp!r}")
    out = []
    for n, (i, j) in enumerate((i, j) for i in range(grid[0]) for j in range(grid[1])):
        pid = f"{cid}/{n}"
        off = (offset[0] + i * sp, offset[1] + j * sp, offset[2])
        out.append(Component(pid, "object", _box(pid, shape), off, mat))
    return out


def scene_from_dict(data: Any, source: str | os.PathLike | None = None,
                    base: str | os.PathLike | None = None) -> Scene:
    """Validate a parsed scene document (design paths relative to ``base``,
    default the source's folder); raises :class:`SceneError` naming the
    source and key. Components may not share a lattice cell.

    Parameters
    ----------
    data : object
        The parsed JSON document (``format: xenoloop.scene/1``).
    source : str or path-like, optional
        Where it was read, named by errors and kept as the scene's source.
    base : str or path-like, optional
        Folder that design paths are relative to.

    Returns
    -------
    Scene
        Its components: bodies, boxes, then the debris particles that fit.
    """
    src = str(source) if source is not None else None
    basep = Path(base) if base is not None else (Path(src).parent if src else Path("."))
    if not isinstance(data, dict):
        raise SceneError(src, "<root>", "must be a JSON object")
    if data.get("format") != FORMAT:
        got = data.get("format")
        raise SceneError(src, "format", f"missing (expected '{FORMAT}')" if got is None else
                         f"unsupported format {got!r} (expected '{FORMAT}')")
    _unknown(data, _TOP_KEYS, src, "")
    bodies, objects = data.get("bodies", []), data.get("objects", [])
    for name, v in (("bodies", bodies), ("objects", objects)):
        if not isinstance(v, list):
            raise SceneError(src, name, "must be a list")
    comps = [_body(b, k, basep, src) for k, b in enumerate(bodies)]
    debris: list[Component] = []
    for k, o in enumerate(objects):
        parts = _objects(o, k, src)
        (debris if "debris" in o else comps).extend(parts)
    _check_overlap(comps, src)
    # a debris field is what lies around the rest: particles that would share
    # a cell with a body, a box or an earlier particle are left out
    taken = _cells_of(comps)
    for c in debris:
        cells = _cells_of([c])
        if not cells & taken:
            comps.append(c)
            taken |= cells
    if not comps:
        raise SceneError(src, "bodies", "the scene has no bodies and no objects")
    seen: dict[str, int] = {}
    for c in comps:
        if c.id in seen:
            raise SceneError(src, "id", f"id {c.id!r} is used twice")
        seen[c.id] = 1
    if "id" in data:                     # names the trajectory file
        try:
            validate_design_id(data["id"])
        except DesignError as exc:
            raise SceneError(src, "id", exc.problem) from None
    sid = data.get("id", Path(src).name.removesuffix(SCENE_SUFFIX) if src else "scene")
    return Scene(id=str(sid), components=comps, source=src)


def _cells_of(comps: list[Component]) -> set[tuple[int, ...]]:
    return {tuple(int(v) for v in cell) for c in comps
            for cell in c.design.voxel_indices() + np.asarray(c.offset)}


def _check_overlap(comps: list[Component], src) -> None:
    owner: dict[tuple[int, int, int], str] = {}
    for c in comps:
        for cell in (tuple(int(v) for v in x) for x in c.design.voxel_indices() + np.asarray(c.offset)):
            if cell in owner:
                raise SceneError(src, "objects" if c.kind == "object" else "bodies",
                                 f"{c.id!r} and {owner[cell]!r} both occupy cell {list(cell)}")
            owner[cell] = c.id  # type: ignore[index]


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a ``*.scene.json`` file (see module docstring).

    Parameters
    ----------
    path : str or path-like
        The ``*.scene.json`` file; design paths in it are relative to its folder.

    Returns
    -------
    Scene
        The validated scene; :class:`SceneError` naming the file and key when
        it cannot be read or is invalid.
    """
    p = Path(path)
    try:
        text = read_text(p)
    except InputFileError as exc:
        raise SceneError(p, exc.where, exc.problem) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(p, "<json>",
                         f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    return scene_from_dict(data, source=p)


def is_scene_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a scene file (``*.scene.json``) rather than a design.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    bool
        Whether the name ends in ``.scene.json``.
    """
    return str(path).endswith(SCENE_SUFFIX)


def scene_of_design(design: Design) -> Scene:
    """A design file as a one-body scene.

    Parameters
    ----------
    design : Design

    Returns
    -------
    Scene
        One body, the design at offset (0, 0, 0), with the design's id and source.
    """
    return Scene(id=design.id, components=[Component(design.id, "body", design, (0, 0, 0))],
                 source=design.source)


# ---------------------------------------------------------------- assembly
def scene_topology(scene: Scene):
    """The scene as one batch topology: one topology 'design' per component
    (bonded within itself only), lattice shifted by its offset, the
    component's material and ``interacting`` set, so that different
    components collide (:mod:`pipeline.sim.contacts`).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Topology
        The batch topology with ``materials``, ``material_of_design`` and
        ``interacting`` (more than one component) set.
    """
    from pipeline.sim.topology import build_topology
    comps = scene.components
    topo = build_topology([c.design for c in comps])
    shift = np.repeat(np.asarray([c.offset for c in comps], np.int64).reshape(-1, 3),
                      np.diff(topo.offsets), axis=0)
    topo.lattice = topo.lattice + shift
    mats: list[Material] = []
    idx = []
    for c in comps:
        if c.material not in mats:
            mats.append(c.material)
        idx.append(mats.index(c.material))
    topo.materials = tuple(mats)
    topo.material_of_design = np.asarray(idx, np.int64)
    topo.interacting = len(comps) > 1
    return topo


def component_designs(scene: Scene) -> list[Design]:
    """Each component as a design carrying the component's id (for the driver).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    list of Design
        Shallow copies of the components' designs in scene order, ids replaced
        by the component ids.
    """
    out = []
    for c in scene.components:
        d = copy.copy(c.design)
        d.id = c.id
        out.append(d)
    return out


# ---------------------------------------------------------------- running
def scene_environment(scene: Scene, env):
    """The environment a scene runs in: ``env`` with its time step lowered to
    dt_frac x the stable step of the softest-to-heaviest ratio among the
    scene's materials (docs/physics.md 2.7: 1/(2 pi sqrt(E L / m))) where that
    is smaller; a scene of tissue-like materials keeps ``env``'s step.

    Parameters
    ----------
    scene : Scene
    env : Environment

    Returns
    -------
    Environment
        ``env`` itself, or a copy with the smaller time step.
    """
    dt = env.time_step
    for m in {c.material for c in scene.components}:
        E, rho, _, _ = m.resolve(env)
        if (E, rho) != (env.E, env.density):
            dt = min(dt, env.with_(E=E, density=rho, dt=None).time_step)
    return env if dt == env.time_step else env.with_(dt=dt)


@dataclass
class ComponentResult:
    """What one body or object of a scene did (``xenoloop simulate`` prints one per line)."""

    id: str
    kind: str
    mass: float                  # kg
    result: "object"             # pipeline.sim.results.SimResult

    def to_dict(self) -> dict:
        r = self.result
        d = {"id": self.id, "kind": self.kind, "mass": self.mass,
             "com_start": list(r.com_start), "com_end": list(r.com_end),
             "displacement": r.displacement, "displacement_xy": list(r.displacement_xy),
             "stable": r.stable, "n_voxels": r.n_voxels, "steps": r.steps, "dt": r.dt,
             "backend": r.backend}
        if r.error:
            d["error"] = r.error
        return d


def simulate_scene(scene: Scene, env=None, *, seconds: float | None = None, settle: float | None = None,
                   record: float | None = None, backend: str | None = None,
                   threads: int | None = None, observer=None) -> list[ComponentResult]:
    """Simulate all components of a scene together (thesis S10), one result
    per component in scene order (bodies, boxes, then debris particles).
    Displacement is planar, from the end of settling, as for designs (S5.2).

    Parameters
    ----------
    scene : Scene
    env : Environment, str, path-like or None
        The environment (:func:`pipeline.sim.environment.load_environment`).
    seconds, settle : float, optional
        Evaluation and settle times overriding the environment's.
    record : float, optional
        Trajectory frames per simulated second; None records none.
    backend : {'auto', 'numba', 'numpy'}, optional
    threads : int, optional
    observer : callable, optional
        ``observer(k, state)`` as in :func:`pipeline.sim.run.run_batch`.

    Returns
    -------
    list of ComponentResult
        One per component: id, kind, mass (kg) and its :class:`SimResult`.
    """
    from pipeline.sim.backend import resolve
    from pipeline.sim.environment import load_environment
    from pipeline.sim.run import run_batch
    env = load_environment(env)
    if seconds is not None:
        env = env.with_(eval_time=float(seconds))
    if settle is not None:
        env = env.with_(settle_time=float(settle))
    env = scene_environment(scene, env)
    choice = resolve(backend, threads)
    topo = scene_topology(scene)
    results = run_batch(component_designs(scene), env, record=record, observer=observer,
                        backend=choice.backend, threads=choice.threads, topo=topo)
    vol = env.voxel_size ** 3
    return [ComponentResult(c.id, c.kind, c.design.n_voxels * vol * c.material.resolve(env)[1], r)
            for c, r in zip(scene.components, results)]


def save_scene_trajectory(path, results: list[ComponentResult]) -> None:
    """One ``.npz`` for the whole scene: ``t`` (T,), ``pos`` (T, N, 3) of
    every voxel (components in scene order, each in body order), ``com``
    (T, C, 3) per component, ``ids`` and ``kinds`` (C,), ``voxel_offsets``
    (C+1,): component c's voxels are ``pos[:, voxel_offsets[c]:voxel_offsets[c+1]]``.

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file, written atomically.
    results : list of ComponentResult
        :func:`simulate_scene`'s results, simulated with ``record``; a
        ValueError otherwise.
    """
    from pipeline.io import atomic_path
    trs = [r.result.trajectory for r in results]
    if any(t is None for t in trs):
        raise ValueError("save_scene_trajectory: the scene was simulated without record=")
    n = [t.pos.shape[1] for t in trs]
    with atomic_path(path, suffix=".npz") as tmp:
        pos = np.concatenate([t.pos for t in trs], axis=1).astype(np.float32)
        np.savez_compressed(tmp, t=trs[0].t, pos=pos,
                            com=np.stack([t.com for t in trs], axis=1),
                            ids=np.array([r.id for r in results]), kinds=np.array([r.kind for r in results]),
                            voxel_offsets=np.concatenate([[0], np.cumsum(n)]).astype(np.int64))
