"""Scale and material budget of one organism (thesis S7.2, Fig. S18, 7.4).

The design lattice is given a physical size by stretching its longest axis to
the body length at cutting (S7.2: 750±100 µm at initial cutting, 850±100 µm
after four days). Cell counts follow from the cell diameter (~30 µm, Video S2)
and a packing fraction: cells = packing · volume / (π/6 · d³). Donor material
(animal caps for epidermis, presumptive heart fields for cardiac tissue, 7.4)
is derived from those counts with a safety margin.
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
    """Donor tissue for one build method: per organism and for the batch."""

    method: str
    caps_per_organism: int
    heart_fields_per_organism: int
    caps_total: int                  # with safety margin, for all organisms
    heart_fields_total: int
    notch_icd_embryos: int           # one animal cap per Notch ICD embryo
    tdtomato_embryos: int            # one heart field per tdTomato embryo
    basis: str                       # how the per-organism numbers were found


@dataclass(frozen=True)
class MaterialBudget:
    """Volumes, cell counts and donor material of one organism (S18, 7.4)."""

    scale: Scale
    n_voxels: int
    n_passive: int
    n_contractile: int
    body_volume_um3: float
    passive_volume_um3: float
    contractile_volume_um3: float
    passive_fraction: float
    contractile_fraction: float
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
    donors: tuple[DonorNeeds, ...]
    notes: tuple[str, ...]


def material_budget(body: np.ndarray, scale: Scale, aggregate_volume_um3: float,
                    aggregate_diameter_um: float, n_epidermis_layers: int,
                    c: LabConstants) -> MaterialBudget:
    """Budget for one design; the aggregate comes from the shaping plan."""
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
    agg_pas = max(agg_cells - con_cells, 0)
    m = float(c["donors.safety_margin"])
    org = int(c["donors.organisms_per_design"])
    per_cap = float(c["donors.cells_per_animal_cap"])
    per_hf = c["donors.cells_per_heart_field"]
    notes = []

    def total(k: int) -> int:
        return int(math.ceil(k * org * (1.0 + m) - 1e-9))

    # dissociated cells (S8.2 first method): pool enough cells for the aggregate
    caps_d = max(1, int(math.ceil(agg_pas / per_cap - 1e-9)))
    if ncon == 0:
        hf_d = 0
        hf_basis = "no contractile tissue"
    elif per_hf is None:
        hf_d = int(c["donors.heart_fields_per_stacked_organism"])
        hf_basis = ("cells per heart field not in the thesis (lab constant unset): "
                    f"{hf_d} heart field per organism as in the stacked method")
        notes.append("Set donors.cells_per_heart_field to size heart fields for the dissociated method.")
    else:
        hf_d = max(1, int(math.ceil(con_cells / float(per_hf) - 1e-9)))
        hf_basis = f"{con_cells} cardiac cells / {per_hf:g} cells per heart field"
    diss = DonorNeeds(
        "dissociated", caps_d, hf_d, total(caps_d), total(hf_d), total(caps_d), total(hf_d),
        f"{agg_pas} epidermis cells in the aggregate / {per_cap:g} cells per cap; {hf_basis}")
    # stacked tissue layers (S8.2 second method, 7.4): heart field between two caps
    caps_s = max(int(c["donors.animal_caps_per_stacked_organism"]), n_epidermis_layers,
                 int(math.ceil(agg_pas / per_cap - 1e-9)))
    hf_s = int(c["donors.heart_fields_per_stacked_organism"]) if ncon else 0
    stk = DonorNeeds(
        "stacked", caps_s, hf_s, total(caps_s), total(hf_s), total(caps_s), total(hf_s),
        f"max(thesis {int(c['donors.animal_caps_per_stacked_organism'])} caps, "
        f"{n_epidermis_layers} epidermis layer(s), {agg_pas} epidermis cells / {per_cap:g} per cap); "
        f"{hf_s} heart field(s) (7.4)")
    ref_agg = float(c["cells.aggregate_cells"])
    if agg_cells > 1.5 * ref_agg:
        notes.append(f"The aggregate needed to contain this design holds ~{agg_cells} cells, "
                     f"more than the thesis's ~{ref_agg:.0f}-cell aggregate (Fig. S18): pool more caps.")
    return MaterialBudget(
        scale=scale, n_voxels=n, n_passive=npas, n_contractile=ncon,
        body_volume_um3=n * vv, passive_volume_um3=npas * vv, contractile_volume_um3=ncon * vv,
        passive_fraction=npas / n if n else 0.0, contractile_fraction=ncon / n if n else 0.0,
        cells_per_voxel=vv * rho, body_cells=body_cells, passive_cells=pas_cells,
        contractile_cells=con_cells, aggregate_volume_um3=aggregate_volume_um3,
        aggregate_diameter_um=aggregate_diameter_um, aggregate_cells=agg_cells,
        aggregate_passive_cells=agg_pas, removed_cells=max(agg_cells - body_cells, 0),
        organisms=org, safety_margin=m, donors=(stk, diss), notes=tuple(notes))
