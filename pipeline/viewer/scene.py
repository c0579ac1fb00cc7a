"""Pure scene-building for the design viewer (thesis Fig. 7.1, 7.2; S2, S7.2, S9).

Everything here is plain NumPy / trimesh and knows nothing about viser, so it
can be unit-tested and reused (exports, renders).

Scene units
-----------
One scene unit is one voxel edge; z is up and the floor is the plane z = 0
(S2, S3). A resting design occupies the cubes ``[x, x+1] x [y, y+1] x [z, z+1]``
of its lattice cells. Simulated trajectories (metres) are divided by the
voxel size, which is read off the trajectory itself (median distance of
face-adjacent voxels in the first frame), so land (1 cm) and water (5 cm)
runs both come out in voxel units.

Surface mesh
------------
Only *exposed* faces are drawn: a voxel face whose neighbour cell is empty
(:func:`pipeline.lattice.exposed_faces`). Faces between two tissues are
interior and are not drawn. Each exposed face is one quad = 2 triangles, so
a tissue's mesh has ``2 x (exposed faces of its voxels)`` triangles.

Colours stay crisp because each part is one colour and quads never share
vertices with other quads (ECOSYSTEM gotcha 10: merged vertices blend face
colours into vertex colours in GLB). For geometry (watertightness, volume,
STL) :func:`merged_mesh` merges the vertices of all quads instead.

Animation (an approximation)
----------------------------
The simulator reports only voxel *centres* (``pos`` (T, N, 3), body order).
A frame is drawn by moving each voxel's exposed quads with its centre and
scaling them about it by the voxel's current size:
``vertex(t) = pos[t, v] / voxel_size + s[t, v] * (rest_vertex - rest_centre[v])``
where ``s[t, v]`` is the mean distance to its face neighbours in voxel edges
(1 at rest; it follows the volumetric actuation of S3). Voxel rotation and
shear are not shown, so small cracks or overlaps can appear between
neighbours while the design bends; the centres (and hence the centre of
mass and the gait) are exact.
"""

from __future__ import annotations

import colorsys
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE, Design
from pipeline.errors import InputError
from pipeline.lattice import exposed_faces, rotation_matrices

#: tissue colours (RGB 0-255) as the thesis draws them: passive epidermis
#: cyan, contractile cardiomyocytes red (Fig. 7.1)
TISSUE_COLOURS: dict[int, tuple[int, int, int]] = {
    PASSIVE: (0, 200, 230),
    CONTRACTILE: (225, 30, 30),
}
#: colour of passive tissue while the phase colour map is shown, so the
#: cyclic phase colours are not confused with the epidermis
PHASE_MODE_PASSIVE = (200, 200, 200)
#: number of colour bins of the cyclic phase map (one mesh part per bin)
PHASE_BINS = 24
#: alternating colours of build-layer bands (S7.2, S8 layering)
BAND_COLOURS = ((255, 200, 0), (120, 60, 200))

# Exposed-face direction k, in the order of lattice.exposed_faces:
# +x, -x, +y, -y, +z, -z  ->  (axis, sign)
_DIRS: tuple[tuple[int, int], ...] = ((0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1))


def _unit_quads() -> np.ndarray:
    """(6, 4, 3) corners of each face of the unit cube [0,1]^3, ordered
    counter-clockwise seen from outside (so triangle normals point out)."""
    quads = np.zeros((6, 4, 3))
    for k, (a, s) in enumerate(_DIRS):
        b, c = (a + 1) % 3, (a + 2) % 3  # (a, b, c) cyclic: e_b x e_c = e_a
        uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
        if s < 0:
            uv = uv[::-1]
        for j, (u, v) in enumerate(uv):
            quads[k, j, a] = 1.0 if s > 0 else 0.0
            quads[k, j, b] = u
            quads[k, j, c] = v
    return quads


UNIT_QUADS = _unit_quads()


