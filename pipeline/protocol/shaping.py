"""Shaping by subtraction: the cautery plan (thesis 7.4, S8.2, Fig. S6 D, S7, Video S2).

The lab starts from a rounded tissue body (the healed stack or the
re-aggregate, see :mod:`pipeline.protocol.start`) and carves the design out
of it with a 13 µm wire-tip micro-cautery electrode and microsurgery forceps
(7.4): "a microcautery device is utilized to define the rough shape ... and
microsurgery forceps are then used to sculpt the final features" (Video S2).
Here that tissue is the smallest lattice sphere (cells whose centres lie
within radius R of the design's bounding-box centre) that contains every
design cell, so the tissue to remove is exactly ``aggregate \\ design`` and
``removal ∪ design == aggregate`` holds as a voxel-set identity.

Cuts are placed relative to landmarks a surgeon can see: the aggregate's
centre (the origin of every position, µm) and a marked +x axis (see
:func:`pipeline.protocol.shaping.landmarks`); z is up (dorsal). They come in
the order the surgeon makes them:

1. **trims** (rough shape, cautery): flat cuts along the six faces of the
   design's bounding box, dorsal first, then the four lateral faces, then
   ventral (the organism rests ventral side down). Each removes what is left
   of the aggregate beyond its plane, and no design cell lies beyond it.
2. **features** (final features, forceps): what is left inside the box
   (notches, slots, concave corners). Every feature cell is approached from
   the first side (dorsal +z, lateral +x, -x, +y, -y, ventral -z) whose
   straight path to the outside crosses no design tissue; face-connected
   groups with the same side are one cut, ordered outside-in (shallowest
   first), large first.
3. **enclosed** voids (no free straight path): reported; they cannot be
   carved and will likely fill in.

Concavities narrower than ~100 µm close again (S7.2, Fig. S7); every cut
reports the narrowest gap it leaves between design tissue along x, y or z and
is flagged when that gap is below or near the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pipeline.lattice import label_components

#: approach sides in order of preference: (name, side class, axis, sign)
SIDES = (("dorsal (+z)", "dorsal", 2, +1), ("lateral +x", "lateral", 0, +1),
         ("lateral -x", "lateral", 0, -1), ("lateral +y", "lateral", 1, +1),
         ("lateral -y", "lateral", 1, -1), ("ventral (-z)", "ventral", 2, -1))
ENCLOSED = len(SIDES)


def upsample(body: np.ndarray, k: int) -> np.ndarray:
    """Each voxel becomes k×k×k sub-voxels (S18: geometry-preserving upscaling)."""
    b = np.asarray(body)
    if k == 1:
        return b.copy()
    return b.repeat(k, 0).repeat(k, 1).repeat(k, 2)


@dataclass
class Aggregate:
    """The spherical re-aggregate around a design, on a work lattice."""

    mask: np.ndarray           # bool, aggregate cells
    body: np.ndarray           # int8 tissue of the design on the work lattice
    offset: np.ndarray         # work index of the design's (upsampled, cropped) lattice origin
    cell_um: float             # edge of one work cell
    centre: np.ndarray         # work coordinates (continuous) of the sphere centre
    radius_cells: float        # R, distance of the farthest design cell centre

    @property
    def diameter_um(self) -> float:
        """Sphere diameter measured to the outer faces: (2R + 1) cells."""
        return (2.0 * self.radius_cells + 1.0) * self.cell_um

    @property
    def volume_um3(self) -> float:
        return float(self.mask.sum()) * self.cell_um ** 3

    @property
    def design(self) -> np.ndarray:
        return self.body > 0


def spherical_aggregate(body: np.ndarray, cell_um: float) -> Aggregate:
    """Smallest lattice sphere (about the bounding-box centre) holding the design."""
    b = np.asarray(body)
    occ = np.argwhere(b > 0)
    if not len(occ):
        raise ValueError("design has no voxels")
    lo, hi = occ.min(0), occ.max(0) + 1
    c = (lo + hi) / 2.0
    r = float(np.sqrt(((occ + 0.5 - c) ** 2).sum(1)).max())
    tol = 1e-9
    pad = int(math.ceil(r)) + 1
    padded = np.pad(b, pad)
    cw = c + pad
    grid = np.indices(padded.shape).transpose(1, 2, 3, 0) + 0.5
    sphere = ((grid - cw) ** 2).sum(-1) <= (r + tol) ** 2
    assert not ((padded > 0) & ~sphere).any()
    s_occ = np.argwhere(sphere)
    s_lo, s_hi = s_occ.min(0), s_occ.max(0) + 1
    sl = tuple(slice(a, z) for a, z in zip(s_lo, s_hi))
    return Aggregate(mask=sphere[sl], body=padded[sl].astype(np.int8),
                     offset=np.full(3, pad) - s_lo, cell_um=float(cell_um), centre=cw - s_lo,
                     radius_cells=r)


def _beyond(a: np.ndarray, axis: int, sign: int) -> np.ndarray:
    """Count of True cells strictly beyond each cell along axis in direction sign."""
    x = a.astype(np.int32)
    if sign > 0:
        f = np.flip(x, axis)
        return np.flip(np.cumsum(f, axis) - f, axis)
    return np.cumsum(x, axis) - x


def free_sides(agg: Aggregate) -> np.ndarray:
    """(6, X, Y, Z) bool: for each removal cell and each side of
    :data:`SIDES`, whether the straight path from that side to the cell
    crosses no design tissue."""
    d = agg.design
    removal = agg.mask & ~d
    return np.stack([removal & ~(_beyond(d, ax, sg) > 0) for _, _, ax, sg in SIDES])


def _merge_fragments(labels: np.ndarray, sides: dict[int, int], free: np.ndarray,
                     min_cells: int) -> np.ndarray:
    """Merge regions smaller than ``min_cells`` into the face-adjacent region
    they share most faces with, if that region's side also has a free path
    for every cell of the fragment (lattice staircases otherwise leave many
    one-cell cuts)."""
    labels = labels.copy()
    stuck: set[int] = set()
    while True:
        ids, counts = np.unique(labels[labels > 0], return_counts=True)
        small = [(int(n), int(i)) for i, n in zip(ids, counts) if n < min_cells and int(i) not in stuck]
        if not small:
            return labels
        _, r = min(small)
        m = labels == r
        contact: dict[int, int] = {}
        for ax in range(3):
            for sh in (1, -1):
                nb = np.roll(labels, sh, axis=ax)
                edge = [slice(None)] * 3
                edge[ax] = 0 if sh == 1 else -1
                nb[tuple(edge)] = 0
                vals = nb[m]
                for v in vals[(vals > 0) & (vals != r)]:
                    contact[int(v)] = contact.get(int(v), 0) + 1
        target = None
        for v, _ in sorted(contact.items(), key=lambda t: (-t[1], t[0])):
            si = sides[v]
            if si != ENCLOSED and free[si][m].all():
                target = v
                break
        if target is None:
            stuck.add(r)
            continue
        labels[m] = target


def gap_widths(design: np.ndarray) -> np.ndarray:
    """Width (cells) of the narrowest axis-aligned gap through each non-design
    cell that has design tissue on both sides along that axis; inf elsewhere."""
    d = np.asarray(design, bool)
    out = np.full(d.shape, np.inf)
    for ax in range(3):
        n = d.shape[ax]
        shape = [1, 1, 1]
        shape[ax] = n
        idx = np.arange(n).reshape(shape)
        prev = np.maximum.accumulate(np.where(d, idx, -1), axis=ax)
        nxt = np.flip(np.minimum.accumulate(np.flip(np.where(d, idx, n), ax), axis=ax), ax)
        bounded = ~d & (prev >= 0) & (nxt < n)
        out = np.minimum(out, np.where(bounded, nxt - prev - 1, np.inf))
    return out


#: stages of the cautery plan, in the order the surgeon works (Video S2)
TRIM, FEATURE, ENCLOSED_STAGE = "trim", "feature", "enclosed"
#: which tool each stage uses (Video S2: the cautery "define[s] the rough
#: shape", forceps "sculpt the final features"); names and settings of the
#: tools are lab constants (``shaping.*`` in ``protocols/lab_constants.yaml``)
TOOL_FOR_STAGE = {TRIM: "cautery", FEATURE: "forceps", ENCLOSED_STAGE: ""}
#: the cardiac patch fixes the +x axis when its centre is at least this many
#: design voxels off the vertical axis (one voxel: the design's own resolution)
PATCH_AXIS_MIN_OFFSET_VOXELS = 1.0


@dataclass
class Cut:
    """One cut: a single removal the surgeon makes, in order.

    Positions are µm from the aggregate's centre along the marked axes
    (x, y; z up = dorsal); extents run between cell faces."""

    number: int
    stage: str                 # trim | feature | enclosed
    side: str                  # dorsal | lateral | ventral | enclosed
    approach: str              # e.g. "lateral +x"
    axis: int                  # axis of the approach (0 x, 1 y, 2 z); -1 enclosed
    sign: int                  # +1 from the + side, -1 from the - side; 0 enclosed
    mask: np.ndarray = field(repr=False)
    cells: int
    volume_um3: float
    min_um: tuple[float, float, float]
    max_um: tuple[float, float, float]
    centroid_um: tuple[float, float, float]
    depth_um: float            # deepest cut below the current surface along the approach
    min_depth_cells: int
    concavity_um: float | None  # narrowest gap left between design tissue (None: none)
    warning: str
    plane_um: float | None = None   # trims: the plane's position along ``axis`` from the centre

    @property
    def tool(self) -> str:
        return TOOL_FOR_STAGE[self.stage]


@dataclass
class ShapingPlan:
    aggregate: Aggregate
    cuts: list[Cut]
    upsample: int
    min_concavity_um: float
    warn_factor: float

    @property
    def removal(self) -> np.ndarray:
        return self.aggregate.mask & ~self.aggregate.design

    def check_identity(self) -> None:
        """removal regions ∪ design == aggregate, all pairwise disjoint."""
        total = np.zeros(self.aggregate.mask.shape, np.int32)
        for c in self.cuts:
            total += c.mask
        total += self.aggregate.design
        if not (total <= 1).all():
            raise AssertionError("cut regions overlap each other or the design")
        if not np.array_equal(total.astype(bool), self.aggregate.mask):
            raise AssertionError("cut regions + design differ from the aggregate")


def _trims(agg: Aggregate) -> list[tuple[int, np.ndarray]]:
    """Flat cuts along the design's bounding-box faces, in :data:`SIDES`
    order: (side index, cells removed), skipping faces with nothing beyond."""
    occ = np.argwhere(agg.design)
    lo, hi = occ.min(0), occ.max(0) + 1
    grid = np.indices(agg.mask.shape)
    left = agg.mask & ~agg.design
    out = []
    for si, (_, _, ax, sg) in enumerate(SIDES):
        beyond = grid[ax] >= hi[ax] if sg > 0 else grid[ax] < lo[ax]
        m = left & beyond
        if m.any():
            out.append((si, m))
            left &= ~m
    return out


def _position(agg: Aggregate, idx: np.ndarray) -> tuple[tuple, tuple, tuple]:
    """min/max (cell faces) and centroid of cells, µm from the aggregate centre."""
    cell, c = agg.cell_um, agg.centre
    return (tuple(float(v) * cell for v in idx.min(0) - c), tuple(float(v) * cell for v in idx.max(0) + 1 - c),
            tuple(float(v) * cell for v in idx.mean(0) + 0.5 - c))


def plan_shaping(body: np.ndarray, um_per_voxel: float, upsample_k: int = 1,
                 min_concavity_um: float = 100.0, warn_factor: float = 1.5,
                 min_fragment: float = 0.02) -> ShapingPlan:
    """Cautery plan for a design in build orientation (cropped or not):
    trims, then features, then enclosed voids (module docstring)."""
    k = int(upsample_k)
    b = np.asarray(body)
    occ = np.argwhere(b > 0)
    lo, hi = occ.min(0), occ.max(0) + 1
    b = b[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
    cell = float(um_per_voxel) / k
    agg = spherical_aggregate(upsample(b, k), cell)
    gaps = gap_widths(agg.design)
    limit, near = float(min_concavity_um), float(min_concavity_um) * float(warn_factor)
    raw: list[tuple[str, int, np.ndarray, int, int]] = []      # stage, side, mask, min cost, max cost
    tissue = agg.mask.copy()                                    # what is left of the aggregate
    for si, m in _trims(agg):
        _, _, ax, sg = SIDES[si]
        cost = (_beyond(tissue, ax, sg) + 1)[m]
        raw.append((TRIM, si, m, int(cost.min()), int(cost.max())))
        tissue &= ~m
    # features: what is left inside the bounding box
    # each feature cell from the first side in SIDES order with a free path
    # (dorsal first: the organism rests ventral side down)
    inside = tissue & ~agg.design
    free = free_sides(agg) & inside
    side = np.where(free.any(0), np.argmax(free, axis=0), ENCLOSED)
    side = np.where(inside, side, -1)
    labels = np.zeros(agg.mask.shape, np.int32)
    sides: dict[int, int] = {}
    for si in range(len(SIDES) + 1):
        lab, n = label_components(side == si)
        for j in range(1, n + 1):
            sides[len(sides) + 1] = si
            labels[lab == j] = len(sides)
    n_removal = int(inside.sum())
    labels = _merge_fragments(labels, sides, free, max(2, int(math.ceil(min_fragment * n_removal))))
    feats = []
    for r in np.unique(labels[labels > 0]):
        m = labels == r
        si = sides[int(r)]
        if si == ENCLOSED:
            feats.append((True, 0, 0, si, tuple(np.argwhere(m)[0]), m, 0))
            continue
        _, _, ax, sg = SIDES[si]
        c = (_beyond(tissue, ax, sg) + 1)[m]
        feats.append((False, int(c.min()), -int(m.sum()), si, tuple(np.argwhere(m)[0]), m, int(c.max())))
    feats.sort(key=lambda t: t[:5])  # outside-in, large first, enclosed voids last
    raw += [(ENCLOSED_STAGE if enc else FEATURE, si, m, mn, mx) for enc, mn, _, si, _, m, mx in feats]
    cuts = []
    for num, (stage, si, m, mincost, maxcost) in enumerate(raw, start=1):
        idx = np.argwhere(m)
        g = float(gaps[m].min())
        conc = None if not math.isfinite(g) else g * cell
        mn, mx, cen = _position(agg, idx)
        if stage == ENCLOSED_STAGE:
            name, cls, ax, sg = "enclosed", "enclosed", -1, 0
            warn = "internal void: no straight path avoids design tissue, cannot be carved (will likely fill in)"
        else:
            name, cls, ax, sg = SIDES[si]
            warn = ""
            if conc is not None and conc < limit:
                warn = (f"leaves a {conc:.0f} µm concavity, below the {limit:.0f} µm stability limit: "
                        "expect it to close (Fig. S7)")
            elif conc is not None and conc < near:
                warn = f"leaves a {conc:.0f} µm concavity, near the {limit:.0f} µm stability limit"
        plane = None
        if stage == TRIM:
            plane = (mn[ax] if sg > 0 else mx[ax])
        cuts.append(Cut(
            number=num, stage=stage, side=cls, approach=name, axis=ax, sign=sg, mask=m, cells=len(idx),
            volume_um3=len(idx) * cell ** 3, min_um=mn, max_um=mx, centroid_um=cen,
            depth_um=maxcost * cell if stage != ENCLOSED_STAGE else 0.0,
            min_depth_cells=mincost, concavity_um=conc, warning=warn, plane_um=plane))
    plan = ShapingPlan(agg, cuts, k, limit, float(warn_factor))
    plan.check_identity()
    return plan


@dataclass(frozen=True)
class Landmarks:
    """What the surgeon lines the cuts up with (positions µm from the centre).

    The aggregate's centre is the origin; z is up (dorsal, the organism rests
    ventral side down). The +x axis is fixed by the cardiac patch (tdTomato,
    red under the TRITC filter, seen through the epidermis, 7.4) when its
    centre lies off the vertical axis; otherwise +x may point anywhere (a
    rotation about the vertical axis does not change the design, S2) and is
    marked with a shallow nick in tissue that a cut removes anyway."""

    radius_um: float                        # aggregate radius (to the outer faces)
    cardiac_centroid_um: tuple[float, float, float] | None
    cardiac_offset_um: float                # distance of the patch centre from the vertical axis
    cardiac_angle_deg: float | None         # direction of the patch centre, ° counter-clockwise from +x
    axis_from_patch: bool                   # True: the patch fixes +x; False: choose and nick
    nick_um: tuple[float, float, float] | None   # where to nick the +x mark
    nick_cut: int | None                    # the cut that removes the nick
    min_offset_um: float = 0.0              # the patch fixes +x from this far off the axis


def landmarks(plan: ShapingPlan, min_offset_um: float) -> Landmarks:
    """Landmarks of a shaping plan; the patch fixes +x if its centre is at
    least ``min_offset_um`` off the vertical axis."""
    agg, cell = plan.aggregate, plan.aggregate.cell_um
    r_um = agg.diameter_um / 2.0
    con = np.argwhere(agg.body == 2)
    cen = off = ang = None
    if len(con):
        cen = tuple(float(v) * cell for v in con.mean(0) + 0.5 - agg.centre)
        off = math.hypot(cen[0], cen[1])
        ang = math.degrees(math.atan2(cen[1], cen[0])) % 360.0
    from_patch = off is not None and off >= float(min_offset_um)
    nick = nick_cut = None
    if not from_patch and plan.cuts:
        lab = np.zeros(agg.mask.shape, np.int32)
        for c in plan.cuts:
            if c.stage != ENCLOSED_STAGE:
                lab[c.mask] = c.number
        cand = np.argwhere(lab > 0)
        if len(cand):
            target = agg.centre + np.array([agg.radius_cells + 0.5, 0.0, 0.0])
            best = cand[np.argmin(((cand + 0.5 - target) ** 2).sum(1))]
            nick = tuple(float(v) * cell for v in best + 0.5 - agg.centre)
            nick_cut = int(lab[tuple(best)])
    return Landmarks(r_um, cen, off or 0.0, ang if from_patch else None, from_patch, nick, nick_cut,
                     float(min_offset_um))
