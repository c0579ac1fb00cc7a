"""Scale and material budget of one organism (thesis S7.2, Fig. S18, 7.4).

The design lattice is given a physical size by stretching its longest axis to
the body length at cutting (S7.2: 750±100 µm at initial cutting, 850±100 µm
after four days). Cell counts follow from the cell diameter (~30 µm, Video S2)
and a packing fraction: cells = packing · volume / (π/6 · d³). Donor material
(animal caps for epidermis, presumptive heart fields for cardiac tissue, 7.4)
is derived from those counts with a safety margin, for the one build method
the protocol follows (S8.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.design import CONTRACTILE, PASSIVE
from pipeline.protocol.constants import LabConstants


@dataclass(frozen=True)
class Scale:
    """Physical scale of a design (S7.2)."""

    body_length_um: float      # target length of the longest axis at cutting
    extent_vox: tuple[int, int, int]
    longest_axis: int          # 0 x, 1 y, 2 z
    um_per_voxel: float

    @property
    def voxel_volume_um3(self) -> float:
        return self.um_per_voxel ** 3

    @property
    def extent_um(self) -> tuple[float, float, float]:
        return tuple(e * self.um_per_voxel for e in self.extent_vox)  # type: ignore[return-value]


def design_scale(body: np.ndarray, body_length_um: float) -> Scale:
    """µm per voxel so that the occupied extent's longest axis measures
    ``body_length_um`` (ties: the first axis, x before y before z)."""
    occ = np.argwhere(np.asarray(body) > 0)
    if not len(occ):
        raise ValueError("design has no voxels")
    ext = tuple(int(v) for v in occ.max(0) - occ.min(0) + 1)
    ax = int(np.argmax(ext))
    return Scale(float(body_length_um), ext, ax, float(body_length_um) / ext[ax])  # type: ignore[arg-type]


def cells_per_um3(c: LabConstants) -> float:
    """Cell number density from the packing fraction and cell diameter."""
    d = float(c["cells.cell_diameter_um"])
    return float(c["cells.packing_fraction"]) / (math.pi / 6.0 * d ** 3)


def cells_in(volume_um3: float, c: LabConstants) -> int:
    return int(round(volume_um3 * cells_per_um3(c)))


@dataclass(frozen=True)
class DonorNeeds:
    """Donor tissue of ONE build method (S8.2), from the cells it must supply:
    epidermis (animal caps) for the design's passive tissue plus everything
    shaping removes, cardiac tissue (heart fields) for its contractile tissue."""

    method: str
    epidermis_cells: int             # per organism: (aggregate - contractile volume) x density
    cardiac_cells: int               # per organism: contractile volume x density
    caps_per_organism: int
    heart_fields_per_organism: int
    caps_total: int                  # with safety margin, for all organisms
    heart_fields_total: int
    caps_basis: str
    heart_fields_basis: str

    @property
    def epidermis_donor_embryos(self) -> int:
        """One animal cap per epidermis-donor embryo."""
        return self.caps_total

    @property
    def cardiac_donor_embryos(self) -> int:
        """One presumptive heart field per cardiac-donor embryo."""
        return self.heart_fields_total


@dataclass(frozen=True)
class MaterialBudget:
    """Volumes, cell counts and donor material of one organism built with
    one method (Fig. S18, 7.4, S8.2)."""

    scale: Scale
    n_voxels: int
    n_passive: int
    n_contractile: int
    body_volume_um3: float
    passive_volume_um3: float
    contractile_volume_um3: float
    passive_fraction: float
    contractile_fraction: float
    cells_per_um3: float
    cells_per_voxel: float
    body_cells: int
    passive_cells: int
    contractile_cells: int
    aggregate_volume_um3: float
    aggregate_diameter_um: float
    aggregate_cells: int
    aggregate_passive_cells: int     # aggregate minus the cardiac tissue
    removed_cells: int
    organisms: int
    safety_margin: float
    donors: DonorNeeds
    notes: tuple[str, ...]


def _ceil(x: float) -> int:
    return int(math.ceil(x - 1e-9))


def _first_sentence(c: LabConstants, name: str) -> str:
    """``name: <first sentence of its source>`` - where a budget number comes from."""
    return f"{name}: " + c.cite(name).split(". ")[0].rstrip(".")


def donor_needs(method: str, epidermis_cells: int, cardiac_cells: int, c: LabConstants) -> DonorNeeds:
    """Animal caps and heart fields per organism and for the batch (7.4, S8.2).

    Caps = epidermis cells / cells per cap, heart fields = cardiac cells /
    cells per heart field, each rounded up. The stacked method also needs at
    least its recipe's two caps around at least one heart field (7.4:
    "Presumptive heart tissue was then placed between two Notch ICD injected
    animal caps")."""
    per_cap = float(c["donors.cells_per_animal_cap"])
    per_hf = c["donors.cells_per_heart_field"]
    org, m = int(c["donors.organisms_per_design"]), float(c["donors.safety_margin"])
    caps = _ceil(epidermis_cells / per_cap) if epidermis_cells > 0 else 0
    caps_basis = (f"{epidermis_cells} epidermis cells / {per_cap:g} cells per animal cap, rounded up "
                  f"({_first_sentence(c, 'donors.cells_per_animal_cap')})")
    if method == "stacked":
        recipe = int(c["donors.animal_caps_per_stacked_organism"])
        if caps < recipe:
            caps_basis += f" = {caps}; the stacked recipe's {recipe} caps (one below, one above the heart tissue, 7.4)"
            caps = recipe
    if cardiac_cells == 0:
        hf, hf_basis = 0, "the design has no contractile tissue"
    elif per_hf is None:
        hf = int(c["donors.heart_fields_per_stacked_organism"])
        hf_basis = (f"{cardiac_cells} cardiac cells; cells per heart field not set (donors.cells_per_heart_field): "
                    f"{hf} per organism as in the stacked recipe (7.4)")
    else:
        hf = _ceil(cardiac_cells / float(per_hf))
        hf_basis = (f"{cardiac_cells} cardiac cells / {float(per_hf):g} cells per heart field, rounded up "
                    f"({_first_sentence(c, 'donors.cells_per_heart_field')})")

    def total(k: int) -> int:
        return _ceil(k * org * (1.0 + m))

    return DonorNeeds(method, epidermis_cells, cardiac_cells, caps, hf, total(caps), total(hf), caps_basis, hf_basis)