@dataclass
class SurfaceQuads:
    """All exposed faces of a design, one row per quad.

    ``voxel`` indexes the design's voxels in body order (Design.voxel_indices),
    ``direction`` is the face direction 0..5 (+x, -x, +y, -y, +z, -z),
    ``corners`` (Q, 4, 3) the rest corners in scene units, ``tissue`` the
    voxel's tissue (1 passive, 2 contractile).
    """

    voxel: np.ndarray
    direction: np.ndarray
    corners: np.ndarray
    tissue: np.ndarray
    centres: np.ndarray  # (N, 3) rest voxel centres, body order

    @property
    def n_quads(self) -> int:
        return int(len(self.voxel))


def surface_quads(body: np.ndarray) -> SurfaceQuads:
    """Exposed faces of ``body`` (S2 lattice; empty neighbours only)."""
    body = np.asarray(body)
    ijk = np.argwhere(body > 0)  # body order (C order)
    lin = -np.ones(body.shape, dtype=np.int64)
    lin[tuple(ijk.T)] = np.arange(len(ijk))
    ex = exposed_faces(body > 0)  # (X, Y, Z, 6)
    cells = np.argwhere(ex)  # rows (x, y, z, k), C order
    vox = lin[tuple(cells[:, :3].T)]
    dirs = cells[:, 3]
    corners = cells[:, None, :3].astype(float) + UNIT_QUADS[dirs]
    tissue = body[tuple(cells[:, :3].T)].astype(np.int8)
    return SurfaceQuads(voxel=vox, direction=dirs, corners=corners, tissue=tissue,
                        centres=ijk.astype(float) + 0.5)


@dataclass
class MeshPart:
    """One single-coloured piece of the displayed design.

    ``vertices`` (4Q, 3) rest positions (quads do not share vertices),
    ``faces`` (2Q, 3) triangles, ``vertex_voxel`` (4Q,) the body-order voxel
    each vertex moves with, ``color`` RGB 0-255.
    """

    name: str
    color: tuple[int, int, int]
    vertices: np.ndarray
    faces: np.ndarray
    vertex_voxel: np.ndarray

    @property
    def n_faces(self) -> int:
        return int(len(self.faces))


def _part(name: str, color: tuple[int, int, int], sq: SurfaceQuads, sel: np.ndarray) -> MeshPart:
    q = int(np.count_nonzero(sel))
    verts = sq.corners[sel].reshape(-1, 3)
    base = 4 * np.arange(q)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return MeshPart(name=name, color=tuple(int(c) for c in color), vertices=verts,
                    faces=faces.astype(np.int64), vertex_voxel=np.repeat(sq.voxel[sel], 4))


def phase_colour(phase: np.ndarray | float) -> np.ndarray:
    """Cyclic colour of a phase offset (radians): hue = phase mod 2 pi.

    Returns RGB 0-255, shape ``phase.shape + (3,)``. Phase 0 is red; a full
    turn returns to red, as the actuation (S3, S6) is periodic.
    """
    ph = np.asarray(phase, float)
    hue = np.mod(ph, 2 * math.pi) / (2 * math.pi)
    rgb = np.array([colorsys.hsv_to_rgb(h, 0.85, 0.95) for h in hue.ravel()]).reshape(ph.shape + (3,))
    return np.round(rgb * 255).astype(np.uint8)


def phase_bin(phase: np.ndarray, bins: int = PHASE_BINS) -> np.ndarray:
    """Index of the colour bin of each phase (radians) for the cyclic map."""
    frac = np.mod(np.asarray(phase, float), 2 * math.pi) / (2 * math.pi)
    return np.minimum((frac * bins).astype(int), bins - 1)


def design_parts(design: Design, body: np.ndarray | None = None, phase: np.ndarray | None = None,
                 phase_map: bool = False, bins: int = PHASE_BINS) -> list[MeshPart]:
    """Mesh parts for a design (default: one per tissue, thesis colours).

    With ``phase_map`` contractile voxels are split into ``bins`` parts by
    phase offset, each drawn in its bin's cyclic colour (centre of the bin),
    and passive tissue is drawn grey. ``body``/``phase`` override the
    design's grids (e.g. the inverted body of an inverted trajectory).
    """
    body = design.body if body is None else np.asarray(body)
    phase = design.phase if phase is None else np.asarray(phase)
    sq = surface_quads(body)
    parts: list[MeshPart] = []
    if not phase_map:
        for t in (PASSIVE, CONTRACTILE):
            sel = sq.tissue == t
            if sel.any():
                parts.append(_part(f"tissue_{t}", TISSUE_COLOURS[t], sq, sel))
        return parts
    sel = sq.tissue == PASSIVE
    if sel.any():
        parts.append(_part(f"tissue_{PASSIVE}", PHASE_MODE_PASSIVE, sq, sel))
    ijk = np.argwhere(body > 0)
    vox_phase = phase[tuple(ijk.T)]
    qbin = phase_bin(vox_phase[sq.voxel], bins)
    for b in range(bins):
        sel = (sq.tissue == CONTRACTILE) & (qbin == b)
        if sel.any():
            col = phase_colour((b + 0.5) * 2 * math.pi / bins)
            parts.append(_part(f"phase_{b:02d}", tuple(col), sq, sel))
    return parts


