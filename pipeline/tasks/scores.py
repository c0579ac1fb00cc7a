"""The scores of the four S10 tasks, computed from a simulated scene
(:func:`pipeline.sim.simulate_scene`), and the design rules that go with
them (docs/tasks.md).

- S10.1 manipulation: the planar displacement of the 2x2x2 object
  (:func:`object_displacement`), "altering the goal function to track the
  external object, instead of the design".
- S10.2 transport: the displacement of the carried pill (the same
  function; "maximizing the euclidean distance of a carried object"). The
  4x4x4 pouch must stay empty: :func:`pouch_mask` is the mask the encoding
  applies to the CPPN output ("a mask was placed on the design"), so every
  evolved design satisfies it; :func:`pouch_violation` checks a design.
- S10.3 expulsion: the planar distance the projectile travelled
  (:func:`object_displacement` on ``projectile``, "maximize thrown object
  distance"), plus :func:`surface_to_volume`, the extra objective "that
  maximized surface-area to volume ratio" to select for limbs.
- S10.4 collective behaviour: :func:`aggregation` of the debris field.

Every displacement is planar and measured from the end of settling, as the
design's own is (S5.2). A scene with any unstable component scores 0
(:func:`scene_stable`), as an unstable design does in locomotion.

**The aggregation measure.** The thesis shows aggregation but gives no
number for it: motile designs "spontaneously aggregated the external
objects" (7.2, Fig. 7.3E-F), "in terms of clearing debris, the performance
of the interlocked pair is sometimes more efficient than the sum of its
parts" (Fig. S10), and, as the control, without organisms "the dye did not
self aggregate" (Fig. S11, S10.4). A measure of that must (a) be 0 for a
field nobody touched (the control), (b) grow as particles are gathered into
piles, (c) not reward merely scattering the field. We take the relative
fall in the mean nearest-neighbour distance (planar, between debris
centres) from the end of settling to the end of the run, scaled so that 1
means every particle touches a neighbour side by side::

    aggregation = (m0 - m1) / (m0 - w)

with m0, m1 the mean nearest-neighbour distance before and after and w the
particle's planar width (the closest two particles' centres can be without
stacking: 2 L for the 2x2x1 debris). Untouched debris gives 0 (up to the
settling jitter), scattering gives a negative score, one compact pile gives
1, stacking can give a little more. :func:`largest_pile` (the share of the
particles in the largest cluster of touching particles) is reported beside
it: it tells one big pile from many pairs, which the mean cannot.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pipeline.tasks import TASKS
from pipeline.tasks.scenes import OBJECT_SHAPE, POUCH, pouch_cells
#: id of the scored object in each task's scene (pipeline/tasks/scenes.py)
OBJECT_ID = {"manipulation": "object", "transport": "object", "expulsion": "projectile"}
#: id of the debris field of the collective scene (its particles are ``debris/n``)
DEBRIS_ID = "debris"
#: what each scored task's score measures (metres, planar, S5.2), for tables and figure axes
SCORE_LABEL = {"locomotion": "displacement", "manipulation": "object displacement",
               "transport": "pill displacement", "expulsion": "projectile displacement"}


def _by_id(results: Sequence, cid: str):
    for r in results:
        if r.id == cid:
            return r
    raise KeyError(f"scene result has no component {cid!r}; it has {[r.id for r in results][:8]}")


def scene_stable(results: Sequence) -> bool:
    """True when every component ran stably and ended at finite positions."""
    return all(bool(r.result.stable) and np.all(np.isfinite(r.result.com_end)) for r in results)


def object_displacement(results: Sequence, object_id: str = "object") -> float:
    """Planar distance (m) the object's centre of mass moved between the end
    of settling and the end of the run (S10.1-S10.3); 0 when the scene was
    unstable."""
    obj = _by_id(results, object_id)
    if not scene_stable(results):
        return 0.0
    d = float(obj.result.displacement)
    return d if np.isfinite(d) else 0.0


def task_score(task: str, results: Sequence, voxel_size: float | None = None) -> float:
    """The performance of one scene for ``task`` (manipulation, transport,
    expulsion, aggregation; the last needs the environment's ``voxel_size``);
    0 for an unstable scene."""
    if task in OBJECT_ID:
        return object_displacement(results, OBJECT_ID[task])
    if task == "aggregation":
        if voxel_size is None:
            raise ValueError("task_score: aggregation needs the environment's voxel_size")
        return aggregation_of_results(results, voxel_size)["aggregation"] if scene_stable(results) else 0.0
    raise ValueError(f"task_score: task must be one of {list(OBJECT_ID) + ['aggregation']}, got {task!r}")


# ---------------------------------------------------------------- transport
def pouch_mask(shape: Sequence[int]) -> np.ndarray:
    """S10.2: boolean (X, Y, Z) mask of the cells that must stay empty (the
    4x4x4 pouch of :func:`pipeline.tasks.scenes.pouch_cells`)."""
    mask = np.zeros(tuple(int(s) for s in shape), bool)
    mask[pouch_cells(shape)] = True
    return mask


def pouch_violation(body: np.ndarray) -> str | None:
    """None when the design leaves its pouch empty, else why not."""
    n = int(np.count_nonzero(np.asarray(body)[pouch_mask(np.shape(body))]))
    return None if n == 0 else f"{n} cell(s) of the {POUCH}x{POUCH}x{POUCH} pouch are filled (S10.2: it must stay empty)"


# ---------------------------------------------------------------- expulsion
def surface_to_volume(body: np.ndarray) -> float:
    """S10.3's extra objective: exposed voxel faces per voxel (1/L; a single
    voxel has 6, a solid n^3 cube 6/n). Faces on the workspace's border
    count as exposed."""
    filled = np.asarray(body) > 0
    n = int(filled.sum())
    if n == 0:
        return 0.0
    faces = 6 * n
    for ax in range(3):
        a = np.swapaxes(filled, 0, ax)
        faces -= 2 * int(np.count_nonzero(a[1:] & a[:-1]))   # each shared face hides two
    return faces / n


# ---------------------------------------------------------------- aggregation
def _nearest(xy: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def largest_pile(xy: np.ndarray, touch: float) -> float:
    """Share of the particles in the largest cluster whose members are
    chained by planar centre distances below ``touch``."""
    n = len(xy)
    if n == 0:
        return 0.0
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1) < touch
    seen = np.zeros(n, bool)
    best = 0
    for s in range(n):
        if seen[s]:
            continue
        stack, size = [s], 0
        seen[s] = True
        while stack:
            i = stack.pop()
            size += 1
            for j in np.flatnonzero(d[i] & ~seen):
                seen[j] = True
                stack.append(int(j))
        best = max(best, size)
    return best / n


def aggregation(start_xy: np.ndarray, end_xy: np.ndarray, width: float, pitch: float | None = None) -> dict:
    """The aggregation measure of a debris field (module docstring):
    ``aggregation`` = (m0 - m1) / (m0 - width) from the mean planar
    nearest-neighbour distances m0 (start) and m1 (end), and
    ``largest_pile_start`` / ``largest_pile_end``, the share of particles in
    the largest cluster of touching particles (centres closer than halfway
    between ``width`` and the lattice ``pitch``, default 1.5 ``width``)."""
    a, b = np.asarray(start_xy, float), np.asarray(end_xy, float)
    if a.shape != b.shape or a.ndim != 2 or len(a) < 2:
        raise ValueError(f"aggregation: need the same >= 2 particles before and after, got {a.shape} and {b.shape}")
    m0, m1 = float(_nearest(a).mean()), float(_nearest(b).mean())
    if m0 <= width:
        raise ValueError(f"aggregation: the particles start packed (mean nearest distance {m0:.3g} <= width {width:.3g})")
    touch = 0.5 * (width + (pitch if pitch is not None else 2.0 * width))
    return {"aggregation": (m0 - m1) / (m0 - width), "mean_nn_start": m0, "mean_nn_end": m1,
            "largest_pile_start": largest_pile(a, touch), "largest_pile_end": largest_pile(b, touch),
            "particles": len(a)}


def aggregation_of_results(results: Sequence, voxel_size: float, field_id: str = DEBRIS_ID,
                           particle_width: int | None = None, pitch: int | None = None) -> dict:
    """:func:`aggregation` of the debris particles (``{field_id}/n``) of a
    simulated collective scene. Lengths are in metres; the particle width
    and the lattice pitch default to those of the S10.4 scene
    (:data:`pipeline.tasks.scenes.DEBRIS`), in voxels of ``voxel_size`` (m,
    the environment's voxel length)."""
    from pipeline.tasks.scenes import DEBRIS
    parts = [r for r in results if r.kind == "object" and r.id.startswith(field_id + "/")]
    if len(parts) < 2:
        raise ValueError(f"aggregation: the scene has fewer than 2 particles of {field_id!r}")
    w = (particle_width if particle_width is not None else DEBRIS["shape"][0]) * voxel_size
    p = (pitch if pitch is not None else DEBRIS["spacing"]) * voxel_size
    start = np.array([r.result.com_start[:2] for r in parts])
    end = np.array([r.result.com_end[:2] for r in parts])
    return aggregation(start, end, w, p)


__all__ = ["TASKS", "OBJECT_ID", "OBJECT_SHAPE", "scene_stable", "object_displacement", "task_score",
           "pouch_mask", "pouch_violation", "surface_to_volume", "largest_pile", "aggregation",
           "aggregation_of_results"]
