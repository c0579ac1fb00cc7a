"""Scene documents (``xenoloop.scene/1``, docs/scenes.md) for the four S10
tasks, built from designs. Each function returns the document (a dict that
``json.dump`` writes as a ``*.scene.json``); :func:`pipeline.sim.scene.scene_from_dict`
turns it into a scene. Designs are written inline.

- S10.1 manipulation: one 2x2x2 object beside the design.
- S10.2 transport: the 2x2x2 object inside a 4x4x4 pouch at the centre of
  the design's workspace (thesis: a 10x10x9 workspace); the design must
  leave the pouch empty (:func:`pouch_cells` is that mask).
- S10.3 expulsion: the 2x2x2 projectile one voxel length above the
  workspace, centred over it.
- S10.4 collective behaviour: several designs amid a 15x15 lattice of
  2x2x1 debris particles.
"""

from __future__ import annotations

import math
from typing import Sequence

from pipeline.design import Design
from pipeline.sim.scene import FORMAT

#: thesis S10.1-S10.3: the object is a 2x2x2 voxel block
OBJECT_SHAPE = (2, 2, 2)
#: thesis S10.2: the object rides in a 4x4x4 voxel pouch
POUCH = 4
#: thesis S10.4: a 15x15 lattice of 2x2x1 particles; the pitch of 3 voxels is ours (not in the text)
DEBRIS = {"shape": [2, 2, 1], "grid": [15, 15], "spacing": 3}
_SIDES = {"+x": (1, 0), "-x": (-1, 0), "+y": (0, 1), "-y": (0, -1)}


def _body(d: Design, offset=(0, 0, 0)) -> dict:
    return {"id": d.id, "design": d.to_dict(), "offset": [int(v) for v in offset]}


def _doc(sid: str, bodies: list[dict], objects: list[dict]) -> dict:
    return {"format": FORMAT, "id": sid, "bodies": bodies, "objects": objects}


def manipulation_scene(design: Design, side: str = "+x", gap: int = 1, material: dict | None = None) -> dict:
    """S10.1: the design and a 2x2x2 object on the floor beside it, ``gap``
    empty cells from the design's workspace on ``side``, centred on the other axis."""
    if side not in _SIDES:
        raise ValueError(f"manipulation_scene: side must be one of {', '.join(_SIDES)}, got {side!r}")
    if gap < 1:
        raise ValueError("manipulation_scene: gap must be >= 1 cell (face contact pushes at once)")
    X, Y, _ = design.shape
    sx, sy = _SIDES[side]
    ox = X + gap if sx > 0 else -gap - OBJECT_SHAPE[0] if sx < 0 else (X - OBJECT_SHAPE[0]) // 2
    oy = Y + gap if sy > 0 else -gap - OBJECT_SHAPE[1] if sy < 0 else (Y - OBJECT_SHAPE[1]) // 2
    obj = {"id": "object", "shape": list(OBJECT_SHAPE), "offset": [ox, oy, 0], **(material or {})}
    return _doc(f"{design.id}.manipulation", [_body(design)], [obj])


def pouch_cells(shape: Sequence[int]) -> tuple[slice, slice, slice]:
    """S10.2: the 4x4x4 pouch of a workspace: centred in x and y, resting on
    the floor layer (z 0..3), so the carried object touches the ground. The
    thesis gives the pouch's size, not its place; this place is ours."""
    X, Y, Z = shape
    if X < POUCH or Y < POUCH or Z < POUCH:
        raise ValueError(f"pouch_cells: workspace {tuple(shape)} is smaller than the {POUCH}^3 pouch")
    x0, y0 = (X - POUCH) // 2, (Y - POUCH) // 2
    return slice(x0, x0 + POUCH), slice(y0, y0 + POUCH), slice(0, POUCH)


def transport_scene(design: Design, material: dict | None = None) -> dict:
    """S10.2: the 2x2x2 object in the design's pouch (:func:`pouch_cells`),
    centred in x and y, on the floor. Raises ValueError if the design fills
    any pouch cell."""
    px, py, pz = pouch_cells(design.shape)
    filled = int((design.body[px, py, pz] > 0).sum())
    if filled:
        raise ValueError(f"transport_scene: design {design.id!r} fills {filled} cell(s) of its "
                         f"{POUCH}x{POUCH}x{POUCH} pouch; the object needs it empty (S10.2)")
    off = [px.start + (POUCH - OBJECT_SHAPE[0]) // 2, py.start + (POUCH - OBJECT_SHAPE[1]) // 2, 0]
    obj = {"id": "object", "shape": list(OBJECT_SHAPE), "offset": off, **(material or {})}
    return _doc(f"{design.id}.transport", [_body(design)], [obj])


def expulsion_scene(design: Design, material: dict | None = None) -> dict:
    """S10.3: the 2x2x2 projectile centred over the workspace, its lower face
    one voxel length above the workspace's top (lattice layer Z + 1)."""
    X, Y, Z = design.shape
    off = [(X - OBJECT_SHAPE[0]) // 2, (Y - OBJECT_SHAPE[1]) // 2, Z + 1]
    obj = {"id": "projectile", "shape": list(OBJECT_SHAPE), "offset": off, **(material or {})}
    return _doc(f"{design.id}.expulsion", [_body(design)], [obj])


def collective_scene(designs: Sequence[Design], debris: dict | None = None, material: dict | None = None,
                     sid: str = "collective") -> dict:
    """S10.4: the designs amid a lattice of debris particles (default the
    15x15 lattice of 2x2x1 particles). The field is centred on the origin;
    the designs sit on the cells of an n x n grid of slots (n = ceil(sqrt(k))
    for k designs) spread evenly over the field, filled row by row; debris
    particles under a design are left out (docs/scenes.md). Designs with the
    same id get suffixes ``.1``, ``.2``, ... (five copies of one design)."""
    deb = dict(DEBRIS if debris is None else debris)
    gx, gy = deb["grid"]
    pitch = deb["spacing"]
    wx, wy = (gx - 1) * pitch + deb["shape"][0], (gy - 1) * pitch + deb["shape"][1]
    fx, fy = -(wx // 2), -(wy // 2)
    k = len(designs)
    if not k:
        raise ValueError("collective_scene: no designs")
    n = math.ceil(math.sqrt(k))
    bodies = []
    seen: dict[str, int] = {}
    for i, d in enumerate(designs):
        r, c = divmod(i, n)
        X, Y, _ = d.shape
        cx = fx + (2 * c + 1) * wx // (2 * n)       # slot centre
        cy = fy + (2 * r + 1) * wy // (2 * n)
        b = _body(d, (cx - X // 2, cy - Y // 2, 0))
        seen[d.id] = seen.get(d.id, 0) + 1
        if sum(1 for e in designs if e.id == d.id) > 1:
            b["id"] = f"{d.id}.{seen[d.id]}"
        bodies.append(b)
    field = {"id": "debris", "debris": deb, "offset": [fx, fy, 0], **(material or {})}
    return _doc(sid, bodies, [field])