def _trimesh():
    import trimesh  # deferred: trimesh import costs ~0.3 s
    return trimesh


def part_trimesh(part: MeshPart, scale: float = 1.0):
    """A trimesh of one part with exact face colours (vertices un-shared)."""
    tm = _trimesh()
    colors = np.tile(np.array(part.color + (255,), np.uint8), (part.n_faces, 1))
    return tm.Trimesh(vertices=part.vertices * scale, faces=part.faces, face_colors=colors, process=False)


def tissue_meshes(design: Design, scale: float = 1.0) -> dict[str, "object"]:
    """One trimesh per tissue (``passive``/``contractile``), crisp colours."""
    names = {f"tissue_{PASSIVE}": "passive", f"tissue_{CONTRACTILE}": "contractile"}
    return {names[p.name]: part_trimesh(p, scale) for p in design_parts(design)}


def merged_mesh(design: Design, scale: float = 1.0, body: np.ndarray | None = None):
    """The whole exposed surface with shared vertices: watertight for any
    polycube without edge- or vertex-only contacts between voxels; its volume
    equals the voxel count (times scale^3). Face colours are the tissues'.
    Use it for geometry and STL, not for coloured display (see module doc).
    """
    tm = _trimesh()
    body = design.body if body is None else np.asarray(body)
    sq = surface_quads(body)
    verts = sq.corners.reshape(-1, 3) * scale
    base = 4 * np.arange(sq.n_quads)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    cols = np.array([TISSUE_COLOURS[int(t)] + (255,) for t in np.repeat(sq.tissue, 2)], np.uint8)
    mesh = tm.Trimesh(vertices=verts, faces=faces, face_colors=cols.reshape(-1, 4), process=False)
    mesh.merge_vertices()
    return mesh


def export_design(design: Design, path: str | os.PathLike, file_type: str | None = None,
                  scale: float = 1.0) -> Path:
    """Write the design's surface to GLB or STL, atomically.

    GLB holds one geometry per tissue (colours exact, un-shared vertices);
    STL carries no colour, so it gets the merged watertight surface. ``scale``
    converts scene units (voxels) to the file's unit, e.g. 0.05 for metres in
    the water preset. Returns the path written.
    """
    from pipeline.io import atomic_path

    tm = _trimesh()
    p = Path(path)
    ft = (file_type or p.suffix.lstrip(".")).lower()
    if ft not in ("glb", "stl"):
        raise ValueError(f"{p}: export format {ft!r} not supported (use glb or stl)")
    if ft == "glb":
        scene = tm.Scene()
        for name, mesh in tissue_meshes(design, scale).items():
            scene.add_geometry(mesh, node_name=name, geom_name=name)
        data = scene.export(file_type="glb")
    else:
        data = merged_mesh(design, scale).export(file_type="stl")
    with atomic_path(p) as tmp:
        tmp.write_bytes(data)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; exports are for sharing
    return p