def material_budget(body: np.ndarray, scale: Scale, aggregate_volume_um3: float,
                    aggregate_diameter_um: float, method: str, c: LabConstants) -> MaterialBudget:
    """Budget of one design built with one method; the aggregate (the tissue
    at the start of shaping) comes from the shaping plan. Epidermis makes up
    the aggregate except the design's cardiac tissue (S8.2, Fig. S6)."""
    b = np.asarray(body)
    n = int(np.count_nonzero(b))
    npas = int(np.count_nonzero(b == PASSIVE))
    ncon = int(np.count_nonzero(b == CONTRACTILE))
    vv = scale.voxel_volume_um3
    rho = cells_per_um3(c)
    body_cells = int(round(n * vv * rho))
    pas_cells = int(round(npas * vv * rho))
    con_cells = int(round(ncon * vv * rho))
    agg_cells = int(round(aggregate_volume_um3 * rho))
    agg_pas = int(round(max(aggregate_volume_um3 - ncon * vv, 0.0) * rho))
    donors = donor_needs(method, agg_pas, con_cells, c)
    notes = []
    if donors.heart_fields_per_organism and c["donors.cells_per_heart_field"] is None:
        notes.append("Set donors.cells_per_heart_field to size the heart fields from the cardiac volume.")
    ref_agg = float(c["cells.aggregate_cells"])
    if agg_cells > 1.5 * ref_agg:
        notes.append(f"The aggregate needed to contain this design holds ~{agg_cells} cells, "
                     f"more than the thesis's ~{ref_agg:.0f}-cell aggregate (Fig. S18): pool more caps.")
    return MaterialBudget(
        scale=scale, n_voxels=n, n_passive=npas, n_contractile=ncon,
        body_volume_um3=n * vv, passive_volume_um3=npas * vv, contractile_volume_um3=ncon * vv,
        passive_fraction=npas / n if n else 0.0, contractile_fraction=ncon / n if n else 0.0,
        cells_per_um3=rho, cells_per_voxel=vv * rho, body_cells=body_cells, passive_cells=pas_cells,
        contractile_cells=con_cells, aggregate_volume_um3=aggregate_volume_um3,
        aggregate_diameter_um=aggregate_diameter_um, aggregate_cells=agg_cells,
        aggregate_passive_cells=agg_pas, removed_cells=max(agg_cells - body_cells, 0),
        organisms=int(c["donors.organisms_per_design"]), safety_margin=float(c["donors.safety_margin"]),
        donors=donors, notes=tuple(notes))
