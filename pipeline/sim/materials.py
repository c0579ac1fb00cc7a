"""Materials of the components of a scene (thesis S10): free objects may
have their own stiffness, density and friction; a component without them
takes the environment's (tissue) values. A leaf module, so that the engines
can ask for per-voxel materials without importing the scene loader."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    """Material of one component; None takes the environment's (tissue) value."""

    E: float | None = None
    density: float | None = None
    mu_static: float | None = None
    mu_kinetic: float | None = None

    def resolve(self, env) -> tuple[float, float, float, float]:
        """(E, density, mu_static, mu_kinetic) with the environment's defaults."""
        return (env.E if self.E is None else self.E,
                env.density if self.density is None else self.density,
                env.mu_static if self.mu_static is None else self.mu_static,
                env.mu_kinetic if self.mu_kinetic is None else self.mu_kinetic)


TISSUE = Material()


def design_materials(topo, env) -> tuple[np.ndarray, ...] | None:
    """(E, density, mu_static, mu_kinetic) per topology design, or None when
    every design has the environment's material (the engine then keeps its
    one-material scalars, so a design alone gives exactly its old numbers).

    Parameters
    ----------
    topo : Topology
        The batch topology; its ``materials`` (one per distinct material, or
        None) and ``material_of_design`` say which design has which.
    env : Environment
        Supplies the values a :class:`Material` leaves unset.

    Returns
    -------
    tuple of four ndarray, shape (n_designs,), or None
        E, density, mu_static and mu_kinetic per design; None when every
        design has the environment's (tissue) material.
    """
    if topo.materials is None:
        return None
    vals = np.array([m.resolve(env) for m in topo.materials], float)
    if (vals == np.array(TISSUE.resolve(env))).all():
        return None
    per = vals[topo.material_of_design]
    return per[:, 0].copy(), per[:, 1].copy(), per[:, 2].copy(), per[:, 3].copy()