# --------------------------------------------------------------------------
# trajectories
# --------------------------------------------------------------------------
@dataclass
class TrajectoryData:
    """A simulated trajectory as written by ``xenoloop simulate --trajectory``.

    ``t`` (T,), ``com`` (T, 3), ``pos`` (T, N, 3) in metres, voxels in body
    order. ``body`` is the lattice the voxels came from when the file says
    (optional ``body`` array), ``label`` names the run (upright, inverted,
    noisy07...), ``source`` the file.
    """

    t: np.ndarray
    com: np.ndarray
    pos: np.ndarray
    label: str = "upright"
    source: str | None = None
    body: np.ndarray | None = None
    #: a scene trajectory (docs/scenes.md, thesis S10): the other components' voxel centres
    #: (T, n, 3) in metres by id (the object, a pill, debris, other bodies); the design is the first body
    others: dict[str, np.ndarray] = field(default_factory=dict)
    other_kinds: dict[str, str] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(len(self.t))

    @property
    def n_voxels(self) -> int:
        return int(self.pos.shape[1])


class TrajectoryError(InputError):
    """A trajectory file is unreadable or inconsistent (names file and field)."""

    noun = "field"


def load_trajectory(path: str | os.PathLike, label: str | None = None) -> TrajectoryData:
    """Read and check a ``*.trajectory.npz`` (arrays t, com, pos; optional body)."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # zip/pickle/OS errors all mean "cannot read"
        raise TrajectoryError(p, None, f"cannot read trajectory: {exc}") from None
    for k in ("t", "com", "pos"):
        if k not in arrays:
            raise TrajectoryError(p, k, "missing")
    t = np.asarray(arrays["t"], float)
    com = np.asarray(arrays["com"], float)
    pos = np.asarray(arrays["pos"], float)
    others, kinds = {}, {}
    if "voxel_offsets" in arrays:      # a scene: the first component is the design, the rest ride along
        off = np.asarray(arrays["voxel_offsets"], np.int64)
        ids = [str(v) for v in arrays.get("ids", [])]
        kk = [str(v) for v in arrays.get("kinds", [])]
        if com.ndim != 3 or len(ids) != com.shape[1] or len(off) != len(ids) + 1 or off[-1] != pos.shape[1]:
            raise TrajectoryError(f"{p}: fields 'com', 'ids', 'voxel_offsets': inconsistent scene trajectory")
        for c in range(1, len(ids)):
            others[ids[c]] = pos[:, off[c]:off[c + 1]]
            kinds[ids[c]] = kk[c] if c < len(kk) else "object"
        com, pos = com[:, 0], pos[:, off[0]:off[1]]
    T = len(t)
    if t.ndim != 1 or T == 0:
        raise TrajectoryError(p, "t", f"must be a non-empty 1-D array, got shape {t.shape}")
    if com.shape != (T, 3):
        raise TrajectoryError(p, "com", f"shape {com.shape}, expected ({T}, 3)")
    if pos.ndim != 3 or pos.shape[0] != T or pos.shape[2] != 3:
        raise TrajectoryError(p, "pos", f"shape {pos.shape}, expected ({T}, N, 3)")
    body = arrays.get("body")
    return TrajectoryData(t=t, com=com, pos=pos, label=label or trajectory_label(p), source=str(p),
                          body=None if body is None else np.asarray(body, np.int8), others=others,
                          other_kinds=kinds)


def trajectory_label(path: str | os.PathLike, design_id: str | None = None) -> str:
    """Run label from a file name: ``ID.trajectory.npz`` -> upright,
    ``ID.inverted.trajectory.npz`` -> inverted, ``ID.noisy07...`` -> noisy07."""
    name = Path(path).name
    for suf in (".trajectory.npz", ".npz"):
        if name.endswith(suf):
            name = name[: -len(suf)]
            break
    if design_id and name.startswith(design_id):
        name = name[len(design_id):]
    elif "." in name:  # "<id>.<label>" without knowing the id
        name = name.rsplit(".", 1)[1]
    else:
        name = ""
    name = name.strip("._-")
    return name or "upright"


def invert_body(body: np.ndarray) -> np.ndarray:
    """The design turned upside down: rotated 180 degrees about the x axis
    (S9.1 "inverted"), so y -> -y, z -> -z. Phases travel with the cells."""
    return np.asarray(body)[:, ::-1, ::-1].copy()


def infer_voxel_size(body: np.ndarray, pos0: np.ndarray, default: float = 0.05) -> float:
    """Voxel edge (m) from the first frame: median distance between voxels
    that are face neighbours in ``body`` (their centres start one edge apart)."""
    body = np.asarray(body)
    ijk = np.argwhere(body > 0)
    if len(ijk) != len(pos0):
        raise ValueError(f"body has {len(ijk)} voxels, trajectory has {len(pos0)}")
    lin = -np.ones(body.shape, np.int64)
    lin[tuple(ijk.T)] = np.arange(len(ijk))
    d = []
    for a in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[a] = slice(0, -1)
        sl1[a] = slice(1, None)
        i0, i1 = lin[tuple(sl0)], lin[tuple(sl1)]
        m = (i0 >= 0) & (i1 >= 0)
        if m.any():
            d.append(np.linalg.norm(pos0[i1[m]] - pos0[i0[m]], axis=1))
    if not d:
        return default
    v = float(np.median(np.concatenate(d)))
    return v if v > 0 and math.isfinite(v) else default


def _ordered_cells(pos0: np.ndarray, vs: float) -> np.ndarray | None:
    """Lattice cells of the first frame (origin at the minimum), body order."""
    g = (pos0 - pos0.min(axis=0)) / vs
    cells = np.round(g).astype(int)
    if np.abs(g - cells).max() > 0.25:
        return None
    return cells


def body_for_trajectory(design: Design, traj: TrajectoryData) -> tuple[np.ndarray, np.ndarray, str]:
    """The (body, phase) whose voxel_indices are the trajectory's voxels.

    Preference: the file's own ``body``; otherwise the rotation of the design
    (identity first, then upside-down about x, then y, then the other 22 of
    the 24 cube rotations) whose occupied cells, in C order, match the cells
    of the first frame in the file's voxel order. Returns (body, phase, how).
    Raises ValueError when nothing matches (e.g. a trajectory of another design).
    """
    from pipeline.lattice import rotate_grid

    n = traj.n_voxels
    if traj.body is not None:
        if int(np.count_nonzero(traj.body)) != n:
            raise ValueError(f"{traj.source}: field 'body': {np.count_nonzero(traj.body)} voxels, "
                             f"pos has {n}")
        ph = design.phase if design.body.shape == traj.body.shape else np.zeros(traj.body.shape)
        return traj.body, ph, "body stored in trajectory"
    if design.n_voxels != n:
        raise ValueError(f"{traj.source}: trajectory has {n} voxels, design {design.id} has "
                         f"{design.n_voxels}")
    rots = list(rotation_matrices())
    flip_x = np.diag([1, -1, -1])
    flip_y = np.diag([-1, 1, -1])
    order = [rots[0], flip_x, flip_y] + [r for r in rots[1:]
                                         if not (np.array_equal(r, flip_x) or np.array_equal(r, flip_y))]
    if "invert" in traj.label:
        order = [flip_x, rots[0]] + order[2:]
    vs = infer_voxel_size_any(traj.pos[0])
    cells = _ordered_cells(traj.pos[0], vs) if vs else None
    if cells is None:
        # cannot read the lattice off frame 0 (already deformed): trust body order
        b = invert_body(design.body) if "invert" in traj.label else design.body
        p = invert_body(design.phase) if "invert" in traj.label else design.phase
        return b, p, "assumed (frame 0 not on a lattice)"
    for R in order:
        b = rotate_grid(design.body, R)
        ijk = np.argwhere(b > 0)
        ijk = ijk - ijk.min(axis=0)
        if ijk.shape == cells.shape and np.array_equal(ijk, cells):
            name = ("identity" if np.array_equal(R, rots[0]) else
                    "inverted about x" if np.array_equal(R, flip_x) else
                    "inverted about y" if np.array_equal(R, flip_y) else f"rotation {R.tolist()}")
            return b, rotate_grid(design.phase, R), name
    raise ValueError(f"{traj.source}: voxels of the first frame match no rotation of design {design.id}")


def find_rotation(body: np.ndarray, rotated: np.ndarray) -> np.ndarray | None:
    """The cube rotation Q with ``rotate_grid(body, Q) == rotated`` (identity
    preferred when several fit), or None."""
    from pipeline.lattice import rotate_grid

    body, rotated = np.asarray(body), np.asarray(rotated)
    for Q in rotation_matrices():
        r = rotate_grid(body, Q)
        if r.shape == rotated.shape and np.array_equal(r, rotated):
            return Q.copy()
    return None


def infer_voxel_size_any(pos0: np.ndarray) -> float | None:
    """Voxel edge from frame 0 without a body: the smallest common distance
    between voxel centres (nearest-neighbour median)."""
    if len(pos0) < 2:
        return None
    from scipy.spatial import cKDTree

    d, _ = cKDTree(pos0).query(pos0, k=2)
    v = float(np.median(d[:, 1]))
    return v if v > 0 and math.isfinite(v) else None


@dataclass
class Animation:
    """A design's parts bound to a trajectory, ready to give frames.

    ``offsets[part]`` is ``rest_vertex - rest_centre[voxel]`` per vertex; a
    frame places each vertex at its voxel's centre plus that offset (rigid
    per-voxel translation, see module doc). ``centres`` (T, N, 3) and
    ``com`` (T, 3) are in scene units (voxels).
    """

    parts: list[MeshPart]
    centres: np.ndarray
    com: np.ndarray
    t: np.ndarray
    voxel_size: float
    offsets: list[np.ndarray] = field(default_factory=list)
    scales: np.ndarray | None = None   # (T, N) voxel size in edges; None = rigid

    @property
    def n_frames(self) -> int:
        return int(len(self.t))

    def frame_vertices(self, k: int) -> list[np.ndarray]:
        """Vertices of every part at frame ``k`` (clipped to the range)."""
        k = int(min(max(k, 0), self.n_frames - 1))
        c = self.centres[k]
        if self.scales is None:
            return [off + c[p.vertex_voxel] for p, off in zip(self.parts, self.offsets)]
        sc = self.scales[k]
        return [off * sc[p.vertex_voxel, None] + c[p.vertex_voxel] for p, off in zip(self.parts, self.offsets)]

    def frame_at_time(self, seconds: float) -> int:
        return int(min(max(np.searchsorted(self.t, seconds, side="right") - 1, 0), self.n_frames - 1))


def face_links(body: np.ndarray) -> np.ndarray:
    """(L, 2) body-order indices of face-adjacent voxel pairs."""
    body = np.asarray(body)
    ijk = np.argwhere(body > 0)
    lin = -np.ones(body.shape, np.int64)
    lin[tuple(ijk.T)] = np.arange(len(ijk))
    out = []
    for a in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[a], sl1[a] = slice(0, -1), slice(1, None)
        i0, i1 = lin[tuple(sl0)], lin[tuple(sl1)]
        m = (i0 >= 0) & (i1 >= 0)
        out.append(np.stack([i0[m], i1[m]], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), np.int64)


def voxel_scales(body: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(T, N) size of each voxel in rest edges: the mean distance to its face
    neighbours (scene units); 1 for a voxel without neighbours."""
    links = face_links(body)
    T, N = centres.shape[:2]
    if len(links) == 0:
        return np.ones((T, N))
    d = np.linalg.norm(centres[:, links[:, 1]] - centres[:, links[:, 0]], axis=2)  # (T, L)
    tot = np.zeros((T, N))
    cnt = np.bincount(links.ravel(), minlength=N).astype(float)
    for j in (0, 1):
        np.add.at(tot, (slice(None), links[:, j]), d)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(cnt > 0, tot / np.maximum(cnt, 1), 1.0)
    return np.clip(s, 0.25, 2.0)  # a diverged run must not draw giant boxes


def _hold_last_finite(a: np.ndarray) -> np.ndarray:
    """Replace non-finite samples (a run that diverged, S3 stability check)
    by the voxel's last finite value, so the replay freezes instead of
    sending NaN vertices to the browser."""
    a = np.array(a, float, copy=True)
    bad = ~np.isfinite(a)
    if not bad.any():
        return a
    for k in range(1, len(a)):
        m = bad[k]
        a[k][m] = a[k - 1][m]
    a[~np.isfinite(a)] = 0.0  # non-finite from the first frame on
    return a


def make_animation(parts: Sequence[MeshPart], body: np.ndarray, traj: TrajectoryData,
                   scale_voxels: bool = True) -> Animation:
    """Bind mesh parts (built from ``body``) to a trajectory of that body.
    With ``scale_voxels`` each voxel's faces follow its actuated size."""
    vs = infer_voxel_size(body, traj.pos[0])
    rest = np.argwhere(np.asarray(body) > 0).astype(float) + 0.5
    offsets = [p.vertices - rest[p.vertex_voxel] for p in parts]
    centres = _hold_last_finite(traj.pos / vs)
    return Animation(parts=list(parts), centres=centres, com=_hold_last_finite(traj.com / vs), t=traj.t,
                     voxel_size=vs, offsets=offsets,
                     scales=voxel_scales(body, centres) if scale_voxels else None)


def com_segments(com: np.ndarray) -> np.ndarray:
    """(T-1, 2, 3) line segments joining successive centre-of-mass samples."""
    com = np.asarray(com, float)
    if len(com) < 2:
        return np.zeros((0, 2, 3))
    return np.stack([com[:-1], com[1:]], axis=1)


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """Same as :func:`com_segments`, for any (T, 3) polyline."""
    return com_segments(points)


# --------------------------------------------------------------------------
# floor, build orientation, layer bands
# --------------------------------------------------------------------------
def floor_extent(points: Iterable[np.ndarray], margin: float = 3.0, minimum: float = 12.0) -> tuple[float, float, float]:
    """(centre_x, centre_y, size) of a square floor grid covering all points."""
    pts = np.concatenate([np.asarray(p, float).reshape(-1, 3) for p in points] or [np.zeros((1, 3))])
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    c = (lo + hi) / 2
    size = max(float((hi - lo).max()) + 2 * margin, minimum)
    return float(c[0]), float(c[1]), float(math.ceil(size))


def parse_rotation(value) -> np.ndarray | None:
    """A build orientation from a build-filter table or design file (S7.2 B1).

    Accepts a 3x3 integer matrix (nested list or 9 numbers, JSON text or a
    string like "1 0 0 0 1 0 0 0 1"), or an index 0..23 into
    :func:`pipeline.lattice.rotation_matrices`. Returns None when empty or
    unreadable (the caller says "build orientation unknown").
    """
    import json
    import re

    if value is None:
        return None
    if isinstance(value, dict):
        for k in ("rotation", "matrix", "R", "rotation_index"):
            if k in value:
                return parse_rotation(value[k])
        return None
    if isinstance(value, str):
        s = value.strip()
        if not s or s.lower() in ("none", "nan", "-", "n/a"):
            return None
        try:
            return parse_rotation(json.loads(s))
        except (ValueError, TypeError):
            nums = re.findall(r"-?\d+", s)
            if len(nums) == 9 or len(nums) == 1:
                return parse_rotation([int(n) for n in nums] if len(nums) == 9 else int(nums[0]))
            return None
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        rots = rotation_matrices()
        return rots[int(value)].copy() if 0 <= int(value) < len(rots) else None
    try:
        m = np.asarray(value, dtype=float).reshape(3, 3)
    except (ValueError, TypeError):
        return None
    mi = np.round(m).astype(int)
    if not np.allclose(m, mi) or round(np.linalg.det(mi)) != 1 or not np.array_equal(mi @ mi.T, np.eye(3, dtype=int)):
        return None
    return mi


@dataclass
class LayerBand:
    """One build layer (S7.2 B1, S8 layering) in the design's own frame.

    ``axis``/``sign``: the design axis that points up in build orientation;
    ``index``: layer number from the ventral (bottom) layer 0; ``lo``/``hi``
    corners of the band's box in scene units; ``tissues``: tissue counts in
    the layer {1: passive, 2: contractile}.
    """

    index: int
    axis: int
    sign: int
    lo: np.ndarray
    hi: np.ndarray
    tissues: dict[int, int]

    @property
    def mixed(self) -> bool:
        return sum(1 for v in self.tissues.values() if v) > 1


def build_up_axis(rotation: np.ndarray) -> tuple[int, int]:
    """(axis, sign) of the design axis that the rotation turns to +z."""
    R = np.asarray(rotation, int)
    up = R.T @ np.array([0, 0, 1])  # design-frame vector mapped onto +z
    axis = int(np.argmax(np.abs(up)))
    return axis, int(np.sign(up[axis]))


def layer_bands(body: np.ndarray, rotation: np.ndarray | None = None, pad: float = 0.15) -> list[LayerBand]:
    """Build layers of a design drawn in its own frame: slabs one voxel thick
    across the build's vertical axis (rotation maps design -> build frame;
    identity = as designed). Only occupied layers are returned, ventral first.
    """
    body = np.asarray(body)
    R = np.eye(3, dtype=int) if rotation is None else np.asarray(rotation, int)
    axis, sign = build_up_axis(R)
    occ = np.argwhere(body > 0)
    lo_all = occ.min(axis=0).astype(float) - pad
    hi_all = occ.max(axis=0).astype(float) + 1 + pad
    n = body.shape[axis]
    layers = range(n) if sign > 0 else range(n - 1, -1, -1)
    bands: list[LayerBand] = []
    for i in layers:
        sl = np.take(body, i, axis=axis)
        if not (sl > 0).any():
            continue
        lo, hi = lo_all.copy(), hi_all.copy()
        lo[axis], hi[axis] = i, i + 1
        bands.append(LayerBand(index=len(bands), axis=axis, sign=sign, lo=lo, hi=hi,
                               tissues={PASSIVE: int((sl == PASSIVE).sum()),
                                        CONTRACTILE: int((sl == CONTRACTILE).sum())}))
    return bands


def band_box_mesh(band: LayerBand, thickness: float = 0.08) -> tuple[np.ndarray, np.ndarray]:
    """A thin frame (vertices, faces) on the lower face of a band: a flat box
    of the band's footprint, ``thickness`` thick, so stacked bands read as
    layer boundaries around the design."""
    lo, hi = band.lo.copy(), band.hi.copy()
    a = band.axis
    base = band.lo[a] if band.sign > 0 else band.hi[a]
    lo[a], hi[a] = base - thickness / 2, base + thickness / 2
    return box_mesh(lo, hi)


def box_mesh(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (24, 3) and faces (12, 3) of an axis-aligned box."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    verts = lo + UNIT_QUADS.reshape(-1, 3) * (hi - lo)
    base = 4 * np.arange(6)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return verts, faces


def design_extent(body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the occupied cells in scene units."""
    occ = np.argwhere(np.asarray(body) > 0)
    return occ.min(axis=0).astype(float), occ.max(axis=0).astype(float) + 1


#: screen directions on the floor for the default camera of :func:`camera_for`
#: (it looks along -(1.3, -1.6)): "left" and "down" as a viewer sees them
SCREEN_LEFT_ON_FLOOR = np.array([-1.6, -1.3, 0.0]) / math.hypot(1.6, 1.3)
SCREEN_DOWN_ON_FLOOR = np.array([1.3, -1.6, 0.0]) / math.hypot(1.3, 1.6)


def legend_positions(lo: np.ndarray, hi: np.ndarray, n: int, row: float = 0.11) -> np.ndarray:
    """Floor positions (n, 3) of a column of ``n`` legend swatches for a box
    of scene content (corners ``lo``, ``hi``) as :func:`camera_for`'s camera
    sees it: below the box's screen-left corner, top to bottom, so labels to
    the right of each swatch cross empty floor. Rows are ``row`` times the
    content's size apart: that camera keeps the content at a fixed size on
    screen, so the rows keep a fixed spacing in pixels."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = (lo + hi) / 2
    size = max(float(np.linalg.norm(hi - lo)), 4.0)
    half = float(np.linalg.norm((hi - lo)[:2])) / 2
    top = c + SCREEN_DOWN_ON_FLOOR * (half + row * size) + SCREEN_LEFT_ON_FLOOR * half
    pts = top[None, :] + SCREEN_DOWN_ON_FLOOR[None, :] * row * size * np.arange(n)[:, None]
    pts[:, 2] = 0.05
    return pts


def camera_for(lo: np.ndarray, hi: np.ndarray) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) that keeps a box of scene content in view: the
    camera sits outside the content (ECOSYSTEM gotcha 11: inside = blank)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = (lo + hi) / 2
    r = max(float(np.linalg.norm(hi - lo)) / 2, 2.0)
    pos = c + np.array([1.3, -1.6, 1.1]) * r * 1.35
    return tuple(float(v) for v in pos), tuple(float(v) for v in c)
